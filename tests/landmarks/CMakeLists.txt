facerig_add_test(NAME landmarks
  SOURCES
    test_sample_features.cc
    test_fiducials.cc
  DEPS
    facerig::landmarks facerig::fixtures facerig::capture)

# Per-fiducial error on captured scans, the synthetic sweep and the real faces (not a ctest test).
facerig_add_tool(NAME landmarks_table SOURCES landmarks_table.cc
  DEPS facerig::landmarks facerig::fixtures facerig::capture)
