facerig_add_test(NAME landmarks
  SOURCES
    test_sample_features.cc
  DEPS
    facerig::landmarks)
