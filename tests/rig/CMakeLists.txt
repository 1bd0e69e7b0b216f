facerig_add_test(NAME rig
  SOURCES
    test_segment.cc
    test_fit.cc
    test_rig_io.cc
    test_ict.cc
  DEPS
    facerig::rig)
