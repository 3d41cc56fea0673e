# msact_policy_model: the MSACT/ACT/SA network, checkpoints and the benchmark. Needs LibTorch
# only (plus header-only nlohmann-json), so a GPU host with just a CUDA LibTorch builds it with
# -DMSACT_BUILD_SERVICES=OFF.
find_package(Torch REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
# Imported targets are directory-scoped: make LibTorch's global so that the runtime (a sibling
# added before this directory) and tests/policy link msact_policy_model without finding it again.
foreach(target torch torch_library torch_cpu torch_cpu_library c10 torch_cuda torch_cuda_library
               c10_cuda nlohmann_json::nlohmann_json)
  if(TARGET ${target})
    set_target_properties(${target} PROPERTIES IMPORTED_GLOBAL TRUE)
  endif()
endforeach()

add_library(msact_policy_model
  model/attention_map.cc
  model/backbone.cc
  model/benchmark.cc
  model/checkpoint.cc
  model/host_memory.cc
  model/image_ops.cc
  model/mac_counter.cc
  model/model_config.cc
  model/msact_model.cc
  model/position_encoding.cc
  model/precision.cc
  model/spatial_attention.cc
  model/synthetic_scene.cc
  model/train_step.cc
  model/transformer.cc)
target_include_directories(msact_policy_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(msact_policy_model
  PUBLIC torch nlohmann_json::nlohmann_json
  PRIVATE msact_project_options)
# A training step allocates and frees the same few GB of activations every step. By default
# glibc's malloc maps blocks that large afresh each time, and first touching a fresh page costs
# more than the arithmetic: on this project's 2-core VM an 800x6x120x160 float multiply takes
# 17 ms into a reused buffer and 950 ms into a new one. Kept in glibc's heap instead
# (KeepLargeHostBuffersForReuse) they fragment it: the paper-size MSACT step peaked at 14.4 GB
# resident that way, 8.1 GB with tcmalloc, which keeps freed blocks for reuse. Sanitizer builds
# keep the sanitizer's allocator.
if(NOT MSACT_SANITIZE)
  find_library(MSACT_TCMALLOC_LIBRARY NAMES tcmalloc_minimal)
  if(MSACT_TCMALLOC_LIBRARY)
    target_link_libraries(msact_policy_model PUBLIC ${MSACT_TCMALLOC_LIBRARY})
    target_compile_definitions(msact_policy_model PUBLIC MSACT_LINKS_TCMALLOC=1)
  else()
    message(STATUS "tcmalloc (libgoogle-perftools-dev) not found: LibTorch programs use glibc "
                   "malloc, which makes CPU training several times slower")
  endif()
endif()

# msact_policy_train: dataset pipeline and training loop; reads episodes through msact_common
# (HDF5), which exists only when the services are built.
set(MSACT_POLICY_HAS_TRAIN OFF)
if(TARGET msact_common)
  set(MSACT_POLICY_HAS_TRAIN ON)
  add_library(msact_policy_train
    train/episode_dataset.cc
    train/trainer.cc
    train/training_log.cc
    train/train_command.cc)
  target_link_libraries(msact_policy_train
    PUBLIC msact_policy_model msact_common CLI11::CLI11
    PRIVATE msact_plot msact_project_options)
endif()

add_executable(msact-policy main.cc)
target_link_libraries(msact-policy PRIVATE msact_policy_model CLI11::CLI11 msact_project_options)
if(TARGET msact_build_info)
  target_link_libraries(msact-policy PRIVATE msact_build_info)
  target_compile_definitions(msact-policy PRIVATE MSACT_POLICY_HAS_BUILD_INFO=1)
endif()
if(MSACT_POLICY_HAS_TRAIN)
  target_link_libraries(msact-policy PRIVATE msact_policy_train)
  target_compile_definitions(msact-policy PRIVATE MSACT_POLICY_HAS_TRAIN=1)
endif()

# The LCM service (serve, viz, bench-e2e) lives in runtime/, built before this directory when the
# services are on.
if(TARGET msact_policy_engine)
  target_link_libraries(msact-policy PRIVATE msact_policy_engine)
  target_compile_definitions(msact-policy PRIVATE MSACT_POLICY_HAS_SERVE=1)
endif()
