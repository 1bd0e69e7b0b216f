facerig_add_test(NAME capture SOURCES test_clean.cc test_capture.cc test_cluster_vertices.cc DEPS facerig::capture facerig::fixtures)
