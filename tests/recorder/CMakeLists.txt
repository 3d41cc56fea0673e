msact_add_test(NAME recorder_unit_test
  SOURCES
    bench_command_test.cc
    dataset_tools_test.cc
    import_command_test.cc
    live_commands_test.cc
    log_import_test.cc
    quality_report_test.cc
    recorder_bench_test.cc
    recorder_flags_test.cc
    recorder_service_test.cc
    recorder_test.cc
    repair_command_test.cc
    repair_test.cc
    replay_command_test.cc
    replay_test.cc
    terminal_session_test.cc
    tick_assembler_test.cc
  LIBS msact_recorder LABELS recorder)

# The sim stand-in for the multi-process tests.
add_executable(msact_recorder_test_publisher test_publisher.cc)
target_link_libraries(msact_recorder_test_publisher PRIVATE msact_common msact_project_options)

msact_add_test(NAME recorder_integration_test SOURCES recorder_integration_test.cc
               LIBS msact_recorder TIMEOUT 120 LABELS "recorder;integration")
target_compile_definitions(recorder_integration_test PRIVATE
  MSACT_RECORDER_TEST_PUBLISHER="$<TARGET_FILE:msact_recorder_test_publisher>"
  MSACT_RECORDER_BIN="$<TARGET_FILE:msact-recorder>")
add_dependencies(recorder_integration_test msact_recorder_test_publisher msact-recorder)
