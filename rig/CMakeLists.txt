facerig_add_library(NAME rig
  SOURCES
    segmentation_mesh.cc
    segment_by_paths.cc
    segment_by_planes.cc
    segment.cc
    segments_io.cc
    weight_matrix.cc
    fit_bezier.cc
    baselines.cc
    sparse_biharmonic.cc
    fit_rig.cc
    pair_folds.cc
    train_rig.cc
    rig.cc
    reconstruct.cc
    evaluate.cc
  DEPS
    facerig::core facerig::landmarks Ceres::ceres)
