msact_add_test(NAME common_unit_test
  SOURCES
    image_codec_test.cc
    image_size_test.cc
    episode_io_test.cc
    flag_vocabulary_test.cc
    lcm_messages_test.cc
    lcm_node_test.cc
    message_validation_test.cc
    progress_test.cc
    rate_loop_test.cc
    channels_test.cc
    checkpoint_dir_test.cc
    heartbeat_state_test.cc
    robot_spec_test.cc
    seq_tracker_test.cc
    service_options_test.cc
    statistics_test.cc
  LIBS msact_common LABELS common)
target_compile_definitions(common_unit_test PRIVATE
  MSACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# A second real process for the udpm test.
add_executable(msact_lcm_test_peer lcm_test_peer.cc)
target_link_libraries(msact_lcm_test_peer PRIVATE msact_common msact_project_options)
msact_add_test(NAME common_multiprocess_test SOURCES lcm_multiprocess_test.cc LIBS msact_common
               LABELS "common;integration")
target_compile_definitions(common_multiprocess_test PRIVATE
  MSACT_LCM_TEST_PEER="$<TARGET_FILE:msact_lcm_test_peer>")
add_dependencies(common_multiprocess_test msact_lcm_test_peer)
