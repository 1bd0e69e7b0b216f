# tinygltf: header-only, its implementation and definitions come with facerig::core
# (core/gltf_io.cc).
facerig_add_library(NAME retarget
  SOURCES
    correspond.cc
    correspond_preview.cc
    transfer_motion.cc
    motion_io.cc
    motion_join.cc
    head_motion.cc
    export_gltf.cc
    gltf_edit.cc
    gltf_onto.cc
    gltf_onto_skin.cc
  DEPS
    facerig::rig facerig::landmarks facerig::register facerig::core nlohmann_json::nlohmann_json)
