facerig_add_test(NAME capture SOURCES test_clean.cc test_capture.cc DEPS facerig::capture facerig::fixtures)
