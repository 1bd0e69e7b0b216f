facerig_add_library(NAME core
  SOURCES
    errors.cc
    sha256.cc
    progress.cc
    mesh.cc
    topology.cc
    adjacency.cc
    openmesh_adapter.cc
    atomic_file.cc
    safe_path.cc
    mesh_io.cc
    ply_io.cc
    obj_io.cc
    stl_off_io.cc
    camera.cc
    render.cc
    preview.cc
  DEPS
    Eigen3::Eigen OpenMeshCore OpenMeshTools ${OpenCV_LIBS} nlohmann_json::nlohmann_json
    Threads::Threads OpenSSL::Crypto)
target_include_directories(facerig_core PUBLIC ${OpenCV_INCLUDE_DIRS})
