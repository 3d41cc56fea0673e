# tests/camera mirrors services/camera: foo_test.cc tests services/camera/foo.cc.
# Run them all with `ctest -L camera`.
msact_add_test(NAME camera_unit_test
  SOURCES
    camera_config_test.cc
    camera_service_test.cc
    camera_source_test.cc
    camera_stats_test.cc
    capture_worker_test.cc
    frame_encoder_test.cc
    frame_timing_test.cc
    pattern_source_test.cc
    scripted_source.cc
    test_pattern_test.cc
    v4l2_source_test.cc
    video_file_source_test.cc
  LIBS msact_camera
  LABELS camera tsan  # tsan: its capture workers run under ThreadSanitizer (deploy/check)
  TIMEOUT 120)
target_compile_definitions(camera_unit_test PRIVATE MSACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The msact-camera executable as a second process over udpm.
msact_add_test(NAME camera_process_test SOURCES camera_process_test.cc LIBS msact_camera
               LABELS camera integration TIMEOUT 120)
target_compile_definitions(camera_process_test PRIVATE
  MSACT_CAMERA_EXE="$<TARGET_FILE:msact-camera>")
add_dependencies(camera_process_test msact-camera)

# msact-camera bench at toy sizes: pattern cameras through the service, a subscriber over udpm.
msact_add_test(NAME camera_bench_test SOURCES camera_bench_test.cc LIBS msact_camera
               LABELS camera integration TIMEOUT 120)
