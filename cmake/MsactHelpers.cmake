# msact_add_test(NAME name SOURCES a.cc ... LIBS lib ... [LABELS l ...])
# One GoogleTest executable beside its module; every TEST becomes one ctest entry so that
# `ctest -j` runs them in parallel.
function(msact_add_test)
  cmake_parse_arguments(ARG "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT ARG_LABELS)
    # ctest -L <service> must find every test of a service.
    message(FATAL_ERROR "msact_add_test(${ARG_NAME}): LABELS must name the service it tests")
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main
                                            msact_project_options)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  # The properties reach set_tests_properties through a generated script: a list of labels
  # must keep its semicolons escaped to arrive as one LABELS value.
  string(REPLACE ";" "\\;" labels "${ARG_LABELS}")
  gtest_discover_tests(${ARG_NAME} DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${labels}")
endfunction()
