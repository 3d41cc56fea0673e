find_package(nlohmann_json REQUIRED)
set(aloha_reference "${PROJECT_SOURCE_DIR}/../shared/assets/aloha/assets")
msact_add_test(NAME sim_unit_test
  SOURCES
    aloha_sim_test.cc
    bench_test.cc
    camera_projection_test.cc
    episode_trace_test.cc
    evaluation_test.cc
    offscreen_renderer_test.cc
    scene_xml_test.cc
    scripted_demo_test.cc
    scripted_policy_test.cc
    scripted_recording_test.cc
    scripted_teleop_test.cc
    task_rules_test.cc
    visual_disturbance_test.cc
  LIBS msact_sim nlohmann_json::nlohmann_json LABELS sim)
target_compile_definitions(sim_unit_test PRIVATE MSACT_ALOHA_REFERENCE_DIR="${aloha_reference}")

msact_add_test(NAME sim_service_test SOURCES sim_service_test.cc LIBS msact_sim
               LABELS "sim;integration")
target_compile_definitions(sim_service_test PRIVATE MSACT_SIM_BINARY="$<TARGET_FILE:msact-sim>")
add_dependencies(sim_service_test msact-sim)

# The scripted-teleop path end to end: msact-sim, its scripted teleoperator and msact-recorder,
# three real processes on udpm.
if(TARGET msact-recorder)
  msact_add_test(NAME sim_record_test SOURCES scripted_teleop_record_test.cc LIBS msact_sim
                 LABELS "sim;integration")
  target_compile_definitions(sim_record_test PRIVATE
    MSACT_SIM_BINARY="$<TARGET_FILE:msact-sim>"
    MSACT_RECORDER_BINARY="$<TARGET_FILE:msact-recorder>")
  add_dependencies(sim_record_test msact-sim msact-recorder)
endif()
