facerig_add_test(NAME retarget
  SOURCES
    test_correspond.cc
    test_motion_io.cc
    test_export_gltf.cc
    test_retarget_synth.cc
    test_ict_retarget.cc
    test_retarget_other.cc
  DEPS
    facerig::retarget facerig::fixtures)
# The glTF-Validator is installed on first use into the build folder (npm, needs the network);
# the validator test skips with a message when node/npm or the network is unavailable.
target_compile_definitions(test_retarget PRIVATE
  FACERIG_NPM_DIR="${CMAKE_BINARY_DIR}/npm"
  FACERIG_GLTF_VALIDATOR_JS="${CMAKE_CURRENT_SOURCE_DIR}/validate_gltf.js")

# The table and preview generators below are left out of the sanitizer build
# (FACERIG_BUILD_TOOLS=OFF in scripts/test).
if(FACERIG_BUILD_TOOLS)
  # The ICT-FaceKit identity -> identity retargeting table (scripts/ict-retarget-table runs it;
  # not a ctest test: test_retarget's IctRetarget.* runs a few shapes).
  add_executable(ict_retarget_table ict_retarget_table.cc)
  target_link_libraries(ict_retarget_table PRIVATE facerig::retarget)
  target_compile_definitions(ict_retarget_table PRIVATE
    FACERIG_SHARED_DATA="${FACERIG_SHARED_DATA}"
    FACERIG_TEST_TMP="${CMAKE_BINARY_DIR}/test_tmp")

  # ICT actor retargeted onto the MediaPipe canonical face and the Lee Perry-Smith scan: previews
  # (scripts/retarget-previews runs it; test_retarget's IctOnto.* runs the same checks).
  add_executable(retarget_previews retarget_previews.cc)
  target_link_libraries(retarget_previews PRIVATE facerig::retarget)
  target_compile_definitions(retarget_previews PRIVATE
    FACERIG_SHARED_DATA="${FACERIG_SHARED_DATA}"
    FACERIG_TEST_TMP="${CMAKE_BINARY_DIR}/test_tmp")
endif()
