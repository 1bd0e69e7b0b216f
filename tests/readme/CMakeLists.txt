# The README's walkthrough, run as written (the ```sh blocks of its "Walkthrough" section).
add_test(NAME Readme.WalkthroughRuns
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/walkthrough.sh ${PROJECT_SOURCE_DIR}/README.md
          $<TARGET_FILE:facerig> ${CMAKE_BINARY_DIR}/test_tmp/readme_walkthrough
          ${PROJECT_SOURCE_DIR}/../shared)
set_tests_properties(Readme.WalkthroughRuns PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
