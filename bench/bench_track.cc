// Tracking one frame (`facerig track`, track/): a 30k-vertex rig against a 300k-vertex frame of
// another topology (the same synthetic face, an expression, the head turned), excluding the
// frame's own reconstruction; the parts' times as counters. Baseline in the same run: plain
// non-rigid ICP of the rest mesh onto the frame (register/, no rig model). Both report the
// feature error against the truth (rig frame), so accuracy and time are compared together.
#include <benchmark/benchmark.h>

#include <cmath>

#include "bench/bench_common.h"
#include "register/nonrigid_icp.h"
#include "rig/fit_rig.h"
#include "tests/retarget/retarget_test_util.h"
#include "track/track_frame.h"
#include "track/track_take.h"

namespace facerig {
namespace {

struct Setup {
  Rig rig;
  Mesh frame;  // take frame
  HeadPose truth, start;
  RowMatrixX3d truth_features;  // rig frame
  std::vector<double> stable;
};

const Setup& GetSetup() {
  static const Setup s = [] {
    Setup x;
    const SynthFace actor = GenerateSynthFace(BuiltinIdentity(0), {}, testing::SynthOptions(30000));
    const Features features = testing::SynthFeatures(actor, 300);
    x.rig = FitRig(actor.mesh, features, nullptr, FitOptions{});
    const ExpressionWeights w = {{"jaw_open", 0.4}, {"smile_l", 0.6}};
    const Mesh truth = MakeFace(BuiltinIdentity(0), w, testing::SynthOptions(30000));
    x.truth_features.resize(x.rig.num_features(), 3);
    for (int i = 0; i < x.rig.num_features(); ++i)
      x.truth_features.row(i) = truth.V.row(x.rig.feature_vertices[i]);
    x.truth.rotation = Eigen::AngleAxisd(10.0 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
    x.truth.translation = Eigen::Vector3d(5, -3, 8);
    // The previous frame's pose: 1 degree and 2 mm away.
    x.start.rotation = Eigen::AngleAxisd(9.0 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
    x.start.translation = Eigen::Vector3d(4, -2, 7);
    x.frame = MakeFace(BuiltinIdentity(0), w, testing::SynthOptions(300000));
    for (int v = 0; v < x.frame.num_vertices(); ++v)
      x.frame.V.row(v) = x.truth.Apply(x.frame.V.row(v).transpose()).transpose();
    x.frame.N.resize(0, 3);
    std::vector<Landmark> lm;
    for (const auto& g : actor.landmarks) {
      Landmark l;
      l.name = g.name;
      l.vertex = g.vertex;
      l.position = actor.mesh.V.row(g.vertex).transpose();
      lm.push_back(l);
    }
    x.stable = StableRegion(x.rig.rest, lm);
    return x;
  }();
  return s;
}

double FeatureError(const Setup& s, const RowMatrixX3d& positions) {
  double e = 0;
  for (int i = 0; i < s.rig.num_features(); ++i) e += (positions.row(i) - s.truth_features.row(i)).norm();
  return e / s.rig.num_features();
}

void BM_TrackFrame(benchmark::State& state) {
  const Setup& s = GetSetup();
  const TrackModel model(s.rig, s.stable, s.rig.rest.V.colwise().mean().transpose());
  const RowMatrixX3d zero = RowMatrixX3d::Zero(s.rig.num_features(), 3);
  double surface_s = 0, fit_s = 0, error = 0, angle = 0;
  int n = 0;
  for (auto _ : state) {
    const double t0 = bench::Now();
    const FrameSurface surface(s.frame);
    const double t1 = bench::Now();
    const FrameFit fit = TrackFrame(model, surface, s.start, zero, nullptr, {});
    const double t2 = bench::Now();
    surface_s += t1 - t0;
    fit_s += t2 - t1;
    error = FeatureError(s, s.rig.FeatureRestPositions() + fit.displacements);
    angle = fit.pose.AngleTo(s.truth);
    ++n;
  }
  state.counters["rig_vertices"] = s.rig.num_vertices();
  state.counters["frame_vertices"] = s.frame.num_vertices();
  state.counters["surface_s"] = surface_s / n;
  state.counters["fit_s"] = fit_s / n;
  state.counters["feature_error_mm"] = error;
  state.counters["pose_error_deg"] = angle;
}
BENCHMARK(BM_TrackFrame)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// No rig model: the rest mesh, posed by the start pose, registered densely onto the frame;
// its feature vertices read back through the true pose (a best case for the baseline).
void BM_NonRigidIcpBaseline(benchmark::State& state) {
  const Setup& s = GetSetup();
  Mesh posed = s.rig.rest;
  posed.N.resize(0, 3);
  for (int v = 0; v < posed.num_vertices(); ++v)
    posed.V.row(v) = s.start.Apply(s.rig.rest.V.row(v).transpose()).transpose();
  double error = 0;
  for (auto _ : state) {
    const Registration r = RegisterNonRigid(posed, s.frame, {}, {});
    RowMatrixX3d f(s.rig.num_features(), 3);
    for (int i = 0; i < s.rig.num_features(); ++i)
      f.row(i) = s.truth.Inverse(r.V.row(s.rig.feature_vertices[i]).transpose()).transpose();
    error = FeatureError(s, f);
  }
  state.counters["feature_error_mm"] = error;
}
BENCHMARK(BM_NonRigidIcpBaseline)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

}  // namespace
}  // namespace facerig

BENCHMARK_MAIN();
