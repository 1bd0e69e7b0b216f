# The command implementations live in a library so tests call them in-process.
set(FACERIG_CLI_DEPS facerig::core facerig::fixtures facerig::capture facerig::landmarks facerig::rig facerig::retarget)
facerig_add_library(NAME cli
  SOURCES
    cli_common.cc
    cmd_info.cc
    cmd_synth.cc
    cmd_capture.cc
    cmd_landmarks.cc
    cmd_rig.cc
    cmd_retarget.cc
    cmd_demo.cc
  DEPS ${FACERIG_CLI_DEPS} CLI11::CLI11)
add_executable(facerig main.cc)
target_link_libraries(facerig PRIVATE facerig::cli)
