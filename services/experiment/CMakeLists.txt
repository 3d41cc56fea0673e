# msact-experiment: the experiment runner (protocol, stage plan, runner, report). It runs the
# other services' executables; it links neither LibTorch nor MuJoCo.
find_package(nlohmann_json REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)

add_library(msact_experiment
  attention_analysis.cc
  child_process.cc
  experiment_runner.cc
  protocol.cc
  report.cc
  stage_plan.cc)
target_link_libraries(msact_experiment
  PUBLIC msact_common
  PRIVATE msact_stack msact_plot msact_build_info opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json OpenSSL::Crypto
          tomlplusplus::tomlplusplus msact_project_options)

add_executable(msact-experiment main.cc)
target_link_libraries(msact-experiment PRIVATE msact_experiment msact_project_options)
target_include_directories(msact_experiment SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
