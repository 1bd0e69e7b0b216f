facerig_add_library(NAME register
  SOURCES
    surface_locator.cc
    nonrigid_icp.cc
  DEPS
    facerig::core)
