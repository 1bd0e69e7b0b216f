facerig_add_test(NAME track SOURCES test_track.cc ict_take.cc DEPS facerig::track facerig::capture)
