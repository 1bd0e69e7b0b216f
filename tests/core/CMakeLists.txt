facerig_add_test(NAME core SOURCES test_mesh_io.cc test_mesh.cc test_render.cc DEPS facerig::core)
