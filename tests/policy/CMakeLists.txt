# Policy tests: model and checkpoints need LibTorch only; the training tests need msact_common.
msact_add_test(NAME model_config_test SOURCES model_config_test.cc LIBS msact_policy_model
               LABELS policy)
msact_add_test(NAME msact_model_test SOURCES msact_model_test.cc LIBS msact_policy_model
               LABELS policy)
msact_add_test(NAME checkpoint_test SOURCES checkpoint_test.cc LIBS msact_policy_model
               LABELS policy)
msact_add_test(NAME host_memory_test SOURCES host_memory_test.cc LIBS msact_policy_model
               LABELS policy)
msact_add_test(NAME precision_test SOURCES precision_test.cc LIBS msact_policy_model
               LABELS policy)
msact_add_test(NAME benchmark_test SOURCES benchmark_test.cc LIBS msact_policy_model
               LABELS policy)
msact_add_test(NAME synthetic_scene_test SOURCES synthetic_scene_test.cc LIBS msact_policy_model
               TIMEOUT 600 LABELS "policy;slow")
if(TARGET msact_policy_train)
  msact_add_test(NAME train_command_test SOURCES train_command_test.cc LIBS msact_policy_train
                 LABELS policy)
  msact_add_test(NAME trainer_test SOURCES trainer_test.cc LIBS msact_policy_train TIMEOUT 600
                 LABELS policy)
endif()
