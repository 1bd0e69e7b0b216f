# tinygltf (Debian libtinygltf-dev) is used header-only: its implementation is compiled in
# gltf_io.cc, so the shared libtinygltf is not linked.
find_file(FACERIG_TINY_GLTF_H tiny_gltf.h)
if(NOT FACERIG_TINY_GLTF_H)
  message(FATAL_ERROR "tiny_gltf.h not found: install libtinygltf-dev")
endif()
facerig_add_library(NAME core
  SOURCES
    errors.cc
    sha256.cc
    progress.cc
    mesh.cc
    topology.cc
    adjacency.cc
    point_grid.cc
    parallel_for.cc
    closest_point.cc
    openmesh_adapter.cc
    atomic_file.cc
    safe_path.cc
    mesh_io.cc
    ply_io.cc
    obj_io.cc
    stl_off_io.cc
    gltf_io.cc
    camera.cc
    render.cc
    preview.cc
  DEPS
    Eigen3::Eigen OpenMeshCore OpenMeshTools ${OpenCV_LIBS} nlohmann_json::nlohmann_json
    Threads::Threads OpenSSL::Crypto)
target_include_directories(facerig_core PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(facerig_core PUBLIC
  TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE TINYGLTF_NO_EXTERNAL_IMAGE)
