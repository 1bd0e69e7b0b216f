// Tests of the capture stage: organised meshing, surface distance, stereo, structured light,
// COLMAP IO, point cloud meshing and multi-view.
#include <gtest/gtest.h>

#include "capture/colmap_io.h"
#include "capture/multiview_capture.h"
#include "capture/organized_mesh.h"
#include "capture/point_cloud_mesh.h"
#include "capture/stereo_capture.h"
#include "capture/structured_light_capture.h"
#include "capture/surface_distance.h"

namespace facerig {
namespace {

TEST(Capture, DefaultsAreValid) {
  EXPECT_TRUE(OrganizedMeshOptions().Check());
  EXPECT_TRUE(SurfaceDistanceOptions().Check());
  EXPECT_TRUE(StereoCaptureOptions().Check());
  EXPECT_TRUE(StructuredLightCaptureOptions().Check());
  EXPECT_TRUE(PointCloudMeshOptions().Check());
  EXPECT_TRUE(ColmapCaptureOptions().Check());
  EXPECT_TRUE(MultiviewCaptureOptions().Check());
}

}  // namespace
}  // namespace facerig
