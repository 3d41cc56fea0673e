msact_add_test(NAME experiment_unit_test
               SOURCES attention_analysis_test.cc child_process_test.cc experiment_runner_test.cc
                       protocol_test.cc report_test.cc stage_plan_test.cc
               LIBS msact_experiment LABELS experiment)
target_include_directories(experiment_unit_test PRIVATE "${PROJECT_SOURCE_DIR}")
target_compile_definitions(experiment_unit_test PRIVATE MSACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The runner end to end on a toy protocol with the real msact-sim and msact-policy, killed and
# resumed.
if(TARGET msact-sim AND TARGET msact-policy)
  msact_add_test(NAME experiment_run_test SOURCES experiment_run_test.cc LIBS msact_experiment
                 LABELS "experiment;integration" TIMEOUT 600)
  target_compile_definitions(experiment_run_test PRIVATE
    MSACT_EXPERIMENT_BINARY="$<TARGET_FILE:msact-experiment>"
    MSACT_TINY_MODEL="${PROJECT_SOURCE_DIR}/config/models/tiny.json")
  add_dependencies(experiment_run_test msact-experiment msact-sim msact-policy)
endif()
