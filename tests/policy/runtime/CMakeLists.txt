msact_add_test(NAME policy_runtime_test
  SOURCES
    inference_worker_test.cc
    observation_assembler_test.cc
    policy_service_test.cc
    temporal_ensembler_test.cc
  LIBS msact_policy_runtime LABELS policy tsan)  # tsan: the inference worker (deploy/check)

# Single-threaded, and kept out of the TSan build: OpenCV's PNG writer goes through GDAL, whose
# own mutexes TSan reports as a lock-order inversion.
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
msact_add_test(NAME policy_viz_test SOURCES attention_viz_test.cc
               LIBS msact_policy_runtime opencv_core opencv_imgcodecs LABELS policy)
target_include_directories(policy_viz_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

if(TARGET msact-policy AND TARGET msact-sim)
  find_package(nlohmann_json REQUIRED)
  msact_add_test(NAME policy_e2e_test SOURCES policy_e2e_test.cc
                 LIBS msact_common nlohmann_json::nlohmann_json LABELS "policy;integration"
                 TIMEOUT 600)
  target_compile_definitions(policy_e2e_test PRIVATE
    MSACT_SIM_BINARY="$<TARGET_FILE:msact-sim>"
    MSACT_POLICY_BINARY="$<TARGET_FILE:msact-policy>")
  add_dependencies(policy_e2e_test msact-sim msact-policy)
endif()

if(TARGET msact_policy_engine)
  msact_add_test(NAME policy_engine_test SOURCES policy_engine_test.cc serve_command_test.cc
                 LIBS msact_policy_engine msact_policy_model LABELS policy)
endif()
