facerig_add_test(NAME retarget
  SOURCES
    test_correspond.cc
    test_motion_io.cc
    test_export_gltf.cc
    test_retarget_synth.cc
  DEPS
    facerig::retarget facerig::fixtures)
# The glTF-Validator is installed on first use into the build folder (npm, needs the network);
# the validator test skips with a message when node/npm or the network is unavailable.
target_compile_definitions(test_retarget PRIVATE
  FACERIG_NPM_DIR="${CMAKE_BINARY_DIR}/npm"
  FACERIG_GLTF_VALIDATOR_JS="${CMAKE_CURRENT_SOURCE_DIR}/validate_gltf.js")
