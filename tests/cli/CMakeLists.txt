facerig_add_test(NAME cli SOURCES test_cli.cc DEPS facerig::cli)
target_compile_definitions(test_cli PRIVATE FACERIG_BINARY="$<TARGET_FILE:facerig>")
add_dependencies(test_cli facerig)
