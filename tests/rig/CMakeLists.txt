facerig_add_test(NAME rig
  SOURCES
    test_segment.cc
    test_fit.cc
    test_rig_io.cc
    test_ict.cc
    test_train.cc
    test_ict_train.cc
  DEPS
    facerig::rig)

# The ICT-FaceKit accuracy table (scripts/ict-table runs it; not a ctest test).
facerig_add_tool(NAME ict_table SOURCES ict_table.cc DEPS facerig::rig)
