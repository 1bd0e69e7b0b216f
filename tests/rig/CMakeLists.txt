facerig_add_test(NAME rig
  SOURCES
    test_segment.cc
    test_fit.cc
    test_rig_io.cc
    test_ict.cc
  DEPS
    facerig::rig)

# The ICT-FaceKit accuracy table (scripts/ict-table runs it; not a ctest test).
if(FACERIG_BUILD_TOOLS)
  add_executable(ict_table ict_table.cc)
  target_link_libraries(ict_table PRIVATE facerig::rig)
  target_compile_definitions(ict_table PRIVATE
    FACERIG_SHARED_DATA="${FACERIG_SHARED_DATA}"
    FACERIG_TEST_TMP="${CMAKE_BINARY_DIR}/test_tmp")
endif()
