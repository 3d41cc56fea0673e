# msact_common: the runtime every service links (LCM node, validation, heartbeat, config,
# logging, clock and rate loop, image codec, HDF5 episode I/O).
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(libjpeg-turbo REQUIRED)

# The .lcm definitions are embedded so that lcm_wire_check parses exactly what lcm-gen compiled.
set(schema_header "${CMAKE_CURRENT_BINARY_DIR}/generated/services/common/lcm_schemas.h")
set(schema_text "#pragma once\n// Generated from lcmtypes/*.lcm by services/common/CMakeLists.txt.\nnamespace msact {\ninline const char* const kLcmSchemaSources[] = {\n")
foreach(lcm_file ${MSACT_LCM_FILES})
  file(READ "${lcm_file}" lcm_text)
  string(APPEND schema_text "R\"lcm(${lcm_text})lcm\",\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${lcm_file}")
endforeach()
string(APPEND schema_text "};\n}  // namespace msact\n")
file(WRITE "${schema_header}.tmp" "${schema_text}")
file(COPY_FILE "${schema_header}.tmp" "${schema_header}" ONLY_IF_DIFFERENT)

add_library(msact_common
  checkpoint_dir.cc
  clock.cc
  episode_files.cc
  episode_hdf5.cc
  episode_reader.cc
  episode_write_lock.cc
  episode_writer.cc
  flag_vocabulary.cc
  heartbeat_state.cc
  image.cc
  image_codec.cc
  lcm_node.cc
  lcm_wire_check.cc
  logging.cc
  message_validation.cc
  progress.cc
  rate_loop.cc
  robot_spec.cc
  service_options.cc
  shutdown.cc
  statistics.cc)
target_include_directories(msact_common PUBLIC "${PROJECT_SOURCE_DIR}"
                                               "${CMAKE_CURRENT_BINARY_DIR}/generated")
target_include_directories(msact_common SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(msact_common
  PUBLIC msact_lcmtypes spdlog::spdlog CLI11::CLI11 ${HDF5_C_LIBRARIES}
  PRIVATE nlohmann_json::nlohmann_json libjpeg-turbo::turbojpeg msact_project_options)

# msact_plot: PNG line plots (loss curves, success-vs-step curves), kept apart so that the
# services that draw nothing do not link OpenCV.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(msact_plot line_plot.cc)
target_include_directories(msact_plot PUBLIC "${PROJECT_SOURCE_DIR}")
target_include_directories(msact_plot SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(msact_plot
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs msact_project_options)

# msact_build_info: BuildCommit(), regenerated at every build; only tools that record results
# (msact-experiment) link it, so a commit does not relink every service.
set(build_info_source "${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.cc")
add_custom_target(msact_build_info_source
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${build_info_source}
          -P ${PROJECT_SOURCE_DIR}/cmake/BuildInfo.cmake
  BYPRODUCTS ${build_info_source}
  COMMENT "build commit")
add_library(msact_build_info STATIC ${build_info_source})
target_include_directories(msact_build_info PUBLIC "${PROJECT_SOURCE_DIR}")
add_dependencies(msact_build_info msact_build_info_source)
