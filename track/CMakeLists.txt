facerig_add_library(NAME track
  SOURCES
    head_pose.cc
    feature_solve.cc
    track_frame.cc
    track_take.cc
    take_frames.cc
    take_truth.cc
    track_score.cc
  DEPS
    facerig::core facerig::capture facerig::landmarks facerig::rig facerig::register
    nlohmann_json::nlohmann_json)
