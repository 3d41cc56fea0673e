# Every arm bridge test carries the label arm_bridge: ctest -L arm_bridge runs them all.
msact_add_test(NAME arm_bridge_unit_test
  SOURCES
    arm_config_test.cc
    chunk_executor_test.cc
    mirror_arm_test.cc
    control_table_test.cc
    protocol2_test.cc
  LIBS msact_arm_bridge
  LABELS arm_bridge)
target_compile_definitions(arm_bridge_unit_test PRIVATE MSACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Against emulated servo chains behind pseudo-terminals, in real time (the emulator paces the
# bytes at 1 Mbps).
msact_add_test(NAME arm_bridge_emulated_test
  SOURCES
    emulated_servo_chain_test.cc
    emulated_servo_test.cc
    serial_port_test.cc
    dynamixel_bus_test.cc
    emulated_bus_test.cc
    arm_rig_test.cc
    app_test.cc
    serial_baud_test.cc
    dynamixel_arm_test.cc
  LIBS msact_arm_bridge
  LABELS arm_bridge tsan)  # tsan: the emulated servo threads (deploy/check)

# The bridge's loop with in-process LCM: every safety behaviour on mirror arms and a fake clock;
# faults, torque, ceremonies and the modes on emulated Dynamixel chains in real time.
msact_add_test(NAME arm_bridge_loop_test
               SOURCES bridge_test.cc bridge_ceremonies_test.cc bridge_metrics_test.cc
               LIBS msact_arm_bridge
               LABELS arm_bridge integration)

# msact-arm-bridge as a process over udpm (emulated bus, and a device path from `emulate`).
msact_add_test(NAME arm_bridge_process_test SOURCES bridge_process_test.cc LIBS msact_arm_bridge
               LABELS arm_bridge integration)
target_compile_definitions(arm_bridge_process_test PRIVATE
  MSACT_ARM_BRIDGE="$<TARGET_FILE:msact-arm-bridge>")
add_dependencies(arm_bridge_process_test msact-arm-bridge)

# msact-arm-bridge bench at toy size: emulated chains, the loop with a policy stand-in over udpm.
msact_add_test(NAME arm_bridge_benchmark_test SOURCES benchmark_test.cc LIBS msact_arm_bridge
               LABELS arm_bridge integration)
