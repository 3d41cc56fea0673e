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
  gtest_discover_tests(${ARG_NAME} DISCOVERY_TIMEOUT 60 TEST_LIST ${ARG_NAME}_TESTS
                       PROPERTIES TIMEOUT ${ARG_TIMEOUT})
  # gtest_discover_tests' PROPERTIES cannot carry a list (only the first label arrived): the
  # labels are set by a script ctest runs after the discovered tests are defined.
  set(labels_script "${CMAKE_CURRENT_BINARY_DIR}/${ARG_NAME}_labels.cmake")
  file(WRITE "${labels_script}"
       "foreach(test IN LISTS ${ARG_NAME}_TESTS)\n"
       "  set_tests_properties(\"\${test}\" PROPERTIES LABELS \"${ARG_LABELS}\")\n"
       "endforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${labels_script}")
endfunction()
