msact_add_test(NAME common_unit_test
  SOURCES
    atomic_file_test.cc
    channels_test.cc
    checkpoint_dir_test.cc
    clock_test.cc
    episode_files_test.cc
    episode_hdf5_test.cc
    episode_reader_test.cc
    episode_write_lock_test.cc
    episode_writer_test.cc
    flag_vocabulary_test.cc
    heartbeat_state_test.cc
    image_codec_test.cc
    image_size_test.cc
    image_test.cc
    lcm_node_test.cc
    lcm_wire_check_test.cc
    logging_test.cc
    message_validation_test.cc
    metrics_csv_test.cc
    progress_test.cc
    rate_loop_test.cc
    robot_spec_test.cc
    seq_tracker_test.cc
    service_options_test.cc
    shutdown_test.cc
    statistics_test.cc
  LIBS msact_common LABELS common)
target_compile_definitions(common_unit_test PRIVATE
  MSACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# msact_plot is its own library (only what draws links OpenCV): its test reads the PNGs back.
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
msact_add_test(NAME common_plot_test SOURCES line_plot_test.cc
               LIBS msact_plot ${OpenCV_LIBS} LABELS common)
target_include_directories(common_plot_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# A second real process for the udpm test.
add_executable(msact_lcm_test_peer lcm_test_peer.cc)
target_link_libraries(msact_lcm_test_peer PRIVATE msact_common msact_project_options)
msact_add_test(NAME common_multiprocess_test SOURCES lcm_multiprocess_test.cc LIBS msact_common
               LABELS "common;integration")
target_compile_definitions(common_multiprocess_test PRIVATE
  MSACT_LCM_TEST_PEER="$<TARGET_FILE:msact_lcm_test_peer>")
add_dependencies(common_multiprocess_test msact_lcm_test_peer)
