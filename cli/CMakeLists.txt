# The command implementations live in a library so tests call them in-process.
set(FACERIG_CLI_DEPS facerig::core facerig::fixtures facerig::capture facerig::landmarks facerig::rig facerig::retarget facerig::track)
facerig_add_library(NAME cli
  SOURCES
    cli_common.cc
    train_shapes.cc
    cmd_info.cc
    cmd_synth.cc
    cmd_capture.cc
    cmd_landmarks.cc
    cmd_rig.cc
    cmd_retarget.cc
    cmd_track.cc
    track_outputs.cc
    cmd_motion_join.cc
    cmd_batch.cc
    batch_manifest.cc
    batch_workflow.cc
    batch_report.cc
    cmd_run.cc
    cmd_demo.cc
    pipeline.cc
    pipeline_faces.cc
    pipeline_report.cc
    stage_common.cc
    pipeline_config.cc
    viewer_report.cc
  DEPS ${FACERIG_CLI_DEPS} CLI11::CLI11)
# The report viewer (viewer_report.cc) copies its templates and three.js (npm package `three`,
# installed by scripts/install-deps with `npm ci --prefix viewer`) into each output folder.
set(FACERIG_VIEWER_DIR "${PROJECT_SOURCE_DIR}/viewer/src" CACHE PATH
    "Templates of the report viewer (report.html, report.js, ...)")
set(FACERIG_THREE_DIR "${PROJECT_SOURCE_DIR}/viewer/node_modules/three" CACHE PATH
    "The npm package three, copied into report viewer output")
if(NOT EXISTS "${FACERIG_THREE_DIR}/build/three.module.js")
  message(WARNING "three.js not found in ${FACERIG_THREE_DIR}: `facerig demo` cannot write "
                  "report.html until `npm ci --prefix viewer` (scripts/install-deps) installs it")
endif()
target_compile_definitions(facerig_cli PRIVATE
  FACERIG_VIEWER_DIR_DEFAULT="${FACERIG_VIEWER_DIR}"
  FACERIG_THREE_DIR_DEFAULT="${FACERIG_THREE_DIR}")
# The Snakemake workflow `facerig batch` copies into each batch folder (batch_workflow.cc).
set_source_files_properties(batch_workflow.cc PROPERTIES
  COMPILE_DEFINITIONS FACERIG_BATCH_DIR_DEFAULT="${PROJECT_SOURCE_DIR}/batch")
add_executable(facerig main.cc)
target_link_libraries(facerig PRIVATE facerig::cli)
