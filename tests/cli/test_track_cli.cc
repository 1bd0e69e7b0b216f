// `facerig track` end to end on a synthetic take (`facerig synth --take`): the actor's rig
// from the take's neutral, then the re-meshed frames and the stereo captures tracked, scored
// against take.json (head pose) and the true meshes (features).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Core>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/mesh_io.h"
#include "retarget/motion_io.h"
#include "rig/rig.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

int Facerig(const std::string& args, const fs::path& log) {
  const std::string cmd = std::string(FACERIG_BINARY) + " " + args + " >" + log.string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

struct Score {
  double feature_mean = 0, max_angle = 0, max_shift = 0;
};

// Tracked motion against the take's truth: features (rig frame) and head pose.
Score Compare(const facerig::Rig& rig, const facerig::FeatureMotion& m, const fs::path& take) {
  const json truth = json::parse(Slurp(take / "take.json"));
  Score s;
  int n = 0;
  const Eigen::Vector3d centre = rig.rest.V.colwise().mean().transpose();
  for (size_t k = 0; k < m.frames.size(); ++k) {
    const json& f = truth["frames"][k];
    EXPECT_EQ(f["name"], m.frame_names[k]);
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) R(a, b) = f["head_pose"]["rotation"][a][b];
      t(a) = f["head_pose"]["translation"][a];
    }
    const facerig::MotionHeadPose& p = m.head_poses[k];
    s.max_angle =
        std::max(s.max_angle, Eigen::AngleAxisd(R.transpose() * p.rotation).angle() * 180 / M_PI);
    s.max_shift =
        std::max(s.max_shift, ((R * centre + t) - (p.rotation * centre + p.translation)).norm());
    const facerig::Mesh tm = facerig::ReadMesh((take / f["truth"].get<std::string>()).string());
    for (int i = 0; i < rig.num_features(); ++i) {
      const Eigen::Vector3d x = R.transpose() * (tm.V.row(rig.feature_vertices[i]).transpose() - t);
      s.feature_mean += (m.frames[k].row(i).transpose() - x).norm();
      ++n;
    }
  }
  s.feature_mean /= std::max(1, n);
  return s;
}

TEST(TrackCli, SyntheticTakeFromMeshesAndStereo) {
  const fs::path dir = fs::path(FACERIG_TEST_TMP) / "cli" / "track";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string d = dir.string();
  const fs::path log = dir / "log.txt";
  ASSERT_EQ(Facerig("synth --out " + d +
                        " --take t --frames 8 --resolution 6000 --texture-size 128 "
                        "--captures stereo --camera-scale 0.5",
                    log),
            0)
      << Slurp(log);
  const std::string take = d + "/takes/t";
  ASSERT_EQ(
      Facerig("landmarks --in " + take + "/neutral.ply --out " + d + "/lm.json --no-dlib", log), 0)
      << Slurp(log);
  ASSERT_EQ(Facerig("sample --in " + take + "/neutral.ply --landmarks " + d + "/lm.json --out " +
                        d + "/features.json --count 120",
                    log),
            0)
      << Slurp(log);
  ASSERT_EQ(Facerig("segment --in " + take + "/neutral.ply --features " + d +
                        "/features.json --out " + d + "/segments.json",
                    log),
            0)
      << Slurp(log);
  ASSERT_EQ(
      Facerig("fit --in " + take + "/neutral.ply --features " + d + "/features.json --segments " +
                  d + "/segments.json --out " + d + "/face.rig",
              log),
      0)
      << Slurp(log);
  const facerig::Rig rig = facerig::ReadRig(d + "/face.rig");
  // Re-meshed frames: another topology and vertex order, holes, noise.
  ASSERT_EQ(Facerig("track --rig " + d + "/face.rig --take " + take + "/meshes --out " + d +
                        "/motion.json --meshes " + d + "/tracked --report " + d +
                        "/report.json "
                        "--preview " +
                        d + "/track.png",
                    log),
            0)
      << Slurp(log);
  const facerig::FeatureMotion m = facerig::ReadMotion(d + "/motion.json");
  ASSERT_EQ(m.num_frames(), 8);
  ASSERT_EQ(m.head_poses.size(), 8u);
  ASSERT_EQ(m.fits.size(), 8u);
  EXPECT_EQ(m.ids, rig.feature_ids);
  const Score s = Compare(rig, m, take);
  std::printf("synthetic take, meshes: features %.3f mm, pose max %.3f deg %.3f mm\n",
              s.feature_mean, s.max_angle, s.max_shift);
  EXPECT_LE(s.feature_mean, 0.4);
  EXPECT_LE(s.max_angle, 0.3);
  EXPECT_LE(s.max_shift, 1.2);
  for (int k = 0; k < 8; ++k) {
    char name[16];
    std::snprintf(name, sizeof name, "f%04d.ply", k);
    EXPECT_EQ(facerig::ReadMesh(d + "/tracked/" + name).num_vertices(), rig.num_vertices()) << name;
  }
  EXPECT_TRUE(fs::exists(d + "/track.png"));
  const json report = json::parse(Slurp(d + "/report.json"));
  EXPECT_EQ(report["frames"].size(), 8u);
  EXPECT_EQ(report["frame_kind"], "mesh");
  // The same take through its stereo captures: each frame reconstructed, then tracked.
  ASSERT_EQ(Facerig("track --rig " + d + "/face.rig --take " + take + "/stereo --out " + d +
                        "/motion_stereo.json --max-bad-frames 8",
                    log),
            0)
      << Slurp(log);
  const facerig::FeatureMotion ms = facerig::ReadMotion(d + "/motion_stereo.json");
  const Score ss = Compare(rig, ms, take);
  std::printf("synthetic take, stereo: features %.3f mm, pose max %.3f deg %.3f mm\n",
              ss.feature_mean, ss.max_angle, ss.max_shift);
  EXPECT_LE(ss.feature_mean, 1.5);
  EXPECT_LE(ss.max_angle, 1.6);
  EXPECT_LE(ss.max_shift, 3.5);
  // `reconstruct` reads the tracked motion unchanged.
  ASSERT_EQ(Facerig("reconstruct --rig " + d + "/face.rig --motion " + d + "/motion.json --out " +
                        d + "/rec",
                    log),
            0)
      << Slurp(log);
  EXPECT_TRUE(fs::exists(d + "/rec/f0003.ply"));
}

}  // namespace
