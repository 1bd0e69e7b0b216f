#include "rig/fit_rig.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/errors.h"
#include "landmarks/sample_features.h"
#include "rig/baselines.h"
#include "rig/segment_by_planes.h"
#include "rig/segmentation_mesh.h"

namespace facerig {

const char kDefaultFitMethod[] = "bezier2";

std::vector<std::string> FitMethods() {
  return {"sparse-biharmonic-skin", "sparse-biharmonic", "bezier2",     "bezier2-smooth",
          "bezier3",               "nearest",           "barycentric", "rbf",
          "biharmonic",            "biharmonic-fem",    "triharmonic", "hessian"};
}

bool FitOptions::Check() const {
  const auto m = FitMethods();
  return std::find(m.begin(), m.end(), method) != m.end() && bezier.Check() && sparse.Check() &&
         segment.Check() &&
         prune >= 0.0 && prune < 1.0 && std::isfinite(smooth_curvature) &&
         smooth_regularization >= 0.0 && std::isfinite(smooth_regularization);
}

Rig FitRig(const Mesh& mesh, const Features& features, const Segmentation* given,
           const FitOptions& options) {
  if (!options.Check()) {
    std::string names;
    for (const auto& m : FitMethods()) names += (names.empty() ? "" : ", ") + m;
    throw InvalidInput("invalid fit options (method \"" + options.method +
                       "\"), fit; methods: " + names + "; prune in [0,1)");
  }
  ValidateMesh(mesh, "fit");
  ValidateFeatures(features, mesh, "fit");
  const int nv = mesh.num_vertices();
  const int nf = features.size();
  Segmentation computed;
  if (!given) computed = SegmentMesh(mesh, features, options.segment);
  const Segmentation& seg = given ? *given : computed;
  if (static_cast<int>(seg.vertex_segment.size()) != nv) {
    throw InvalidInput("segmentation has " + std::to_string(seg.vertex_segment.size()) +
                       " vertices, the mesh " + std::to_string(nv) +
                       ", fit; segment this mesh again");
  }
  for (int s = 0; s < seg.triangles.rows(); ++s)
    for (int k = 0; k < 3; ++k)
      if (seg.triangles(s, k) < 0 || seg.triangles(s, k) >= nf)
        throw InvalidInput("segment " + std::to_string(s) + " names feature index " +
                           std::to_string(seg.triangles(s, k)) + " out of range, fit; segment " +
                           "again with these features");
  Segmentation local = seg;
  if (local.neighbors.rows() != local.triangles.rows())
    local.neighbors = ComputeTriangleNeighbors(local.triangles);
  const std::vector<int> fv = features.vertices();
  RowMatrixX3d corners(nf, 3);
  for (int f = 0; f < nf; ++f) corners.row(f) = mesh.V.row(fv[f]);
  const std::vector<SegmentPlanes> planes =
      ComputeSegmentPlanes(corners, local.triangles, local.neighbors);
  const std::vector<VertexParameter> params = ParameterizeVertices(mesh, corners, local, planes);

  nlohmann::json report;
  WeightMatrix W;
  const std::string& m = options.method;
  if (m == "bezier2" || m == "bezier3" || m == "bezier2-smooth") {
    BezierFitOptions bo = options.bezier;
    bo.degree = m == "bezier3" ? 3 : 2;
    if (m == "bezier2-smooth") {
      bo.edge_prior_curvature = options.smooth_curvature;
      bo.substitution_regularization = options.smooth_regularization;
    }
    const BezierSurface surf = FitBezierSurface(mesh, corners, local, params, bo);
    W = BezierWeights(surf, corners, local, params, bo.substitution_regularization,
                      bo.edge_prior_curvature);
    report["bezier"] = {{"degree", bo.degree},
                        {"fit_rms_mm", surf.rms_mm},
                        {"fitted_vertices", surf.fitted_vertices},
                        {"edges", surf.edges.size()},
                        {"iterations", surf.summary.iterations.size()}};
  } else if (m == "sparse-biharmonic" || m == "sparse-biharmonic-skin") {
    SparseBiharmonicOptions so = options.sparse;
    so.nonnegative = m == "sparse-biharmonic-skin";
    const SparseBiharmonicResult sb = SparseBiharmonicWeights(mesh, fv, so);
    W = sb.weights;
    report["sparse_biharmonic"] = {{"influences", options.sparse.influences},
                                   {"negative_weights", sb.negative_weights}};
  } else if (m == "nearest") {
    std::vector<int> cell = local.vertex_cell;
    if (static_cast<int>(cell.size()) != nv)
      GeodesicDistances(mesh, fv, options.segment.region, &cell);
    W = NearestWeights(cell, nf);
  } else if (m == "barycentric") {
    W = BarycentricWeights(params, local.triangles, nf);
  } else if (m == "rbf") {
    std::vector<bool> rows(nv, false);
    for (int v = 0; v < nv; ++v) rows[v] = local.vertex_segment[v] >= 0;
    W = RbfWeights(mesh, corners, rows, options.prune);
  } else if (m == "hessian") {
    W = HessianWeights(mesh, fv, options.prune);
  } else if (m == "biharmonic-fem") {
    W = MixedBiharmonicWeights(mesh, fv, options.prune);
  } else if (m == "biharmonic" || m == "triharmonic") {
    W = HarmonicWeights(mesh, fv, m == "biharmonic" ? 2 : 3, options.prune);
  }
  W = PinFeatures(W, fv);
  const InfluenceStats is = ComputeInfluenceStats(W);
  report["method"] = m;
  report["influences"] = {{"mean", is.mean},
                          {"max", is.max},
                          {"empty_rows", is.empty_rows},
                          {"max_row_sum_error", is.max_row_sum_error},
                          {"min_weight", is.min_weight}};
  report["segmentation"] = {{"segments", local.triangles.rows()},
                            {"min_angle_deg", local.quality.min_angle_deg},
                            {"mean_min_angle_deg", local.quality.mean_min_angle_deg},
                            {"disagreements", local.disagreements},
                            {"assigned_outside", local.assigned_outside},
                            {"empty_segments", local.empty_segments}};
  // No timings in the report: it is stored in the .rig, whose bytes must not depend on the
  // machine's load (the same inputs give the same file).

  Rig rig;
  rig.method = m;
  rig.rest = mesh;
  rig.rest.N.resize(0, 3);
  rig.rest.texture = cv::Mat();
  rig.rest_sha256 = MeshChecksum(mesh);
  for (const Feature& f : features.items) rig.feature_ids.push_back(f.id);
  rig.feature_vertices = fv;
  rig.segments = local.triangles;
  rig.vertex_segment = local.vertex_segment;
  rig.weights = W;
  rig.report_json = report.dump();
  return rig;
}

}  // namespace facerig
