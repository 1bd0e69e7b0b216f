find_package(dlib REQUIRED)
facerig_add_library(NAME landmarks
  SOURCES
    features_io.cc
    sample_features.cc
    expressive_region.cc
    face_frame.cc
    gltf_face.cc
    curvature.cc
    detect_fiducials.cc
    fiducials/envelope_search.cc
    colour_cues.cc
    dlib_landmarks.cc
    landmarks_io.cc
    preview.cc
  DEPS
    facerig::core nlohmann_json::nlohmann_json dlib::dlib)
