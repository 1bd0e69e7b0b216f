# facerig_add_library(NAME <name> SOURCES ... DEPS ...)
#   Defines facerig_<name> with alias facerig::<name>.
function(facerig_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;DEPS" ${ARGN})
  add_library(facerig_${ARG_NAME} STATIC ${ARG_SOURCES})
  add_library(facerig::${ARG_NAME} ALIAS facerig_${ARG_NAME})
  target_include_directories(facerig_${ARG_NAME} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(facerig_${ARG_NAME} PUBLIC ${ARG_DEPS})
endfunction()

# facerig_add_test(NAME <name> SOURCES ... DEPS ...)
#   One GoogleTest executable per module, registered with ctest test by test.
function(facerig_add_test)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;DEPS" ${ARGN})
  add_executable(test_${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(test_${ARG_NAME} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_${ARG_NAME} PRIVATE
    FACERIG_SHARED_DATA="${FACERIG_SHARED_DATA}"
    FACERIG_TEST_TMP="${CMAKE_BINARY_DIR}/test_tmp")
  include(GoogleTest)
  gtest_discover_tests(test_${ARG_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endfunction()

# facerig_add_tool(NAME <name> SOURCES <files...> DEPS <targets...>)
# A table or preview generator beside the tests (scripts/ict-table, ...): not a ctest test,
# sees the shared data like one, and is built only with FACERIG_BUILD_TOOLS (the sanitizer
# build of scripts/test leaves the tools out).
function(facerig_add_tool)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;DEPS" ${ARGN})
  if(NOT FACERIG_BUILD_TOOLS)
    return()
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS})
  target_compile_definitions(${ARG_NAME} PRIVATE
    FACERIG_SHARED_DATA="${FACERIG_SHARED_DATA}"
    FACERIG_TEST_TMP="${CMAKE_BINARY_DIR}/test_tmp")
endfunction()
