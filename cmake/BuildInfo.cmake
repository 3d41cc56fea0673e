# cmake -DSOURCE_DIR=... -DOUT=... -P BuildInfo.cmake: writes OUT, defining msact::BuildCommit(),
# with the source tree's git commit; rewrites it only when the commit changed, so an unchanged
# tree rebuilds nothing.
execute_process(COMMAND git -C "${SOURCE_DIR}" describe --always --dirty --abbrev=12
                OUTPUT_VARIABLE commit OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE status)
if(NOT status EQUAL 0 OR commit STREQUAL "")
  set(commit "unknown")
endif()
set(text "#include \"services/common/build_info.h\"\nnamespace msact {\nconst char* BuildCommit() { return \"${commit}\"; }\n}  // namespace msact\n")
set(old "")
if(EXISTS "${OUT}")
  file(READ "${OUT}" old)
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUT}" "${text}")
endif()
