facerig_add_test(NAME landmarks
  SOURCES
    test_sample_features.cc
    test_fiducials.cc
  DEPS
    facerig::landmarks facerig::fixtures)
