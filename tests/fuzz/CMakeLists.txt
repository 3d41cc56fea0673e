# Hostile input across services: LCM traffic to every subscribing process, damaged episode files
# to every tool that reads them. Real processes, real udpm, real HDF5.
msact_add_test(NAME lcm_fuzz_test SOURCES lcm_fuzz_test.cc LIBS msact_common
               LABELS "fuzz;integration" TIMEOUT 300)
target_compile_definitions(lcm_fuzz_test PRIVATE
  MSACT_SIM_BINARY="$<TARGET_FILE:msact-sim>"
  MSACT_RECORDER_BINARY="$<TARGET_FILE:msact-recorder>"
  MSACT_POLICY_BINARY="$<TARGET_FILE:msact-policy>"
  MSACT_ARM_BRIDGE_BINARY="$<TARGET_FILE:msact-arm-bridge>"
  MSACT_VIEWER_BINARY="$<TARGET_FILE:msact-viewer>")
add_dependencies(lcm_fuzz_test msact-sim msact-recorder msact-policy msact-arm-bridge
                 msact-viewer)

msact_add_test(NAME episode_fuzz_test SOURCES episode_fuzz_test.cc LIBS msact_common
               LABELS "fuzz;integration" TIMEOUT 300)
target_compile_definitions(episode_fuzz_test PRIVATE
  MSACT_SIM_BINARY="$<TARGET_FILE:msact-sim>"
  MSACT_RECORDER_BINARY="$<TARGET_FILE:msact-recorder>"
  MSACT_DATASET_BINARY="$<TARGET_FILE:msact-dataset>"
  MSACT_POLICY_BINARY="$<TARGET_FILE:msact-policy>")
add_dependencies(episode_fuzz_test msact-sim msact-recorder msact-dataset msact-policy)
