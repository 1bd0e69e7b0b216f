# The report viewer: WriteViewerReport in-process, and the demo's report.html in headless
# Chromium (playwright-core and gltf-validator from viewer/node_modules: npm ci --prefix viewer).
facerig_add_test(NAME viewer SOURCES test_viewer.cc DEPS facerig::cli)
target_compile_definitions(test_viewer PRIVATE
  FACERIG_BINARY="$<TARGET_FILE:facerig>"
  FACERIG_VIEWER_NODE_MODULES="${PROJECT_SOURCE_DIR}/viewer/node_modules"
  FACERIG_BROWSER_CHECK_JS="${CMAKE_CURRENT_SOURCE_DIR}/browser_check.mjs"
  FACERIG_GLTF_VALIDATOR_JS="${PROJECT_SOURCE_DIR}/tests/retarget/validate_gltf.js")
add_dependencies(test_viewer facerig)
