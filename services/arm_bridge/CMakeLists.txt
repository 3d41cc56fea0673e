# msact_arm_bridge: Dynamixel Protocol 2.0, the emulated servo chain, the ALOHA arm mapping,
# its 50 Hz loop (the command contract itself is msact_arm_control); msact-arm-bridge is the thin main around it.
find_package(Threads REQUIRED)
find_package(nlohmann_json REQUIRED)

add_library(msact_arm_bridge
  control_table.cc
  protocol2.cc
  serial_port.cc
  serial_baud.cc
  dynamixel_bus.cc
  emulated_servo.cc
  emulated_servo_chain.cc
  emulated_bus.cc
  arm_config.cc
  dynamixel_arm.cc
  arm_rig.cc
  mirror_arm.cc
  chunk_executor.cc
  bridge.cc
  bridge_ceremonies.cc
  bridge_metrics.cc
  app.cc
  benchmark.cc)
target_link_libraries(msact_arm_bridge
  PUBLIC msact_common msact_arm_control Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json msact_project_options)

add_executable(msact-arm-bridge main.cc)
target_link_libraries(msact-arm-bridge PRIVATE msact_arm_bridge msact_project_options)
