facerig_add_test(NAME cli SOURCES test_cli.cc DEPS facerig::cli)
target_compile_definitions(test_cli PRIVATE FACERIG_BINARY="$<TARGET_FILE:facerig>")
add_dependencies(test_cli facerig)
facerig_add_test(NAME bad_inputs SOURCES test_bad_inputs.cc DEPS facerig::core facerig::landmarks)
target_compile_definitions(test_bad_inputs PRIVATE FACERIG_BINARY="$<TARGET_FILE:facerig>")
add_dependencies(test_bad_inputs facerig)
facerig_add_test(NAME run SOURCES test_run.cc DEPS facerig::core)
target_compile_definitions(test_run PRIVATE FACERIG_BINARY="$<TARGET_FILE:facerig>")
add_dependencies(test_run facerig)
facerig_add_test(NAME track_cli SOURCES test_track_cli.cc DEPS facerig::core facerig::rig facerig::retarget)
target_compile_definitions(test_track_cli PRIVATE FACERIG_BINARY="$<TARGET_FILE:facerig>")
add_dependencies(test_track_cli facerig)
facerig_add_test(NAME train_cli SOURCES test_train_cli.cc DEPS facerig::cli)
target_compile_definitions(test_train_cli PRIVATE FACERIG_BINARY="$<TARGET_FILE:facerig>")
add_dependencies(test_train_cli facerig)
facerig_add_test(NAME batch SOURCES test_batch.cc DEPS facerig::cli)
target_compile_definitions(test_batch PRIVATE FACERIG_BINARY="$<TARGET_FILE:facerig>"
                                              FACERIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_batch facerig)
# The same day on a single-node Slurm the script brings up (root; skipped where it cannot,
# except under CI=true). After Batch.LocalTinyDay, whose outputs it compares against.
add_test(NAME Batch.SlurmDay
         COMMAND bash ${PROJECT_SOURCE_DIR}/tests/batch/slurm_day.sh $<TARGET_FILE:facerig>
                 ${CMAKE_BINARY_DIR}/test_tmp)
set_tests_properties(Batch.SlurmDay PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 400
                     DEPENDS Batch.LocalTinyDay)
