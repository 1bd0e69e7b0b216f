facerig_add_test(NAME register
  SOURCES
    test_nonrigid_icp.cc
  DEPS
    facerig::register facerig::fixtures)
