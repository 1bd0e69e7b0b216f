// The ICT-FaceKit take of tests/track/ict_take.h.
#include "tests/track/ict_take.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <random>

#include "capture/decimate.h"
#include "rig/fit_rig.h"
#include "rig/segment.h"
#include "tests/rig/ict_data.h"

namespace facerig::testing {

namespace {

// Smooth head motion over t in [0, 1]: yaw, pitch about the face's centre, translation.
HeadPose PoseAt(double t, const Eigen::Vector3d& centre) {
  const double yaw = 15.0 * std::sin(2 * M_PI * t) * M_PI / 180.0;
  const double pitch = 10.0 * std::sin(2 * M_PI * 0.5 * t + 0.7) * M_PI / 180.0;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  const Eigen::Vector3d shift(20.0 * std::sin(2 * M_PI * t + 1.1),
                              12.0 * std::sin(2 * M_PI * 0.5 * t),
                              15.0 * std::sin(2 * M_PI * t + 2.0));
  HeadPose p;
  p.rotation = R;
  p.translation = centre - R * centre + shift;
  return p;
}

// The scan of a frame: decimated (another topology), a hole cut, vertices shuffled, noise.
Mesh Rescan(Mesh m, const IctTakeOptions& o, std::mt19937& rng, const Eigen::Vector3d& hole_at) {
  DecimateOptions d;
  d.target_vertices = static_cast<int>(o.keep * m.num_vertices());
  Decimate(m, d);
  std::vector<bool> keep(m.num_faces(), true);
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d c = (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))) / 3.0;
    if ((c - hole_at).norm() < o.hole_mm) keep[f] = false;
  }
  m = SubMesh(m, keep);
  std::vector<int> order(m.num_vertices());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<int> new_of(order.size());
  RowMatrixX3d V(m.num_vertices(), 3);
  std::uniform_real_distribution<double> noise(-o.noise_mm, o.noise_mm);
  for (size_t i = 0; i < order.size(); ++i) {
    new_of[order[i]] = static_cast<int>(i);
    V.row(i) = m.V.row(order[i]) + Eigen::RowVector3d(noise(rng), noise(rng), noise(rng));
  }
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) m.F(f, c) = new_of[m.F(f, c)];
  m.V = V;
  m.N.resize(0, 3);
  m.C.resize(0, 3);
  return m;
}

}  // namespace

const IctTake& LoadIctTake(const IctTakeOptions& o) {
  static std::map<std::tuple<int, int, unsigned>, IctTake> cache;
  auto key = std::make_tuple(o.frames, o.features, o.seed);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  IctTake& take = cache[key];
  const IctData& d = LoadIctData(FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
  if (!d.ok) return take;
  const Features features = IctFeatures(d, o.features);
  const Segmentation seg = SegmentMesh(d.face, features);
  take.rig = FitRig(d.face, features, &seg);
  const Eigen::Vector3d centre = d.face.V.colwise().mean().transpose();
  std::mt19937 rng(o.seed);
  // Expressions eased in and out, two at a time, by name so the take is the same every run.
  auto shape = [&](const std::string& name) -> const Mesh& {
    for (size_t i = 0; i < d.names.size(); ++i)
      if (d.names[i] == name) return d.expressions[i];
    return d.face;
  };
  const Mesh& jaw = shape("jawOpen");
  const Mesh& smile = shape("mouthSmile_L");
  const Mesh& brow = shape("browInnerUp_R");
  for (int k = 0; k < o.frames; ++k) {
    const double t = o.frames > 1 ? static_cast<double>(k) / (o.frames - 1) : 0.0;
    const double ease = std::pow(std::sin(M_PI * t), 2);
    const double wj = 0.8 * ease, ws = 0.6 * std::pow(std::sin(M_PI * std::min(1.0, 1.6 * t)), 2),
                 wb = 0.7 * std::pow(std::sin(M_PI * std::max(0.0, 1.5 * t - 0.5)), 2);
    Mesh truth = d.face;
    truth.V += wj * (jaw.V - d.face.V) + ws * (smile.V - d.face.V) + wb * (brow.V - d.face.V);
    const HeadPose pose = PoseAt(t, centre);
    Mesh scan = truth;
    for (int v = 0; v < scan.num_vertices(); ++v)
      scan.V.row(v) = pose.Apply(truth.V.row(v).transpose()).transpose();
    // The hole wanders over the cheek from frame to frame.
    const int hole_vertex = d.landmarks[2 + (k % 3)];
    take.scans.push_back(Rescan(scan, o, rng, scan.V.row(hole_vertex).transpose()));
    take.poses.push_back(pose);
    RowMatrixX3d f(take.rig.num_features(), 3);
    for (int i = 0; i < take.rig.num_features(); ++i)
      f.row(i) = truth.V.row(take.rig.feature_vertices[i]);
    take.features.push_back(f);
    take.surfaces.push_back(truth.V);
    char name[16];
    std::snprintf(name, sizeof name, "f%04d", k);
    take.names.push_back(name);
  }
  take.ok = true;
  return take;
}

}  // namespace facerig::testing
