find_package(nlohmann_json REQUIRED)
find_library(CIVETWEB_LIBRARY civetweb REQUIRED)

msact_add_test(NAME viewer_test
  SOURCES
    camera_feed_test.cc
    dataset_browser_test.cc
    health_board_test.cc
    joint_history_test.cc
    live_view_test.cc
    recording_control_test.cc
  LIBS msact_viewer nlohmann_json::nlohmann_json LABELS viewer)

add_library(msact_viewer_test_client STATIC http_test_client.cc)
target_link_libraries(msact_viewer_test_client PUBLIC "${CIVETWEB_LIBRARY}"
                      PRIVATE msact_common msact_project_options)

msact_add_test(NAME viewer_service_test SOURCES http_server_test.cc viewer_service_test.cc
  LIBS msact_viewer msact_viewer_test_client nlohmann_json::nlohmann_json LABELS viewer tsan)  # tsan: civetweb threads (deploy/check)

if(TARGET msact-policy AND TARGET msact-sim)
  find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
  msact_add_test(NAME viewer_browser_test SOURCES viewer_browser_test.cc
    LIBS msact_common msact_viewer_test_client nlohmann_json::nlohmann_json ${OpenCV_LIBS}
    LABELS "viewer;integration" TIMEOUT 300)
  target_include_directories(viewer_browser_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_compile_definitions(viewer_browser_test PRIVATE
    MSACT_SIM_BINARY="$<TARGET_FILE:msact-sim>"
    MSACT_POLICY_BINARY="$<TARGET_FILE:msact-policy>"
    MSACT_RECORDER_BINARY="$<TARGET_FILE:msact-recorder>"
    MSACT_DATASET_BINARY="$<TARGET_FILE:msact-dataset>"
    MSACT_VIEWER_BINARY="$<TARGET_FILE:msact-viewer>"
    MSACT_TEST_ARTIFACTS_DIR="${CMAKE_BINARY_DIR}/test-artifacts/viewer")
  add_dependencies(viewer_browser_test msact-sim msact-policy msact-recorder msact-dataset
                   msact-viewer)
endif()
