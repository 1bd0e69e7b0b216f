// Speed of retargeting one frame after the fit (target <= 1 ms for a 100k-vertex target):
// the actor's feature displacements mapped through the `local` transfer (the default frame:
// one 3x3 map per target feature), then eq. (6) on the target rig, one thread.
//
// Actor: synthetic identity 0 (10k vertices), 300 features by FPS seeded with the fiducials;
// target: synthetic identity 3 at 100k vertices (another topology), features placed by
// Correspond() from the ground-truth fiducials, rig `bezier2` fitted on them. The frame is the
// actor's jaw_open 0.5 + smile. Setup (correspond, fit) is outside the timed loop.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <vector>

#include "bench/bench_common.h"
#include "retarget/correspond.h"
#include "retarget/transfer_motion.h"
#include "rig/fit_rig.h"
#include "rig/weight_matrix.h"
#include "tests/retarget/retarget_test_util.h"

namespace facerig {
namespace {

struct Setup {
  Mesh actor;
  Features actor_features;
  Rig target_rig;
  FeatureTransfer transfer;
  PackedWeights packed;
  FeatureMotion motion;          // one frame
  RowMatrixX3d actor_disp;       // #Fa by 3
  double correspond_s = 0, fit_s = 0, transfer_build_s = 0;
};

const Setup& GetSetup() {
  static const Setup s = [] {
    Setup x;
    const SynthFace actor =
        GenerateSynthFace(BuiltinIdentity(0), {}, testing::SynthOptions(10000));
    const SynthFace target =
        GenerateSynthFace(BuiltinIdentity(3), {}, testing::SynthOptions(100000));
    x.actor = actor.mesh;
    x.actor_features = testing::SynthFeatures(actor, 300);
    const double t0 = bench::Now();
    const Correspondence c =
        Correspond(actor.mesh, x.actor_features, testing::TruthLandmarks(actor), target.mesh,
                   testing::TruthLandmarks(target));
    const double t1 = bench::Now();
    x.target_rig = FitRig(target.mesh, c.target_features, nullptr, FitOptions{});
    x.fit_s = bench::Now() - t1;
    x.correspond_s = t1 - t0;
    const double t2 = bench::Now();
    x.transfer = BuildFeatureTransfer(c, actor.mesh, x.actor_features, x.target_rig);
    x.transfer_build_s = bench::Now() - t2;
    x.packed = PackWeights(x.target_rig.weights);
    const Mesh frame = MakeFace(BuiltinIdentity(0), {{"jaw_open", 0.5}, {"smile_l", 1.0},
                                                      {"smile_r", 1.0}},
                                testing::SynthOptions(10000));
    x.motion = MotionFromMeshes(x.actor_features, {frame}, {"frame"});
    x.actor_disp = ActorDisplacements(x.motion, x.actor_features).at(0);
    return x;
  }();
  return s;
}

void Counters(benchmark::State& state) {
  const Setup& s = GetSetup();
  state.counters["vertices"] = s.target_rig.num_vertices();
  state.counters["features"] = s.target_rig.num_features();
  state.counters["nnz"] = s.target_rig.weights.nonZeros();
  state.counters["correspond_s"] = s.correspond_s;
  state.counters["fit_s"] = s.fit_s;
  state.counters["transfer_build_s"] = s.transfer_build_s;
}

// Transfer (`local`) + eq. (6), packed product (the kernel `facerig reconstruct` and
// `facerig retarget` use).
void BM_RetargetFramePacked(benchmark::State& state) {
  const Setup& s = GetSetup();
  std::vector<double> out(3 * s.target_rig.num_vertices());
  for (auto _ : state) {
    const RowMatrixX3d d = s.transfer.Apply(s.actor_disp);
    ApplyPackedWeights(s.packed, s.target_rig.rest.V.data(), d.data(), out.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  Counters(state);
  state.SetLabel(PackedWeightsKernel());
}
BENCHMARK(BM_RetargetFramePacked)->Unit(benchmark::kMicrosecond);

// Transfer (`local`) + eq. (6), CSR product (Rig::ApplyInto).
void BM_RetargetFrameCsr(benchmark::State& state) {
  const Setup& s = GetSetup();
  std::vector<double> out(3 * s.target_rig.num_vertices());
  for (auto _ : state) {
    const RowMatrixX3d d = s.transfer.Apply(s.actor_disp);
    s.target_rig.ApplyInto(d.data(), out.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  Counters(state);
}
BENCHMARK(BM_RetargetFrameCsr)->Unit(benchmark::kMicrosecond);

// What `facerig retarget` calls per frame: RetargetMotion (feature motion -> actor
// displacements -> transfer) and RigEvaluator::Apply (the packed product, packed once per rig;
// allocates the #V by 3 result).
void BM_RetargetFrameApi(benchmark::State& state) {
  const Setup& s = GetSetup();
  static const RigEvaluator eval(s.target_rig);
  for (auto _ : state) {
    const RetargetResult r = RetargetMotion(s.transfer, s.motion, s.actor_features);
    RowMatrixX3d V = eval.Apply(r.feature_displacements[0]);
    benchmark::DoNotOptimize(V.data());
    benchmark::ClobberMemory();
  }
  Counters(state);
  state.SetLabel(PackedWeightsKernel());
}
BENCHMARK(BM_RetargetFrameApi)->Unit(benchmark::kMicrosecond);

// The same through Rig::Apply (the CSR product `facerig retarget` used before).
void BM_RetargetFrameApiCsr(benchmark::State& state) {
  const Setup& s = GetSetup();
  for (auto _ : state) {
    const RetargetResult r = RetargetMotion(s.transfer, s.motion, s.actor_features);
    RowMatrixX3d V = s.target_rig.Apply(r.feature_displacements[0]);
    benchmark::DoNotOptimize(V.data());
    benchmark::ClobberMemory();
  }
  Counters(state);
}
BENCHMARK(BM_RetargetFrameApiCsr)->Unit(benchmark::kMicrosecond);

// The transfer alone (300 3x3 maps).
void BM_TransferLocal(benchmark::State& state) {
  const Setup& s = GetSetup();
  for (auto _ : state) {
    RowMatrixX3d d = s.transfer.Apply(s.actor_disp);
    benchmark::DoNotOptimize(d.data());
  }
  Counters(state);
}
BENCHMARK(BM_TransferLocal)->Unit(benchmark::kMicrosecond);

// `correspond` of two 30k-vertex faces (synthetic identities 0 and 3, different meshes of the
// same resolution, 300 features, the ground-truth fiducials): similarity, landmark warp, dense
// non-rigid registration, features read off. Threads: hardware concurrency (2 cores in CI).
void BM_Correspond30k(benchmark::State& state) {
  static const SynthFace actor =
      GenerateSynthFace(BuiltinIdentity(0), {}, testing::SynthOptions(30000));
  static const SynthFace target =
      GenerateSynthFace(BuiltinIdentity(3), {}, testing::SynthOptions(30000));
  static const Features features = testing::SynthFeatures(actor, 300);
  Correspondence c;
  for (auto _ : state) {
    c = Correspond(actor.mesh, features, testing::TruthLandmarks(actor), target.mesh,
                   testing::TruthLandmarks(target));
    benchmark::DoNotOptimize(c.target_features.items.data());
  }
  state.counters["actor_vertices"] = actor.mesh.num_vertices();
  state.counters["target_vertices"] = target.mesh.num_vertices();
  state.counters["placed"] = c.target_features.size();
  state.counters["solves"] = c.registration.solves;
}
BENCHMARK(BM_Correspond30k)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace facerig

BENCHMARK_MAIN();
