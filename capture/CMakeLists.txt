# facerig::capture: reconstruction outputs -> one clean face mesh.
find_package(PCL 1.13 REQUIRED COMPONENTS common io surface features search kdtree)
facerig_add_library(NAME capture
  SOURCES
    # clean stage (capture/clean_mesh.h orchestrates the steps below)
    clean_mesh.cc
    mesh_edit.cc
    fix_nonmanifold.cc
    trim_borders.cc
    remove_components.cc
    fill_holes.cc
    denoise.cc
    decimate.cc
    cluster_vertices.cc
    # capture stage (reconstruction from cameras, COLMAP and point clouds)
    organized_mesh.cc
    surface_distance.cc
    stereo_capture.cc
    structured_light_capture.cc
    colmap_io.cc
    colmap_capture.cc
    point_cloud_mesh.cc
    multiview_capture.cc
  DEPS
    facerig::core
    opencv_ximgproc opencv_structured_light opencv_features2d
    ${PCL_LIBRARIES})
