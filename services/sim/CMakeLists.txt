# msact-sim: MuJoCo 2.2 ALOHA simulator, headless EGL rendering, scripted demonstrations,
# evaluation.
# Debian's mujoco CMake package points at /usr/include/libqhull_r, which only libqhull-dev
# creates; the library itself needs nothing from it, so find header and library directly.
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
find_package(nlohmann_json REQUIRED)
find_library(EGL_LIBRARY EGL REQUIRED)
find_path(EGL_INCLUDE_DIR EGL/egl.h REQUIRED)

add_library(msact_sim
  aloha_sim.cc
  bench.cc
  camera_projection.cc
  episode_trace.cc
  evaluation.cc
  offscreen_renderer.cc
  scene_xml.cc
  scripted_demo.cc
  scripted_policy.cc
  scripted_recording.cc
  scripted_teleop.cc
  sim_service.cc
  task_rules.cc
  visual_disturbance.cc)
target_link_libraries(msact_sim
  PUBLIC msact_common msact_arm_control ${MUJOCO_LIBRARY} ${EGL_LIBRARY}
  PRIVATE nlohmann_json::nlohmann_json msact_project_options)
target_include_directories(msact_sim SYSTEM PUBLIC ${MUJOCO_INCLUDE_DIR} ${EGL_INCLUDE_DIR})

add_executable(msact-sim main.cc)
target_link_libraries(msact-sim PRIVATE msact_sim msact_build_info msact_project_options)
