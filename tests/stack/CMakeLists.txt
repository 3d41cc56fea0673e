# tests/stack mirrors services/stack: foo_test.cc tests services/stack/foo.cc.
# Run them with `ctest -R Stack` (the unit tests) or `ctest -L stack`.
msact_add_test(NAME stack_unit_test
  SOURCES
    backoff_test.cc
    command_line_test.cc
    down_command_test.cc
    list_command_test.cc
    loaded_stack_test.cc
    log_tail_test.cc
    logs_command_test.cc
    net_check_command_test.cc
    net_check_test.cc
    process_control_test.cc
    run_dir_test.cc
    stack_file_test.cc
    stack_status_test.cc
    status_command_test.cc
    supervisor_test.cc
    systemd_command_test.cc
    systemd_units_test.cc
    up_command_test.cc
    variables_test.cc
  LIBS msact_stack
  LABELS stack
  TIMEOUT 60)
target_compile_definitions(stack_unit_test PRIVATE MSACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The executables of every shipped stack: its commands and flags must be theirs.
set(stack_executables msact-sim msact-policy msact-recorder msact-camera msact-arm-bridge)
set(have_stack_executables TRUE)
foreach(executable ${stack_executables})
  if(NOT TARGET ${executable})
    set(have_stack_executables FALSE)
  endif()
endforeach()
if(have_stack_executables)
  msact_add_test(NAME shipped_stacks_test SOURCES shipped_stacks_test.cc LIBS msact_stack
                 LABELS stack integration TIMEOUT 60)
  target_compile_definitions(shipped_stacks_test PRIVATE
    MSACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    MSACT_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  add_dependencies(shipped_stacks_test ${stack_executables})
endif()

# msact-stack driving msact-sim and msact-policy: on this host, and across two network
# namespaces (two_host_test skips itself unless root).
if(TARGET msact-sim AND TARGET msact-policy)
  find_package(nlohmann_json REQUIRED)
  foreach(test stack_up_test two_host_test)
    msact_add_test(NAME ${test} SOURCES ${test}.cc
                   LIBS msact_stack nlohmann_json::nlohmann_json LABELS stack integration
                   TIMEOUT 240)
    target_compile_definitions(${test} PRIVATE
      MSACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      MSACT_BUILD_DIR="${PROJECT_BINARY_DIR}"
      MSACT_STACK_BINARY="$<TARGET_FILE:msact-stack>"
      MSACT_SIM_BINARY="$<TARGET_FILE:msact-sim>"
      MSACT_POLICY_BINARY="$<TARGET_FILE:msact-policy>")
    add_dependencies(${test} msact-stack msact-sim msact-policy)
  endforeach()
endif()
