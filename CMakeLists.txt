cmake_minimum_required(VERSION 3.18)
project(msact LANGUAGES C CXX VERSION 0.1.0)

# One build for the whole stack. Each option turns off what a host lacks: a GPU host with only a
# CUDA LibTorch builds the policy model library and its benchmark with
#   -DMSACT_BUILD_SERVICES=OFF -DCMAKE_PREFIX_PATH=/path/to/libtorch
option(MSACT_BUILD_SERVICES "LCM services (needs LCM, OpenCV, HDF5, TurboJPEG, spdlog, CLI11)" ON)
option(MSACT_BUILD_POLICY "MSACT model, training and policy service (needs LibTorch)" ON)
option(MSACT_BUILD_SIM "MuJoCo simulator service (needs MuJoCo 2.2 + EGL)" ON)
option(MSACT_BUILD_TESTS "GoogleTest unit and integration tests" ON)
option(MSACT_WERROR "Treat warnings in project code as errors" ON)
set(MSACT_SANITIZE "" CACHE STRING
    "Sanitizers for all code built here: address,undefined or thread (deploy/check)")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# Every msact-* executable lands in <build>/bin, where the deploy scripts look for them.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

if(MSACT_SANITIZE)
  # GCC 12's -Wmaybe-uninitialized misfires on sanitized libstdc++ code (std::function inside
  # std::regex): a known false positive, not a finding.
  add_compile_options(-fsanitize=${MSACT_SANITIZE} -fno-omit-frame-pointer -Wno-maybe-uninitialized)
  add_link_options(-fsanitize=${MSACT_SANITIZE})
  if(MSACT_SANITIZE MATCHES "undefined")
    # Undefined behaviour fails the test that shows it, instead of a line in its log. The vptr
    # check stays off: it reports every LCM subscription callback (LCM's own
    # LCMMHUntypedSubscription, and LcmNode's TypedSubscription reached through it) as an object
    # of the wrong dynamic type, which the code does not show; see DEVELOPING.md.
    add_compile_options(-fno-sanitize-recover=undefined -fno-sanitize=vptr)
    add_link_options(-fno-sanitize=vptr)
  endif()
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Warnings apply to project targets only (msact_project_options), never to generated or
# third-party code.
add_library(msact_project_options INTERFACE)
target_compile_options(msact_project_options INTERFACE -Wall -Wextra -Wpedantic)
if(MSACT_WERROR)
  target_compile_options(msact_project_options INTERFACE -Werror)
endif()

if(MSACT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(MsactHelpers)

if(MSACT_BUILD_SERVICES)
  add_subdirectory(lcmtypes)
  add_subdirectory(services/common)
endif()
if(MSACT_BUILD_SERVICES)
  # The service runtime first: msact-policy (services/policy) links it when it exists. Its
  # LibTorch half (the engine) only with MSACT_BUILD_POLICY.
  add_subdirectory(services/policy/runtime)
endif()
if(MSACT_BUILD_POLICY AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/services/policy/CMakeLists.txt")
  add_subdirectory(services/policy)
endif()
foreach(service arm_control sim recorder arm_bridge camera stack experiment viewer)
  if(MSACT_BUILD_SERVICES AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/services/${service}/CMakeLists.txt")
    if(service STREQUAL "sim" AND NOT MSACT_BUILD_SIM)
      continue()
    endif()
    add_subdirectory(services/${service})
  endif()
endforeach()
if(MSACT_BUILD_TESTS)
  add_subdirectory(tests)
endif()
