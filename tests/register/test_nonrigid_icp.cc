#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>

#include "core/errors.h"
#include "fixtures/synthface.h"
#include "register/nonrigid_icp.h"
#include "register/surface_locator.h"

namespace facerig {
namespace {

SynthFaceOptions Options(int resolution) {
  SynthFaceOptions o;
  o.resolution = resolution;
  o.texture_size = 0;
  o.normals = false;
  return o;
}

// Mean distance from the vertices V to the surface of m.
double MeanDistance(const RowMatrixX3d& V, const Mesh& m) {
  const SurfaceLocator loc(m);
  double s = 0;
  for (int i = 0; i < V.rows(); ++i) s += loc.Closest(V.row(i).transpose(), 1e9).distance;
  return s / V.rows();
}

TEST(RegisterNonRigid, FitsAnotherIdentityAtAnotherResolution) {
  const SynthFace a = GenerateSynthFace(BuiltinIdentity(0), {}, Options(3000));
  const SynthFace b = GenerateSynthFace(BuiltinIdentity(3), {}, Options(5000));
  std::vector<RegisterLandmark> lms;
  for (size_t i = 0; i < a.landmarks.size() && i < b.landmarks.size(); ++i)
    lms.push_back({a.landmarks[i].vertex, b.landmarks[i].position});
  const double before = MeanDistance(a.mesh.V, b.mesh);
  const Registration r = RegisterNonRigid(a.mesh, b.mesh, lms, {});
  const double after = MeanDistance(r.V, b.mesh);
  std::printf("mean distance to the target %.3f -> %.3f mm, landmark RMS %.3f mm, %d solves\n",
              before, after, r.landmark_rms, r.solves);
  EXPECT_LT(after, 0.15);
  EXPECT_LT(after, 0.1 * before);
  EXPECT_LT(r.landmark_rms, 0.5);
  ASSERT_EQ(r.residual.size(), a.mesh.num_vertices());
  const int valid = static_cast<int>(std::count(r.valid.begin(), r.valid.end(), true));
  EXPECT_GT(valid, 0.95 * a.mesh.num_vertices());
}

TEST(RegisterNonRigid, RejectsWhereTheTargetEndsAndKeepsZeroWeightVerticesOnTheMembrane) {
  const SynthFace a = GenerateSynthFace(BuiltinIdentity(0), {}, Options(3000));
  // The target: the same face with its lower part (y < median) cut away.
  Mesh cut = a.mesh;
  std::vector<double> ys(a.mesh.V.col(1).data(), a.mesh.V.col(1).data() + a.mesh.num_vertices());
  std::nth_element(ys.begin(), ys.begin() + ys.size() / 2, ys.end());
  const double y_cut = ys[ys.size() / 2];
  std::vector<bool> keep(a.mesh.num_faces());
  for (int f = 0; f < a.mesh.num_faces(); ++f)
    keep[f] = a.mesh.V(a.mesh.F(f, 0), 1) > y_cut && a.mesh.V(a.mesh.F(f, 1), 1) > y_cut &&
              a.mesh.V(a.mesh.F(f, 2), 1) > y_cut;
  cut = SubMesh(a.mesh, keep);
  // Interior pairs onto the cut edge are rejected: the part the target lacks is left out
  // (border or distance), the rest fits and, with border-to-border matching off, stays where
  // it was (the identity needs no deformation). With it on (the default) the source's own
  // outer edge near the cut is drawn onto the cut edge, which moves the rest a little.
  for (bool match : {false, true}) {
    RegisterOptions o;
    o.match_borders = match;
    const Registration r = RegisterNonRigid(a.mesh, cut, {}, {}, o);
    int below_rejected = 0, below = 0, above_valid = 0, above = 0;
    double moved = 0;
    for (int v = 0; v < a.mesh.num_vertices(); ++v) {
      const double y = a.mesh.V(v, 1);
      if (y < y_cut - 10) ++below, below_rejected += !r.valid[v];
      if (y > y_cut + 10) {
        ++above, above_valid += r.valid[v];
        moved = std::max(moved, (r.V.row(v) - a.mesh.V.row(v)).norm());
      }
    }
    EXPECT_GT(below_rejected, 0.95 * below) << match;
    EXPECT_GT(above_valid, 0.9 * above) << match;  // the face's own outer border is rejected too
    EXPECT_LT(moved, match ? 0.8 : 0.05) << match;
  }
  // Zero weights: the closest points do not pull; with no landmarks nothing moves.
  std::vector<double> zero(a.mesh.num_vertices(), 0.0);
  RegisterOptions one_way;
  one_way.symmetric_weight = 0.0;
  Mesh shifted = a.mesh;
  shifted.V.col(2).array() += 2.0;
  const Registration z = RegisterNonRigid(a.mesh, shifted, {}, zero, one_way);
  EXPECT_LT((z.V - a.mesh.V).rowwise().norm().maxCoeff(), 1e-3);
}

TEST(RegisterNonRigid, RejectsBadInput) {
  const Mesh a = MakeFace(BuiltinIdentity(0), {}, Options(2000));
  RegisterOptions bad;
  bad.stiffness_end = 2 * bad.stiffness_start;
  EXPECT_FALSE(bad.Check());
  EXPECT_TRUE(RegisterOptions{}.Check());
  EXPECT_THROW(RegisterNonRigid(a, a, {}, {}, bad), InvalidInput);
  EXPECT_THROW(RegisterNonRigid(a, a, {{a.num_vertices(), Eigen::Vector3d::Zero()}}, {}),
               InvalidInput);
  EXPECT_THROW(RegisterNonRigid(a, a, {}, {1.0, 2.0}), InvalidInput);
  std::vector<double> negative(a.num_vertices(), 1.0);
  negative[3] = -1;
  EXPECT_THROW(RegisterNonRigid(a, a, {}, negative), InvalidInput);
}

}  // namespace
}  // namespace facerig
