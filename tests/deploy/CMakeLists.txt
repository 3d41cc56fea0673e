# Deploy scripts, run as the user would run them.
if(TARGET msact_lcmtypes_jar)
  add_test(NAME DeployTest.LcmSpyListsTypesAndStarts
           COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/lcm_spy_test.sh" "${PROJECT_SOURCE_DIR}"
                   "${PROJECT_BINARY_DIR}")
  set_tests_properties(DeployTest.LcmSpyListsTypesAndStarts PROPERTIES TIMEOUT 60 LABELS "deploy;integration")
endif()
if(TARGET msact-stack)
  add_test(NAME DeployTest.MsactStackWrapperSystemdUnitsAndTwoHostUrl
           COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/msact_stack_wrapper_test.sh" "${PROJECT_SOURCE_DIR}"
                   "${PROJECT_BINARY_DIR}")
  set_tests_properties(DeployTest.MsactStackWrapperSystemdUnitsAndTwoHostUrl PROPERTIES
                       TIMEOUT 60 LABELS "stack;integration")
endif()
