facerig_add_test(NAME retarget
  SOURCES
    test_correspond.cc
    test_motion_io.cc
    test_motion_join.cc
    test_export_gltf.cc
    test_gltf_onto.cc
    test_retarget_synth.cc
    test_ict_retarget.cc
    test_ict_correspond.cc
    test_retarget_other.cc
  DEPS
    facerig::retarget facerig::fixtures)
# The glTF-Validator is installed on first use into the build folder (npm, needs the network);
# the validator test skips with a message when node/npm or the network is unavailable. The
# obj2gltf test uses viewer/node_modules (scripts/install-deps) and skips without it.
target_compile_definitions(test_retarget PRIVATE
  FACERIG_NPM_DIR="${CMAKE_BINARY_DIR}/npm"
  FACERIG_GLTF_VALIDATOR_JS="${CMAKE_CURRENT_SOURCE_DIR}/validate_gltf.js"
  FACERIG_BLENDER_CHECK_PY="${CMAKE_CURRENT_SOURCE_DIR}/blender_check.py"
  FACERIG_VIEWER_NODE_MODULES="${PROJECT_SOURCE_DIR}/viewer/node_modules")

# The ICT-FaceKit identity -> identity retargeting table (scripts/ict-retarget-table runs it;
# not a ctest test: test_retarget's IctRetarget.* runs a few shapes).
facerig_add_tool(NAME ict_retarget_table SOURCES ict_retarget_table.cc DEPS facerig::retarget)

# ICT actor retargeted onto the MediaPipe canonical face and the Lee Perry-Smith scan: previews
# (scripts/retarget-previews runs it; test_retarget's IctOnto.* runs the same checks).
facerig_add_tool(NAME retarget_previews SOURCES retarget_previews.cc DEPS facerig::retarget)

# `correspond` on ICT identity pairs against the true correspondence, dense registration and
# feature-only ICP (scripts/ict-correspond-table; test_retarget's IctCorrespond.* asserts).
facerig_add_tool(NAME ict_correspond_table SOURCES ict_correspond_table.cc DEPS facerig::retarget)
