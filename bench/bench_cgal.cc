// Peer comparison: facerig's rigs against CGAL's Surface_mesh_deformation on the
// ICT-FaceKit protocol of tests/rig/test_ict.cc, in one run on the same inputs.
//
// Protocol: face area (9,409 vertices, quads split), 57 expressions at weight 1, 300 features by
// geodesic FPS seeded with the 68 landmark vertices. facerig: every FitMethods() rig, fitted once
// on the neutral, applied per frame with eq. (6) (the packed product of `facerig reconstruct`,
// ApplyPackedWeights, one thread; Rig::ApplyInto's CSR time as a counter). CGAL: the neutral
// as a Surface_mesh, every vertex in the region of interest, the features as control vertices
// moved to their expression positions; per frame reset() (deform() otherwise continues from the
// previous frame's result), set_target_position() for the 300 handles and deform(iterations,
// tolerance 0) (exactly `iterations` iterations, one thread). Error |result - truth| pooled over
// every non-feature face vertex and frame (mean / p95 / max, mm); time = one frame.
//
// CGAL is GPL: this executable is a benchmark only, never linked into a facerig library; it is
// built only with -DFACERIG_BENCH_CGAL=ON and only when asked for by name (bench/run does).
#include <benchmark/benchmark.h>

#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_deformation.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "bench/bench_common.h"
#include "bench/ict_protocol.h"
#include "rig/evaluate.h"
#include "rig/fit_rig.h"
#include "rig/segment.h"

namespace facerig {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;
using VertexIndex = SurfaceMesh::Vertex_index;

constexpr int kFeatures = 300;

struct Protocol {
  bench::IctData data;
  Features features;
  Segmentation segmentation;
  std::vector<bool> mask;  // non-feature face vertices
  // Per expression: #F by 3 feature displacements and positions.
  std::vector<RowMatrixX3d> displacements, positions;
};

const Protocol& GetProtocol() {
  static const Protocol p = [] {
    Protocol x;
    x.data = bench::LoadIctData(FACERIG_SHARED_DATA, FACERIG_BENCH_TMP);
    if (!x.data.ok) return x;
    x.features = bench::IctFeatures(x.data, kFeatures);
    x.segmentation = SegmentMesh(x.data.face, x.features);
    const std::vector<int> fv = x.features.vertices();
    x.mask.assign(x.data.face.num_vertices(), true);
    for (int v : fv) x.mask[v] = false;
    for (const Mesh& e : x.data.expressions) {
      RowMatrixX3d pos(fv.size(), 3), disp(fv.size(), 3);
      for (size_t f = 0; f < fv.size(); ++f) {
        pos.row(f) = e.V.row(fv[f]);
        disp.row(f) = e.V.row(fv[f]) - x.data.face.V.row(fv[f]);
      }
      x.positions.push_back(pos);
      x.displacements.push_back(disp);
    }
    return x;
  }();
  return p;
}

void SetAccuracy(benchmark::State& state, const ErrorStats& s) {
  state.counters["mean_mm"] = s.mean_mm;
  state.counters["p95_mm"] = s.p95_mm;
  state.counters["max_mm"] = s.max_mm;
  state.counters["rms_mm"] = s.rms_mm;
  state.counters["evaluated"] = s.count;
}

// ---- facerig ----

struct FacerigCase {
  Rig rig;
  PackedWeights packed;
  double fit_s = 0.0;
  ErrorStats stats;
  double influences = 0.0;
};

const FacerigCase& GetFacerig(const std::string& method) {
  static std::map<std::string, std::unique_ptr<FacerigCase>> cache;
  auto& slot = cache[method];
  if (!slot) {
    const Protocol& p = GetProtocol();
    slot = std::make_unique<FacerigCase>();
    FitOptions o;
    o.method = method;
    const auto t0 = std::chrono::steady_clock::now();
    slot->rig = FitRig(p.data.face, p.features, &p.segmentation, o);
    slot->fit_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    slot->packed = PackWeights(slot->rig.weights);
    const EvalReport r =
        EvaluateRig(slot->rig, p.data.expressions, p.data.names,
                    std::vector<bool>(p.data.face.num_vertices(), true));
    slot->stats = r.summary;
    slot->influences = ComputeInfluenceStats(slot->rig.weights).mean;
  }
  return *slot;
}

void BM_IctFacerig(benchmark::State& state, std::string method) {
  const Protocol& p = GetProtocol();
  if (!p.data.ok) {
    state.SkipWithError(p.data.why.c_str());
    return;
  }
  const FacerigCase& c = GetFacerig(method);
  std::vector<double> out(3 * c.rig.num_vertices()), csr(out.size());
  const double* rest = c.rig.rest.V.data();
  // Timed: the packed product that `facerig reconstruct` uses.
  size_t frame = 0;
  for (auto _ : state) {
    ApplyPackedWeights(c.packed, rest, p.displacements[frame].data(), out.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
    frame = (frame + 1) % p.displacements.size();
  }
  // Rig::ApplyInto (CSR) per frame, thread CPU time, median of 31 rounds over all frames; and the
  // largest difference of the two products over every frame.
  std::vector<double> csr_s;
  double diff = 0.0;
  for (int round = 0; round < 31; ++round) {
    const double t0 = bench::ThreadCpuNow();
    for (const RowMatrixX3d& d : p.displacements) {
      c.rig.ApplyInto(d.data(), csr.data());
      benchmark::DoNotOptimize(csr.data());
      benchmark::ClobberMemory();
    }
    csr_s.push_back((bench::ThreadCpuNow() - t0) / p.displacements.size());
  }
  for (const RowMatrixX3d& d : p.displacements) {
    c.rig.ApplyInto(d.data(), csr.data());
    ApplyPackedWeights(c.packed, rest, d.data(), out.data());
    for (size_t i = 0; i < out.size(); ++i) diff = std::max(diff, std::abs(out[i] - csr[i]));
  }
  state.counters["csr_frame_us"] = bench::Median(csr_s) * 1e6;
  state.counters["packed_max_diff_mm"] = diff;
  SetAccuracy(state, c.stats);
  state.counters["setup_s"] = c.fit_s;
  state.counters["influences"] = c.influences;
  state.counters["vertices"] = c.rig.num_vertices();
  state.counters["features"] = c.rig.num_features();
  state.SetLabel("facerig " + method);
}

// ---- CGAL ----

SurfaceMesh ToSurfaceMesh(const Mesh& m) {
  SurfaceMesh sm;
  std::vector<VertexIndex> vi(m.num_vertices());
  for (int v = 0; v < m.num_vertices(); ++v)
    vi[v] = sm.add_vertex(Kernel::Point_3(m.V(v, 0), m.V(v, 1), m.V(v, 2)));
  for (int f = 0; f < m.num_faces(); ++f)
    if (sm.add_face(vi[m.F(f, 0)], vi[m.F(f, 1)], vi[m.F(f, 2)]) == SurfaceMesh::null_face())
      throw std::runtime_error("CGAL Surface_mesh refused face " + std::to_string(f));
  return sm;
}

template <CGAL::Deformation_algorithm_tag TAG>
class CgalCase {
 public:
  using Deformer = CGAL::Surface_mesh_deformation<SurfaceMesh, CGAL::Default, CGAL::Default, TAG>;

  CgalCase(const Protocol& p, int iterations, double sre_alpha)
      : p_(p), mesh_(ToSurfaceMesh(p.data.face)), iterations_(iterations) {
    const auto t0 = std::chrono::steady_clock::now();
    deformer_ = std::make_unique<Deformer>(mesh_);
    deformer_->insert_roi_vertices(mesh_.vertices().begin(), mesh_.vertices().end());
    for (int v : p.features.vertices()) deformer_->insert_control_vertex(VertexIndex(v));
    if (TAG == CGAL::SRE_ARAP) deformer_->set_sre_arap_alpha(sre_alpha);
    ok_ = deformer_->preprocess();
    preprocess_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!ok_) return;
    std::vector<Eigen::VectorXd> errors;
    for (size_t e = 0; e < p.positions.size(); ++e) {
      Frame(e);
      RowMatrixX3d V(p.data.face.num_vertices(), 3);
      for (VertexIndex v : mesh_.vertices()) {
        const Kernel::Point_3& q = mesh_.point(v);
        V.row(static_cast<int>(v)) << q.x(), q.y(), q.z();
      }
      errors.push_back(VertexErrors(V, p.data.expressions[e].V));
    }
    stats_ = PoolErrors(errors, p.mask);
  }

  /// One frame: back to the neutral, handles to the expression, deform.
  void Frame(size_t e) {
    deformer_->reset();
    const std::vector<int> fv = p_.features.vertices();
    const RowMatrixX3d& pos = p_.positions[e];
    for (size_t f = 0; f < fv.size(); ++f)
      deformer_->set_target_position(VertexIndex(fv[f]),
                                     Kernel::Point_3(pos(f, 0), pos(f, 1), pos(f, 2)));
    deformer_->deform(iterations_, 0.0);
  }

  bool ok() const { return ok_; }
  double preprocess_s() const { return preprocess_s_; }
  const ErrorStats& stats() const { return stats_; }

 private:
  const Protocol& p_;
  SurfaceMesh mesh_;
  std::unique_ptr<Deformer> deformer_;
  int iterations_;
  bool ok_ = false;
  double preprocess_s_ = 0.0;
  ErrorStats stats_;
};

template <CGAL::Deformation_algorithm_tag TAG>
void BM_IctCgal(benchmark::State& state, std::string name, int iterations, double alpha) {
  const Protocol& p = GetProtocol();
  if (!p.data.ok) {
    state.SkipWithError(p.data.why.c_str());
    return;
  }
  // One case per configuration, kept across repetitions (preprocess and accuracy once).
  static std::map<std::pair<int, double>, std::unique_ptr<CgalCase<TAG>>> cache;
  auto& c = cache[{iterations, alpha}];
  if (!c) c = std::make_unique<CgalCase<TAG>>(p, iterations, alpha);
  if (!c->ok()) {
    state.SkipWithError("CGAL preprocess() failed");
    return;
  }
  size_t frame = 0;
  for (auto _ : state) {
    c->Frame(frame);
    frame = (frame + 1) % p.positions.size();
  }
  SetAccuracy(state, c->stats());
  state.counters["setup_s"] = c->preprocess_s();
  state.counters["iterations"] = iterations;
  if (TAG == CGAL::SRE_ARAP) state.counters["sre_alpha"] = alpha;
  state.counters["vertices"] = p.data.face.num_vertices();
  state.counters["features"] = p.features.size();
  state.SetLabel("CGAL " + name + " " + std::to_string(iterations) + " it");
}

}  // namespace
}  // namespace facerig

int main(int argc, char** argv) {
  using namespace facerig;
  for (const std::string& m : FitMethods()) {
    benchmark::RegisterBenchmark(("BM_IctFacerig/" + m).c_str(), BM_IctFacerig, m)
        ->Unit(benchmark::kMicrosecond);
  }
  // SRE_ARAP's rotation smoothing term is alpha * (total mesh area) per vertex, so alpha depends
  // on the units: CGAL's default 0.02 is measured once (5 iterations) next to 2e-4.
  const double sre_alpha = 2e-4;
  benchmark::RegisterBenchmark("BM_IctCgal/SRE_ARAP_alpha0.02/5", BM_IctCgal<CGAL::SRE_ARAP>,
                               "SRE_ARAP alpha 0.02", 5, 0.02)
      ->Unit(benchmark::kMillisecond);
  for (int it : {1, 5, 20}) {
    benchmark::RegisterBenchmark(("BM_IctCgal/SPOKES_AND_RIMS/" + std::to_string(it)).c_str(),
                                 BM_IctCgal<CGAL::SPOKES_AND_RIMS>, "SPOKES_AND_RIMS", it, 0.0)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("BM_IctCgal/ORIGINAL_ARAP/" + std::to_string(it)).c_str(),
                                 BM_IctCgal<CGAL::ORIGINAL_ARAP>, "ORIGINAL_ARAP", it, 0.0)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("BM_IctCgal/SRE_ARAP/" + std::to_string(it)).c_str(),
                                 BM_IctCgal<CGAL::SRE_ARAP>, "SRE_ARAP", it, sre_alpha)
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
