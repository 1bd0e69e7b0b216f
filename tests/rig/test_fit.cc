// Weight fitting: the Bézier method (eq. 4-5), the baselines, and the rig's invariants.
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include "tests/rig/ict_data.h"

#include <cstdio>

#include <algorithm>
#include <cmath>
#include <map>

#include "core/errors.h"
#include "rig/baselines.h"
#include "rig/bezier_residual.h"
#include "rig/fit_bezier.h"
#include "rig/fit_rig.h"
#include "rig/reconstruct.h"
#include "rig/sparse_biharmonic.h"
#include "rig_test_util.h"

namespace facerig {
namespace {

using testing::Bump;
using testing::SampledFeatures;

TEST(FitOptions, DefaultsAreValid) {
  EXPECT_TRUE(FitOptions().Check());
  EXPECT_TRUE(BezierFitOptions().Check());
  FitOptions o;
  o.method = "magic";
  EXPECT_FALSE(o.Check());
  o = FitOptions();
  o.bezier.degree = 4;
  EXPECT_FALSE(o.Check());
  o = FitOptions();
  o.prune = 1.5;
  EXPECT_FALSE(o.Check());
  EXPECT_EQ(std::string(kDefaultFitMethod), "bezier2");
  for (int bad : {0, SparseBiharmonicOptions::kMaxInfluences + 1}) {
    o = FitOptions();
    o.sparse.influences = bad;
    EXPECT_FALSE(o.Check()) << bad;
  }
  const Mesh m = Bump(10);
  EXPECT_THROW(FitRig(m, SampledFeatures(m, 8), nullptr,
                      [] {
                        FitOptions o;
                        o.method = "magic";
                        return o;
                      }()),
               InvalidInput);
}

TEST(BezierResidual, QuadraticMatchesHandComputation) {
  const Eigen::Vector3d t(0.2, 0.3, 0.5);
  const Eigen::Vector3d offset(1.0, -2.0, 0.5);
  const double pab[3] = {1, 2, 3}, pbc[3] = {-1, 0, 4}, pca[3] = {2, 2, -2};
  QuadraticBezierResidual r(t, offset);
  double res[3];
  ASSERT_TRUE(r(pab, pbc, pca, res));
  for (int i = 0; i < 3; ++i) {
    const double expected =
        offset[i] + 2 * 0.2 * 0.3 * pab[i] + 2 * 0.3 * 0.5 * pbc[i] + 2 * 0.5 * 0.2 * pca[i];
    EXPECT_NEAR(res[i], expected, 1e-14);
  }
}

TEST(BezierResidual, CubicMatchesHandComputation) {
  const Eigen::Vector3d t(0.2, 0.3, 0.5);
  const Eigen::Vector3d offset(0.0, 1.0, 2.0);
  double p[7][3];
  for (int k = 0; k < 7; ++k)
    for (int i = 0; i < 3; ++i) p[k][i] = 0.1 * (k + 1) * (i + 1);
  CubicBezierResidual r(t, offset);
  double res[3];
  ASSERT_TRUE(r(p[0], p[1], p[2], p[3], p[4], p[5], p[6], res));
  const double a = t[0], b = t[1], c = t[2];
  const double coeff[7] = {3 * a * a * b, 3 * a * b * b, 3 * b * b * c, 3 * b * c * c,
                           3 * c * c * a, 3 * c * a * a, 6 * a * b * c};
  for (int i = 0; i < 3; ++i) {
    double e = offset[i];
    for (int k = 0; k < 7; ++k) e += coeff[k] * p[k][i];
    EXPECT_NEAR(res[i], e, 1e-14);
  }
  // Partition of unity of the cubic Bernstein basis.
  EXPECT_NEAR(a * a * a + b * b * b + c * c * c + coeff[0] + coeff[1] + coeff[2] + coeff[3] +
                  coeff[4] + coeff[5] + coeff[6],
              1.0, 1e-14);
}

TEST(BezierResidual, GradientChecker) {
  std::unique_ptr<ceres::CostFunction> q(QuadraticBezierResidual::Create(
      Eigen::Vector3d(0.1, 0.6, 0.3), Eigen::Vector3d(0.3, -0.2, 1.0)));
  const double p0[3] = {1, 2, 3}, p1[3] = {0.5, -1, 2}, p2[3] = {3, 1, 0};
  const double* params[3] = {p0, p1, p2};
  ceres::NumericDiffOptions nd;
  ceres::GradientChecker gc(q.get(),
                            static_cast<const std::vector<const ceres::Manifold*>*>(nullptr), nd);
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(gc.Probe(params, 1e-9, &results)) << results.error_log;
  std::unique_ptr<ceres::CostFunction> c(
      CubicBezierResidual::Create(Eigen::Vector3d(0.2, 0.2, 0.6), Eigen::Vector3d(0.0, 0.1, 0.2)));
  double cp[7][3];
  const double* cparams[7];
  for (int k = 0; k < 7; ++k) {
    for (int i = 0; i < 3; ++i) cp[k][i] = std::sin(k + 3.0 * i);
    cparams[k] = cp[k];
  }
  ceres::GradientChecker gc3(c.get(),
                             static_cast<const std::vector<const ceres::Manifold*>*>(nullptr), nd);
  EXPECT_TRUE(gc3.Probe(cparams, 1e-9, &results)) << results.error_log;
  std::unique_ptr<ceres::CostFunction> prior(
      ControlPointPrior::Create(Eigen::Vector3d(1, 2, 3), 0.25));
  double res[3];
  const double* pp[1] = {p1};
  ASSERT_TRUE(prior->Evaluate(pp, res, nullptr));
  EXPECT_NEAR(res[0], 0.5 * (0.5 - 1), 1e-14);
  EXPECT_NEAR(res[2], 0.5 * (2 - 3), 1e-14);
}

TEST(AffineCoordinates, ReproduceAndRegularise) {
  const std::vector<Eigen::Vector3d> pts = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0),
                                            Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 0, 1)};
  const Eigen::Vector3d target(0.2, 0.3, 0.1);
  const Eigen::VectorXd prior = (Eigen::VectorXd(4) << 0.5, 0.5, 0, 0).finished();
  const Eigen::VectorXd w = AffineCoordinates(pts, target, prior, 0.0);
  EXPECT_NEAR(w.sum(), 1.0, 1e-12);
  EXPECT_NEAR(w[0], 0.4, 1e-9);
  EXPECT_NEAR(w[1], 0.2, 1e-9);
  EXPECT_NEAR(w[2], 0.3, 1e-9);
  EXPECT_NEAR(w[3], 0.1, 1e-9);
  // Coplanar points (an ill-posed normal offset): the regularised answer stays bounded.
  const std::vector<Eigen::Vector3d> flat = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0),
                                             Eigen::Vector3d(0.5, 1, 0),
                                             Eigen::Vector3d(0.5, -1, 0)};
  const Eigen::VectorXd wf = AffineCoordinates(flat, Eigen::Vector3d(0.5, 0, 0.05), prior, 0.1);
  EXPECT_NEAR(wf.sum(), 1.0, 1e-12);
  EXPECT_LT(wf.cwiseAbs().maxCoeff(), 1.0);
  EXPECT_NEAR(wf[0], 0.5, 1e-6);
}

struct Case {
  Mesh mesh;
  Features features;
  Segmentation seg;
};

const Case& BumpCase() {
  static const Case c = [] {
    Case k;
    k.mesh = Bump(60);
    k.features = SampledFeatures(k.mesh, 60);
    k.seg = SegmentMesh(k.mesh, k.features);
    return k;
  }();
  return c;
}

class EveryMethod : public ::testing::TestWithParam<std::string> {};

TEST_P(EveryMethod, TranslationExactFeaturesExactRowsSumToOne) {
  const Case& c = BumpCase();
  FitOptions o;
  o.method = GetParam();
  const Rig rig = FitRig(c.mesh, c.features, &c.seg, o);
  ASSERT_EQ(rig.weights.rows(), c.mesh.num_vertices());
  ASSERT_EQ(rig.weights.cols(), c.features.size());
  const InfluenceStats is = ComputeInfluenceStats(rig.weights);
  EXPECT_EQ(is.empty_rows, 0);
  EXPECT_LT(is.max_row_sum_error, 1e-9);
  // Rigid translation.
  RowMatrixX3d d(c.features.size(), 3);
  d.rowwise() = Eigen::RowVector3d(3.0, -2.0, 7.5);
  const RowMatrixX3d moved = rig.Apply(d);
  const RowMatrixX3d expected = c.mesh.V.rowwise() + Eigen::RowVector3d(3.0, -2.0, 7.5);
  EXPECT_LT((moved - expected).cwiseAbs().maxCoeff(), 1e-9);
  // Features land exactly on their features for an arbitrary motion.
  for (int f = 0; f < c.features.size(); ++f) d.row(f) << std::sin(f), std::cos(3.0 * f), 0.1 * f;
  const RowMatrixX3d out = rig.Apply(d);
  for (int f = 0; f < c.features.size(); ++f) {
    const int v = c.features.items[f].vertex;
    EXPECT_EQ(out.row(v), c.mesh.V.row(v) + d.row(f));
  }
  if (GetParam() == "bezier2" || GetParam() == "bezier3" || GetParam() == "bezier2-smooth") {
    EXPECT_LE(is.max, 6);
  } else if (GetParam() == "barycentric") {
    EXPECT_LE(is.max, 3);
  } else if (GetParam() == "sparse-biharmonic") {
    EXPECT_LE(is.max, SparseBiharmonicOptions::kMaxInfluences);
  } else if (GetParam() == "sparse-biharmonic-skin") {
    EXPECT_LE(is.max, SparseBiharmonicOptions::kMaxInfluences);
    EXPECT_GE(is.min_weight, 0.0);  // a glTF skin plays it exactly
    SkinWeightStats st;
    const WeightMatrix skin = SkinWeights(rig.weights, 8, &st);
    EXPECT_EQ(st.negative_weights, 0);
    EXPECT_EQ(st.truncated_rows, 0);
    EXPECT_LT((RowMatrixX3d(skin * d) - RowMatrixX3d(rig.weights * d)).cwiseAbs().maxCoeff(), 1e-9);
  } else if (GetParam() == "nearest") {
    EXPECT_EQ(is.max, 1);
  }
}

INSTANTIATE_TEST_SUITE_P(Methods, EveryMethod,
                         ::testing::Values("sparse-biharmonic-skin", "sparse-biharmonic", "bezier2",
                                           "bezier2-smooth",
                                           "bezier3", "nearest", "barycentric", "rbf",
                                           "biharmonic", "biharmonic-fem", "triharmonic",
                                           "hessian"));

TEST(Bezier, FitsTheNeutralSurface) {
  const Case& c = BumpCase();
  const std::vector<int> fv = c.features.vertices();
  RowMatrixX3d corners(fv.size(), 3);
  for (size_t f = 0; f < fv.size(); ++f) corners.row(f) = c.mesh.V.row(fv[f]);
  const auto planes = ComputeSegmentPlanes(corners, c.seg.triangles, c.seg.neighbors);
  const auto params = ParameterizeVertices(c.mesh, corners, c.seg, planes);
  BezierFitOptions o;
  const BezierSurface q = FitBezierSurface(c.mesh, corners, c.seg, params, o);
  // Flat patch error of a sphere of radius 80 mm over ~8 mm segments is ~0.1 mm (sagitta);
  // the quadratic patch must do much better.
  double flat = 0.0;
  int n = 0;
  for (int v = 0; v < c.mesh.num_vertices(); ++v) {
    if (params[v].segment < 0) continue;
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k)
      x += params[v].bary[k] * corners.row(c.seg.triangles(params[v].segment, k)).transpose();
    flat += (x - c.mesh.V.row(v).transpose()).squaredNorm();
    ++n;
  }
  flat = std::sqrt(flat / n);
  EXPECT_LT(q.rms_mm, 0.3 * flat);
  o.degree = 3;
  const BezierSurface cu = FitBezierSurface(c.mesh, corners, c.seg, params, o);
  EXPECT_LT(cu.rms_mm, 1.05 * q.rms_mm);
}

// The weights on a shared edge's chord are the same from both segments: continuity.
TEST(Bezier, ContinuousAcrossASharedEdge) {
  const Case& c = BumpCase();
  const std::vector<int> fv = c.features.vertices();
  RowMatrixX3d corners(fv.size(), 3);
  for (size_t f = 0; f < fv.size(); ++f) corners.row(f) = c.mesh.V.row(fv[f]);
  const auto planes = ComputeSegmentPlanes(corners, c.seg.triangles, c.seg.neighbors);
  const auto params = ParameterizeVertices(c.mesh, corners, c.seg, planes);
  for (int degree : {2, 3}) {
    BezierFitOptions o;
    o.degree = degree;
    const BezierSurface surf = FitBezierSurface(c.mesh, corners, c.seg, params, o);
    int checked = 0;
    double worst = 0.0;
    for (int s = 0; s < c.seg.triangles.rows(); ++s) {
      for (int k = 0; k < 3; ++k) {
        const int t = c.seg.neighbors(s, k);
        if (t < s) continue;
        const int a = c.seg.triangles(s, k), b = c.seg.triangles(s, (k + 1) % 3);
        for (double u : {0.25, 0.5, 0.8}) {
          // The same chord point from both segments.
          std::vector<VertexParameter> p(2);
          p[0].segment = s;
          p[1].segment = t;
          for (int q = 0; q < 2; ++q) {
            const int seg = q ? t : s;
            for (int j = 0; j < 3; ++j) {
              const int f = c.seg.triangles(seg, j);
              p[q].bary[j] = f == a ? 1.0 - u : f == b ? u : 0.0;
            }
          }
          const WeightMatrix w = BezierWeights(surf, corners, c.seg, p, 0.1);
          const Eigen::RowVectorXd r0 = Eigen::RowVectorXd(w.row(0));
          const Eigen::RowVectorXd r1 = Eigen::RowVectorXd(w.row(1));
          worst = std::max(worst, (r0 - r1).cwiseAbs().maxCoeff());
          ++checked;
        }
      }
    }
    EXPECT_GT(checked, 50);
    EXPECT_LT(worst, 1e-12) << "degree " << degree;
  }
}

// The seam blend (BezierFitOptions::seam_blend): still translation exact with features exact,
// at most 8 influences, and smoother across segment edges (the seam ratio of a quadratic
// motion moves towards the truth's).
TEST(Bezier, SeamBlendKeepsTheInvariantsAndSmoothsTheSeams) {
  const Case& c = BumpCase();
  // Seam ratio (tests/rig/ict_data.h) of a smooth quadratic motion, relative to the truth's.
  auto field = [](const Eigen::RowVector3d& p) {
    const double x = p.x() - 30.0, y = p.y() - 30.0;
    return Eigen::RowVector3d(0.004 * x * y, 0.003 * y * y, 0.005 * (x * x - y * y));
  };
  RowMatrixX3d truth = c.mesh.V;
  for (int v = 0; v < c.mesh.num_vertices(); ++v) truth.row(v) += field(c.mesh.V.row(v));
  const double truth_seam = facerig::testing::SeamRatio(c.mesh, {truth}, c.seg.vertex_segment);
  auto seam_jump = [&](const Rig& rig) {
    RowMatrixX3d d(c.features.size(), 3);
    for (int f = 0; f < c.features.size(); ++f)
      d.row(f) = field(c.mesh.V.row(c.features.items[f].vertex));
    return facerig::testing::SeamRatio(c.mesh, {rig.Apply(d)}, c.seg.vertex_segment) / truth_seam;
  };
  FitOptions o;
  o.method = "bezier2";
  const Rig plain = FitRig(c.mesh, c.features, &c.seg, o);
  o.bezier.seam_blend = 1.0;
  const Rig blended = FitRig(c.mesh, c.features, &c.seg, o);
  const InfluenceStats is = ComputeInfluenceStats(blended.weights);
  EXPECT_LE(is.max, 8);
  EXPECT_GT(is.max, 6);  // the blend is active
  EXPECT_LT(is.max_row_sum_error, 1e-9);
  RowMatrixX3d d(c.features.size(), 3);
  d.rowwise() = Eigen::RowVector3d(1.0, 2.0, -3.0);
  EXPECT_LT((blended.Apply(d) - (c.mesh.V.rowwise() + Eigen::RowVector3d(1.0, 2.0, -3.0)))
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
  for (int f = 0; f < c.features.size(); ++f) {
    const int v = c.features.items[f].vertex;
    EXPECT_NEAR(blended.weights.coeff(v, f), 1.0, 1e-12);
  }
  const double before = seam_jump(plain), after = seam_jump(blended);
  std::printf("seam ratio of a quadratic motion: %.4f plain, %.4f blended (truth 1)\n", before,
              after);
  EXPECT_LT(after, before);
  BezierFitOptions bad;
  bad.seam_blend = 1.5;
  EXPECT_FALSE(bad.Check());
}

TEST(Bezier, DegenerateInputHandled) {
  // An empty segment (no vertex) and a border: a tiny mesh with features on its border.
  const Mesh m = testing::HeightField(6, 6, 2.0, [](double x, double y) { return 0.01 * x * y; });
  const Features f = MakeFeatures(m, {0, 6, 42, 48, 24});  // four corners + centre
  Segmentation seg;
  seg.triangles = (RowMatrixX3i(4, 3) << 0, 1, 4, 1, 3, 4, 3, 2, 4, 2, 0, 4).finished();
  seg.neighbors = ComputeTriangleNeighbors(seg.triangles);
  seg.vertex_segment.assign(m.num_vertices(), 0);  // everything in segment 0: 1..3 are empty
  for (const std::string method : {"bezier2", "bezier3", "barycentric"}) {
    FitOptions o;
    o.method = method;
    const Rig rig = FitRig(m, f, &seg, o);
    EXPECT_TRUE(rig.weights.isCompressed());
    const InfluenceStats is = ComputeInfluenceStats(rig.weights);
    EXPECT_LT(is.max_row_sum_error, 1e-9) << method;
    for (int k = 0; k < rig.weights.nonZeros(); ++k)
      EXPECT_TRUE(std::isfinite(rig.weights.valuePtr()[k]));
  }
  // A segment with collinear corners: weights stay finite and sum to one.
  Segmentation line;
  line.triangles = (RowMatrixX3i(1, 3) << 0, 1, 2).finished();
  const Features col = MakeFeatures(m, {0, 3, 6});  // a row of the grid: collinear
  line.neighbors = ComputeTriangleNeighbors(line.triangles);
  line.vertex_segment.assign(m.num_vertices(), 0);
  const Rig r = FitRig(m, col, &line, FitOptions{});
  EXPECT_LT(ComputeInfluenceStats(r.weights).max_row_sum_error, 1e-9);
  // Duplicate features are refused with a clear error.
  EXPECT_THROW(MakeFeatures(m, {0, 0, 6}), InvalidInput);
  // A segmentation of another mesh is refused.
  Segmentation wrong = seg;
  wrong.vertex_segment.resize(3);
  EXPECT_THROW(FitRig(m, f, &wrong, FitOptions{}), InvalidInput);
  wrong = seg;
  wrong.triangles(0, 0) = 99;
  EXPECT_THROW(FitRig(m, f, &wrong, FitOptions{}), InvalidInput);
}

TEST(Baselines, BiharmonicReproducesLinearFieldsOnAPlane) {
  const Mesh m = testing::HeightField(30, 30, 1.0, [](double, double) { return 0.0; });
  const Features f = SampledFeatures(m, 25);
  const WeightMatrix w = HarmonicWeights(m, f.vertices(), 2, 0.0);
  RowMatrixX3d d(f.size(), 3);
  for (int k = 0; k < f.size(); ++k)
    d.row(k) << 0.3 * f.items[k].position.x() - 0.1 * f.items[k].position.y(), 1.0, 0.0;
  const RowMatrixX3d out = w * d;
  double worst = 0.0;
  for (int v = 0; v < m.num_vertices(); ++v)
    worst = std::max(worst, std::abs(out(v, 0) - (0.3 * m.V(v, 0) - 0.1 * m.V(v, 1))));
  // The cotangent Laplacian of a flat mesh annihilates linear functions (interior); the
  // implicit boundary condition of L M^-1 L bends them a little near the border.
  EXPECT_LT(worst, 0.5);
  // The thin-plate RBF has the affine term: linear fields are exact.
  const WeightMatrix r = RbfWeights(m, f.positions(), {}, 0.0);
  const RowMatrixX3d ro = r * d;
  worst = 0.0;
  for (int v = 0; v < m.num_vertices(); ++v)
    worst = std::max(worst, std::abs(ro(v, 0) - (0.3 * m.V(v, 0) - 0.1 * m.V(v, 1))));
  EXPECT_LT(worst, 1e-6);
  // All features on one line: the affine part shrinks to that line; still a valid rig.
  const Features line = MakeFeatures(m, {0, 1, 2, 3, 4, 5});
  EXPECT_LT(ComputeInfluenceStats(RbfWeights(m, line.positions(), {}, 0.0)).max_row_sum_error,
            1e-9);
  // Two features at one position: singular, a clear error.
  RowMatrixX3d twice = line.positions();
  twice.row(1) = twice.row(0);
  EXPECT_THROW(RbfWeights(m, twice, {}, 0.0), SolverError);
}

// biharmonic-fem: the same energy with the consistent mass, through the mixed system.
TEST(Baselines, MixedBiharmonicOnAPlaneAndAFeaturelessComponent) {
  const Mesh plane = testing::HeightField(30, 30, 1.0, [](double, double) { return 0.0; });
  const Features f = SampledFeatures(plane, 25);
  RowMatrixX3d d(f.size(), 3);
  for (int k = 0; k < f.size(); ++k)
    d.row(k) << 0.3 * f.items[k].position.x() - 0.1 * f.items[k].position.y(), 1.0, 0.0;
  auto worst_linear_error = [&](const WeightMatrix& w) {
    const RowMatrixX3d out = w * d;
    double worst = 0.0;
    for (int v = 0; v < plane.num_vertices(); ++v)
      worst = std::max(worst, std::abs(out(v, 0) - (0.3 * plane.V(v, 0) - 0.1 * plane.V(v, 1))));
    return worst;
  };
  const WeightMatrix fem = MixedBiharmonicWeights(plane, f.vertices(), 0.0);
  const WeightMatrix lumped = HarmonicWeights(plane, f.vertices(), 2, 0.0);
  // A linear field through 25 features of a 30 x 30 plane: measured worst 0.469 mm (lumped
  // mass 0.455); the same energy, so the two stay close.
  EXPECT_LT(worst_linear_error(fem), 0.5);
  EXPECT_LT(worst_linear_error(fem), 1.1 * worst_linear_error(lumped));
  const InfluenceStats st = ComputeInfluenceStats(fem);
  EXPECT_LT(st.max_row_sum_error, 1e-12);
  EXPECT_EQ(st.empty_rows, 0);
  for (int k = 0; k < f.size(); ++k) {  // a feature follows only its own feature
    EXPECT_NEAR(fem.coeff(f.items[k].vertex, k), 1.0, 1e-12);
    EXPECT_NEAR(fem.row(f.items[k].vertex).cwiseAbs().sum(), 1.0, 1e-12);
  }
  // A second component with no feature: empty rows, not a singular solve.
  Mesh two = plane;
  const int n = plane.num_vertices();
  two.V.conservativeResize(2 * n, 3);
  two.V.bottomRows(n) = plane.V.rowwise() + Eigen::RowVector3d(100.0, 0.0, 0.0);
  two.F.conservativeResize(2 * plane.F.rows(), 3);
  two.F.bottomRows(plane.F.rows()) = plane.F.array() + n;
  const InfluenceStats st2 = ComputeInfluenceStats(MixedBiharmonicWeights(two, f.vertices(), 0.0));
  EXPECT_EQ(st2.empty_rows, n);
  EXPECT_LT(st2.max_row_sum_error, 1e-12);
}

// With a support as large as the feature set the best sparse estimate is the dense interpolant
// itself; with 8 of 25 features it stays closer to the dense interpolant of a smooth field than
// the renormalised truncation to the 8 largest weights; a second, featureless component gets
// empty rows; threads do not change the weights.
TEST(SparseBiharmonic, DenseLimitTruncationAndComponents) {
  const Mesh plane = testing::HeightField(24, 24, 1.0, [](double x, double y) {
    return 0.02 * x * y;
  });
  const Features f = SampledFeatures(plane, 25);
  const WeightMatrix dense = HarmonicWeights(plane, f.vertices(), 2, 0.0);
  SparseBiharmonicOptions all;
  all.influences = 8;
  const Features f6 = SampledFeatures(plane, 6);
  const WeightMatrix dense6 = HarmonicWeights(plane, f6.vertices(), 2, 0.0);
  const WeightMatrix sparse6 = SparseBiharmonicWeights(plane, f6.vertices(), all).weights;
  EXPECT_LT((Eigen::MatrixXd(dense6) - Eigen::MatrixXd(sparse6)).cwiseAbs().maxCoeff(), 1e-9);
  const SparseBiharmonicResult r = SparseBiharmonicWeights(plane, f.vertices());
  const InfluenceStats st = ComputeInfluenceStats(r.weights);
  EXPECT_LE(st.max, 8);
  EXPECT_EQ(st.empty_rows, 0);
  EXPECT_LT(st.max_row_sum_error, 1e-12);
  // A smooth field sampled at the features: the sparse weights stay close to the dense
  // interpolant, closer than the truncation to the same 8 largest weights.
  Eigen::VectorXd d(f.size());
  for (int k = 0; k < f.size(); ++k)
    d[k] = std::sin(0.2 * f.items[k].position.x()) * std::cos(0.15 * f.items[k].position.y());
  const Eigen::VectorXd ref = dense * d;
  const double sparse_err = (r.weights * d - ref).norm();
  std::vector<WeightTriplet> t;
  for (int v = 0; v < dense.rows(); ++v) {
    std::vector<std::pair<double, int>> row;
    for (WeightMatrix::InnerIterator it(dense, v); it; ++it)
      row.push_back({-std::abs(it.value()), static_cast<int>(it.col())});
    std::sort(row.begin(), row.end());
    for (size_t i = 0; i < row.size() && i < 8; ++i)
      t.emplace_back(v, row[i].second, dense.coeff(v, row[i].second));
  }
  const WeightMatrix truncated =
      PruneAndNormalize(WeightsFromTriplets(dense.rows(), dense.cols(), t), 0.0);
  EXPECT_LT(sparse_err, (truncated * d - ref).norm());
  SparseBiharmonicOptions two_threads;
  two_threads.num_threads = 2;
  const WeightMatrix w2 = SparseBiharmonicWeights(plane, f.vertices(), two_threads).weights;
  EXPECT_EQ((Eigen::MatrixXd(w2) - Eigen::MatrixXd(r.weights)).cwiseAbs().maxCoeff(), 0.0);
  Mesh two = plane;
  const int n = plane.num_vertices();
  two.V.conservativeResize(2 * n, 3);
  two.V.bottomRows(n) = plane.V.rowwise() + Eigen::RowVector3d(100.0, 0.0, 0.0);
  two.F.conservativeResize(2 * plane.F.rows(), 3);
  two.F.bottomRows(plane.F.rows()) = plane.F.array() + n;
  const InfluenceStats st2 =
      ComputeInfluenceStats(SparseBiharmonicWeights(two, f.vertices()).weights);
  EXPECT_EQ(st2.empty_rows, n);
  EXPECT_LT(st2.max_row_sum_error, 1e-12);
  SparseBiharmonicOptions bad;
  bad.influences = 9;
  EXPECT_THROW(SparseBiharmonicWeights(plane, f.vertices(), bad), InvalidInput);
}

TEST(Reconstruct, FramesAndShapeErrors) {
  const Case& c = BumpCase();
  const Rig rig = FitRig(c.mesh, c.features, &c.seg, FitOptions{});
  Mesh frame = c.mesh;
  frame.V.col(2).array() += 1.5;
  const Motion motion = MotionFromMeshes(rig, {frame}, {"up"});
  ASSERT_EQ(motion.frames.size(), 1u);
  const std::vector<Mesh> out = Reconstruct(rig, motion);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_LT((out[0].V - frame.V).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(out[0].F, c.mesh.F);
  Motion bad = motion;
  bad.frames[0].conservativeResize(3, 3);
  EXPECT_THROW(Reconstruct(rig, bad), InvalidInput);
  bad = motion;
  bad.frames[0](0, 0) = std::nan("");
  EXPECT_THROW(Reconstruct(rig, bad), InvalidInput);
  Mesh small;
  small.V = RowMatrixX3d::Zero(3, 3);
  EXPECT_THROW(MotionFromMeshes(rig, {small}, {"small"}), InvalidInput);
}

}  // namespace
}  // namespace facerig
