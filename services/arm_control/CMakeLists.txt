# msact_arm_control: the command contract every arm side applies (msact-arm-bridge on the rig,
# msact-sim in simulation): command filter and authentication, motion limits, start-up guard,
# watchdog and hold.
find_package(OpenSSL REQUIRED)

add_library(msact_arm_control
  command_auth.cc
  command_filter.cc
  motion_limiter.cc
  command_gate.cc
  gate_flags.cc
  rejection_log.cc)
target_link_libraries(msact_arm_control
  PUBLIC msact_common OpenSSL::Crypto
  PRIVATE msact_project_options)
