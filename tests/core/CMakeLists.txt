facerig_add_test(NAME core SOURCES test_mesh_io.cc test_mesh.cc test_render.cc test_json_int.cc test_safe_path.cc DEPS facerig::core)
