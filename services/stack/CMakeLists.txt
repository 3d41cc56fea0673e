# msact_stack: the stack launcher's logic (stack files, supervision, status, systemd units,
# the two-host multicast check); msact-stack is the thin main around it.
find_package(tomlplusplus REQUIRED)

add_library(msact_stack
  loaded_stack.cc
  up_command.cc
  down_command.cc
  status_command.cc
  logs_command.cc
  systemd_command.cc
  net_check_command.cc
  list_command.cc
  backoff.cc
  command_line.cc
  log_tail.cc
  net_check.cc
  process_control.cc
  run_dir.cc
  stack_file.cc
  stack_status.cc
  supervisor.cc
  systemd_units.cc
  variables.cc)
target_link_libraries(msact_stack
  PUBLIC msact_common
  PRIVATE tomlplusplus::tomlplusplus msact_project_options)

add_executable(msact-stack main.cc)
target_link_libraries(msact-stack PRIVATE msact_stack msact_project_options)
# Stack files say ${MSACT_ROOT}; without $MSACT_ROOT it is the tree this was built from.
target_compile_definitions(msact-stack PRIVATE MSACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
