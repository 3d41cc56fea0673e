# Policy tests, mirroring services/policy/: model/ needs LibTorch only; train/ needs msact_common;
# runtime/ is added by tests/CMakeLists.txt. One executable per library keeps LibTorch links few.
msact_add_test(NAME policy_model_test
  SOURCES
    model/attention_map_test.cc
    model/backbone_test.cc
    model/checkpoint_test.cc
    model/host_memory_test.cc
    model/image_ops_test.cc
    model/mac_counter_test.cc
    model/model_config_test.cc
    model/msact_model_test.cc
    model/position_encoding_test.cc
    model/precision_test.cc
    model/spatial_attention_test.cc
    model/train_step_test.cc
    model/transformer_test.cc
  LIBS msact_policy_model LABELS policy)
target_compile_definitions(policy_model_test PRIVATE MSACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The bench in its own process: it raises the peak resident memory HostMemoryTest measures.
msact_add_test(NAME policy_bench_test SOURCES model/benchmark_test.cc
               LIBS msact_policy_model LABELS policy)
target_compile_definitions(policy_bench_test PRIVATE MSACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
msact_add_test(NAME synthetic_scene_test SOURCES model/synthetic_scene_test.cc
               LIBS msact_policy_model TIMEOUT 600 LABELS "policy;slow")
if(TARGET msact_policy_train)
  msact_add_test(NAME policy_train_test
                 SOURCES train/episode_dataset_test.cc train/train_command_test.cc train/trainer_test.cc
                         train/training_log_test.cc
                 LIBS msact_policy_train TIMEOUT 600 LABELS policy)
endif()
