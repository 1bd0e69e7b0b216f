// JoinMotions (retarget/motion_join.h): chunks joined in order, border steps measured against
// the steps inside the chunks, and the chunks that cannot be joined refused.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "core/errors.h"
#include "retarget/motion_join.h"

namespace facerig {
namespace {

// `n` frames named from `first`, the head turning `deg_per_frame` about y from `start_deg`.
FeatureMotion Chunk(int first, int n, double start_deg, double deg_per_frame) {
  FeatureMotion m;
  m.ids = {7, 9};
  for (int f = 0; f < n; ++f) {
    m.frame_names.push_back("f" + std::to_string(first + f));
    RowMatrixX3d p(2, 3);
    p << 0, 0, 100, 10, 0, 100;
    m.frames.push_back(p);
    MotionHeadPose pose;
    pose.rotation =
        Eigen::AngleAxisd((start_deg + f * deg_per_frame) * M_PI / 180, Eigen::Vector3d::UnitY())
            .toRotationMatrix();
    m.head_poses.push_back(pose);
    m.fits.push_back({0.1, 0.2, 1.0, f == 0 ? "landmarks" : "previous", {}});
  }
  return m;
}

TEST(MotionJoin, ContinuousChunksJoinUnflagged) {
  const MotionJoinResult r =
      JoinMotions({Chunk(0, 3, 0, 1), Chunk(3, 3, 3, 1), Chunk(6, 2, 6, 1)}, {"a", "b", "c"});
  ASSERT_EQ(r.motion.num_frames(), 8);
  EXPECT_EQ(r.motion.frame_names[3], "f3");
  EXPECT_EQ(r.motion.head_poses.size(), 8u);
  EXPECT_EQ(r.motion.fits[3].start, "landmarks");
  ASSERT_EQ(r.borders.size(), 2u);
  EXPECT_EQ(r.borders[0].frame, "f3");
  EXPECT_NEAR(r.borders[0].step.deg, 1.0, 1e-9);
  EXPECT_NEAR(r.max_inner.deg, 1.0, 1e-9);
  EXPECT_EQ(r.flagged, 0);
}

TEST(MotionJoin, AJumpAtABorderIsFlagged) {
  // The second chunk starts 5 degrees off: over 2 x 1 + 0.5 degrees.
  const MotionJoinResult r = JoinMotions({Chunk(0, 3, 0, 1), Chunk(3, 3, 8, 1)}, {"a", "b"});
  ASSERT_EQ(r.borders.size(), 1u);
  EXPECT_NEAR(r.borders[0].step.deg, 6.0, 1e-9);
  EXPECT_TRUE(r.borders[0].flagged);
  EXPECT_EQ(r.flagged, 1);
  // The head turns about y through the features' centroid's distance from the axis.
  EXPECT_NEAR(r.borders[0].step.mm, 2 * std::hypot(5.0, 100.0) * std::sin(3.0 * M_PI / 180), 1e-6);
}

TEST(MotionJoin, RefusesChunksThatDoNotBelongTogether) {
  FeatureMotion other = Chunk(3, 2, 3, 1);
  other.ids = {7, 8};
  EXPECT_THROW(JoinMotions({Chunk(0, 3, 0, 1), other}, {"a", "b"}), InvalidInput);
  EXPECT_THROW(JoinMotions({Chunk(0, 3, 0, 1), Chunk(2, 2, 2, 1)}, {"a", "b"}), InvalidInput);
  FeatureMotion no_poses = Chunk(3, 2, 3, 1);
  no_poses.head_poses.clear();
  EXPECT_THROW(JoinMotions({Chunk(0, 3, 0, 1), no_poses}, {"a", "b"}), InvalidInput);
  EXPECT_THROW(JoinMotions({}, {}), InvalidInput);
}

}  // namespace
}  // namespace facerig
