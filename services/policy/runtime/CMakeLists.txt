# The policy service runtime: LCM inputs, observation assembly, inference thread, temporal
# ensembling, introspection. msact_policy_runtime has no LibTorch (tested with fake backends);
# msact_policy_engine runs checkpoints with LibTorch.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)

add_library(msact_policy_runtime
  attention_viz.cc
  inference_worker.cc
  observation_assembler.cc
  policy_service.cc
  temporal_ensembler.cc)
target_link_libraries(msact_policy_runtime
  PUBLIC msact_common
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs msact_project_options)
target_include_directories(msact_policy_runtime SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

if(MSACT_BUILD_POLICY)
  add_library(msact_policy_engine
    policy_engine.cc
    serve_command.cc)
  target_link_libraries(msact_policy_engine
    PUBLIC msact_policy_runtime
    PRIVATE msact_policy_model opencv_core opencv_imgproc msact_project_options)
  target_include_directories(msact_policy_engine SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()
