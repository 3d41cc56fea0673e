# msact_viewer: the live view's state (camera feeds with attention overlays, joints, health,
# recording control), the dataset browser, the HTTP server and the page compiled in;
# msact-viewer is the thin executable.
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)
find_library(CIVETWEB_LIBRARY civetweb REQUIRED)
find_path(CIVETWEB_INCLUDE_DIR civetweb.h REQUIRED)

set(web_dir "${CMAKE_CURRENT_SOURCE_DIR}/web")
set(web_assets
  "${web_dir}/index.html|/|text/html"
  "${web_dir}/viewer.css|/viewer.css|text/css"
  "${web_dir}/viewer.js|/viewer.js|text/javascript")
set(web_files)
foreach(entry ${web_assets})
  string(REPLACE "|" ";" fields "${entry}")
  list(GET fields 0 file)
  list(APPEND web_files "${file}")
endforeach()
set(web_assets_cc "${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc")
string(JOIN "," web_assets_arg ${web_assets})
add_custom_command(
  OUTPUT "${web_assets_cc}"
  COMMAND ${CMAKE_COMMAND} "-DASSETS=${web_assets_arg}" "-DOUTPUT=${web_assets_cc}"
          -P "${CMAKE_CURRENT_SOURCE_DIR}/embed_web_assets.cmake"
  DEPENDS ${web_files} "${CMAKE_CURRENT_SOURCE_DIR}/embed_web_assets.cmake"
  COMMENT "Embedding the viewer's page"
  VERBATIM)

add_library(msact_viewer
  camera_feed.cc
  dataset_browser.cc
  health_board.cc
  http_server.cc
  joint_history.cc
  live_view.cc
  recording_control.cc
  viewer_service.cc
  "${web_assets_cc}")
target_include_directories(msact_viewer SYSTEM PRIVATE "${CIVETWEB_INCLUDE_DIR}")
target_link_libraries(msact_viewer
  PUBLIC msact_common
  PRIVATE msact_recorder nlohmann_json::nlohmann_json "${CIVETWEB_LIBRARY}" Threads::Threads
          msact_project_options)

add_executable(msact-viewer main.cc)
target_link_libraries(msact-viewer PRIVATE msact_viewer msact_project_options)
