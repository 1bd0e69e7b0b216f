# tinygltf (Debian libtinygltf-dev) is used header-only: its implementation is compiled in
# export_gltf.cc, so the shared libtinygltf is not linked.
find_file(FACERIG_TINY_GLTF_H tiny_gltf.h)
if(NOT FACERIG_TINY_GLTF_H)
  message(FATAL_ERROR "tiny_gltf.h not found: install libtinygltf-dev")
endif()
facerig_add_library(NAME retarget
  SOURCES
    correspond.cc
    correspond_preview.cc
    transfer_motion.cc
    motion_io.cc
    motion_join.cc
    export_gltf.cc
  DEPS
    facerig::rig facerig::landmarks facerig::register facerig::core nlohmann_json::nlohmann_json)
target_compile_definitions(facerig_retarget PUBLIC
  TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE TINYGLTF_NO_EXTERNAL_IMAGE)
