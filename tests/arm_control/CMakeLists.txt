# The command contract every arm side applies. ctest -L arm_control runs these.
msact_add_test(NAME arm_control_unit_test
  SOURCES
    command_auth_test.cc
    command_filter_test.cc
    command_gate_test.cc
    gate_flags_test.cc
    motion_limiter_test.cc
    rejection_log_test.cc
  LIBS msact_arm_control
  LABELS arm_control)

# The same hostile command sequence to the arm bridge's loop and to the sim's service.
if(TARGET msact_sim AND TARGET msact_arm_bridge)
  msact_add_test(NAME arm_contract_test SOURCES arm_contract_test.cc
                 LIBS msact_arm_bridge msact_sim LABELS "arm_control;integration")
endif()
