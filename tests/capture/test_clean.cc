// Tests of the clean stage (capture/clean_mesh.h) on a synthetic bumpy height field with
// injected defects (ground truth known analytically) and on the real ICT-FaceKit face.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>

#include "capture/clean_mesh.h"
#include "capture/decimate.h"
#include "capture/denoise.h"
#include "capture/fill_holes.h"
#include "capture/fix_nonmanifold.h"
#include "capture/mesh_edit.h"
#include "capture/remove_components.h"
#include "capture/surface_distance.h"
#include "capture/trim_borders.h"
#include "core/errors.h"
#include "core/mesh_io.h"
#include "core/openmesh_adapter.h"
#include "core/topology.h"

namespace facerig {
namespace {

// The analytic surface z = Height(x, y) (mm) and its colour.
double Height(double x, double y) {
  return 30.0 * std::exp(-(x * x + y * y) / 5000.0) + 1.5 * std::sin(x / 9.0) * std::cos(y / 11.0);
}
Eigen::Vector3d Colour(double x, double y) {
  return {128 + 100 * std::sin(x / 25.0), 128 + 100 * std::cos(y / 30.0),
          128 + 60 * std::sin((x + y) / 35.0)};
}

// n x n grid with spacing `step` (mm) starting at (x0, y0), z = Height + dz, CCW from +z.
Mesh Grid(int nx, int ny, double step, double x0, double y0, double dz = 0) {
  Mesh m;
  m.V.resize(nx * ny, 3);
  m.C.resize(nx * ny, 3);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const double x = x0 + i * step, y = y0 + j * step;
      m.V.row(j * nx + i) << x, y, Height(x, y) + dz;
      const Eigen::Vector3d c = Colour(x, y);
      for (int k = 0; k < 3; ++k) m.C(j * nx + i, k) = static_cast<std::uint8_t>(std::lround(c[k]));
    }
  }
  m.F.resize(2 * (nx - 1) * (ny - 1), 3);
  int f = 0;
  for (int j = 0; j + 1 < ny; ++j) {
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = j * nx + i, b = a + 1, c = a + nx + 1, d = a + nx;
      m.F.row(f++) << a, b, c;
      m.F.row(f++) << a, c, d;
    }
  }
  return m;
}

// Appends `part` (its own vertices) to `mesh`.
void Append(Mesh& mesh, const Mesh& part) {
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  mesh.V.conservativeResize(nv + part.num_vertices(), 3);
  mesh.V.bottomRows(part.num_vertices()) = part.V;
  mesh.C.conservativeResize(nv + part.num_vertices(), 3);
  mesh.C.bottomRows(part.num_vertices()) = part.C;
  mesh.F.conservativeResize(nf + part.num_faces(), 3);
  mesh.F.bottomRows(part.num_faces()) = part.F.array() + nv;
}

int AddVertex(Mesh& mesh, const Eigen::Vector3d& p) {
  const int v = mesh.num_vertices();
  mesh.V.conservativeResize(v + 1, 3);
  mesh.V.row(v) = p;
  mesh.C.conservativeResize(v + 1, 3);
  mesh.C.row(v) << 10, 10, 10;
  return v;
}

void AddFace(Mesh& mesh, int a, int b, int c) {
  const int f = mesh.num_faces();
  mesh.F.conservativeResize(f + 1, 3);
  mesh.F.row(f) << a, b, c;
}

// Removes the faces whose centroid lies within radius r (xy) of (cx, cy).
void CutHole(Mesh& mesh, double cx, double cy, double r) {
  std::vector<bool> remove(mesh.num_faces(), false);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) c += mesh.V.row(mesh.F(f, k)).transpose() / 3.0;
    remove[f] = std::hypot(c.x() - cx, c.y() - cy) < r;
  }
  RemoveFaces(mesh, remove);
}

constexpr int kN = 141;  // 141 x 141 = 19881 vertices, 1 mm spacing, x and y in [-70, 70]
constexpr double kX0 = -70;
int GridIndex(int i, int j) { return j * kN + i; }
int GridAt(double x, double y) {
  return GridIndex(static_cast<int>(std::lround(x - kX0)), static_cast<int>(std::lround(y - kX0)));
}

struct DefectScan {
  Mesh mesh;
  int grid_vertices = kN * kN;
};

// The scan defects clean handles, each a known number of times.
DefectScan MakeDefectScan() {
  DefectScan scan;
  Mesh& m = scan.mesh;
  m = Grid(kN, kN, 1.0, kX0, kX0);
  // Holes: three under the 12 mm limit, one above it.
  CutHole(m, -35, -35, 2.5);
  CutHole(m, 35, -35, 3.5);
  CutHole(m, -35, 35, 4.5);
  CutHole(m, 30, 30, 12.0);
  // Three one-triangle fins on interior edges, one two-triangle fin.
  for (int k = 0; k < 3; ++k) {
    const int a = GridAt(10.0 * k, -50), b = a + 1;
    const int p =
        AddVertex(m, 0.5 * (m.V.row(a) + m.V.row(b)).transpose() + Eigen::Vector3d(0, 0, 5));
    AddFace(m, a, b, p);
  }
  {
    const int a = GridAt(40, -50), b = a + 1;
    const int p = AddVertex(m, m.V.row(a).transpose() + Eigen::Vector3d(0, 0, 5));
    const int q = AddVertex(m, m.V.row(b).transpose() + Eigen::Vector3d(0, 0, 5));
    AddFace(m, a, b, p);
    AddFace(m, b, q, p);
  }
  // A bow-tie: a triangle hanging off one interior vertex.
  {
    const int v = GridAt(-50, 0);
    const int p = AddVertex(m, m.V.row(v).transpose() + Eigen::Vector3d(2, 0, 4));
    const int q = AddVertex(m, m.V.row(v).transpose() + Eigen::Vector3d(0, 2, 4));
    AddFace(m, v, p, q);
  }
  // Two floating islands and one large piece (a "shoulder", 6% of the area).
  Append(m, Grid(5, 5, 1.0, -52, 48, 20));
  Append(m, Grid(5, 5, 1.0, 48, -12, 20));
  Append(m, Grid(61, 21, 1.0, -30, -60, -40));
  // Spikes on the bottom border (y = -70): vertices pulled 8 mm out.
  for (int i : {20, 60, 100}) m.V.row(GridIndex(i, 0)) += Eigen::RowVector3d(0, -8, 3);
  // Duplicated faces (same vertex set, rotated or reversed) near (0, 20).
  {
    const int first = 2 * ((90 - 1) * (kN - 1) + 60);  // a face row well inside
    for (int k = 0; k < 40; ++k) {
      const Eigen::RowVector3i f = m.F.row(first + 2 * k);
      if (k % 2 == 0)
        AddFace(m, f[1], f[2], f[0]);
      else
        AddFace(m, f[0], f[2], f[1]);
    }
  }
  // Degenerate faces: five with a repeated index, three of zero area (a new vertex in the
  // middle of an interior edge).
  for (int k = 0; k < 5; ++k) {
    const int a = GridAt(-20 + 2 * k, 50);
    AddFace(m, a, a, a + 1);
  }
  for (int k = 0; k < 3; ++k) {
    const int a = GridAt(-20 + 3 * k, 55), b = a + 1;
    const int mid = AddVertex(m, 0.5 * (m.V.row(a) + m.V.row(b)).transpose());
    AddFace(m, a, b, mid);
  }
  return scan;
}

TEST(CleanOptions, DefaultsAreValid) {
  EXPECT_TRUE(CleanOptions().Check());
  EXPECT_TRUE(FillHolesOptions().Check());
  EXPECT_TRUE(TrimBordersOptions().Check());
  EXPECT_TRUE(RemoveComponentsOptions().Check());
  EXPECT_TRUE(DenoiseOptions().Check());
  EXPECT_TRUE(DecimateOptions().Check());
}

TEST(CleanOptions, RejectsOutOfRange) {
  Mesh m = Grid(10, 10, 1, 0, 0);
  CleanOptions o;
  o.min_component_fraction = 1.5;
  EXPECT_FALSE(o.Check());
  EXPECT_THROW(CleanMesh(m, o), InvalidInput);
  o = CleanOptions();
  o.spike_threshold = 0.5;
  EXPECT_FALSE(o.Check());
  o = CleanOptions();
  o.max_hole_edges = 2;
  EXPECT_FALSE(o.Check());
  o = CleanOptions();
  o.max_hole_diameter_mm = std::nan("");
  EXPECT_FALSE(o.Check());
  o = CleanOptions();
  o.target_vertices = -1;
  EXPECT_FALSE(o.Check());
  o = CleanOptions();
  o.denoise_iterations = 1000;
  EXPECT_FALSE(o.Check());
}

class CleanDefects : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    raw_ = new DefectScan(MakeDefectScan());
    clean_ = new Mesh(raw_->mesh);
    report_ = new CleanReport(CleanMesh(*clean_));
  }
  static void TearDownTestSuite() {
    delete raw_;
    delete clean_;
    delete report_;
  }
  static DefectScan* raw_;
  static Mesh* clean_;
  static CleanReport* report_;
};
DefectScan* CleanDefects::raw_ = nullptr;
Mesh* CleanDefects::clean_ = nullptr;
CleanReport* CleanDefects::report_ = nullptr;

TEST_F(CleanDefects, InputHasTheDefects) {
  const TopologyStats s = ComputeTopologyStats(raw_->mesh);
  EXPECT_GE(s.nonmanifold_edges, 4 + 3);  // fins, zero-area faces, duplicates
  EXPECT_GE(s.duplicate_faces, 40);
  EXPECT_GE(s.components, 4);
}

TEST_F(CleanDefects, ResultIsOneManifoldComponent) {
  const TopologyStats s = ComputeTopologyStats(*clean_);
  EXPECT_EQ(s.components, 1);
  EXPECT_EQ(s.nonmanifold_edges, 0);
  EXPECT_EQ(s.nonmanifold_vertices, 0);
  EXPECT_EQ(s.degenerate_faces, 0);
  EXPECT_EQ(s.duplicate_faces, 0);
  EXPECT_EQ(s.isolated_vertices, 0);
  EXPECT_EQ(s.boundary_loops, 2);  // outer border + the hole above the limit
  EXPECT_NO_THROW(ToTriMesh(*clean_));
  EXPECT_EQ(report_->after.components, 1);
  EXPECT_EQ(report_->vertices_after, clean_->num_vertices());
  EXPECT_TRUE(clean_->has_colors());
}

TEST_F(CleanDefects, EachDefectIsCounted) {
  const CleanReport& r = *report_;
  EXPECT_EQ(r.degenerate_faces_removed, 8);
  EXPECT_EQ(r.vertices_merged, 3);
  EXPECT_EQ(r.duplicate_faces_removed, 40);
  EXPECT_EQ(r.nonmanifold_edges_fixed, 4);
  EXPECT_EQ(r.nonmanifold_faces_removed, 4);
  EXPECT_EQ(r.nonmanifold_vertices_fixed, 2);  // bow-tie + the two-triangle fin's foot
  EXPECT_EQ(r.faces_flipped, 0);
  EXPECT_EQ(r.border_spikes_trimmed, 3);
  EXPECT_EQ(r.islands_removed, 4);  // two floating patches, fin remainder, bow-tie triangle
  EXPECT_EQ(r.large_components_removed, 1);
  EXPECT_EQ(r.large_component_faces_removed, 2 * 60 * 20);
  EXPECT_EQ(r.holes_found, 4);
  EXPECT_EQ(r.holes_filled, 3);
  EXPECT_EQ(r.holes_left_too_large, 1);
  EXPECT_EQ(r.holes_left_failed, 0);
  EXPECT_GT(r.hole_vertices_added, 50);
  EXPECT_EQ(static_cast<int>(r.filled_vertices.size()), r.hole_vertices_added);
  const nlohmann::json j = ToJson(r);
  EXPECT_EQ(j.at("holes_filled").get<int>(), 3);
  EXPECT_EQ(j.at("after").at("components").get<int>(), 1);
}

TEST_F(CleanDefects, SpikesAreGone) {
  // No boundary edge on the outer border is longer than a grid diagonal.
  const auto loops = BoundaryLoops(*clean_);
  double longest = 0;
  for (const auto& loop : loops)
    for (size_t i = 0; i < loop.size(); ++i)
      longest = std::max(
          longest, (clean_->V.row(loop[i]) - clean_->V.row(loop[(i + 1) % loop.size()])).norm());
  EXPECT_LT(longest, 1.5);
  for (int i : {20, 60, 100}) EXPECT_EQ(report_->new_from_old[GridIndex(i, 0)], -1);
}

TEST_F(CleanDefects, FilledPatchesAreFairAndColoured) {
  ASSERT_FALSE(report_->filled_vertices.empty());
  double worst = 0, worst_colour = 0;
  for (int v : report_->filled_vertices) {
    const double x = clean_->V(v, 0), y = clean_->V(v, 1);
    worst = std::max(worst, std::abs(clean_->V(v, 2) - Height(x, y)));
    const Eigen::Vector3d c = Colour(x, y);
    for (int k = 0; k < 3; ++k)
      worst_colour = std::max(worst_colour, std::abs(clean_->C(v, k) - c[k]));
  }
  std::cout << "filled vertices: " << report_->filled_vertices.size() << ", worst deviation "
            << worst << " mm, worst colour error " << worst_colour << "\n";
  EXPECT_LT(worst, 0.1) << "mm from the analytic surface";
  EXPECT_LT(worst_colour, 4.0) << "colour levels";
  // Refinement matched the 1 mm density: patch edges between 0.5 and 2 mm on average.
  std::vector<bool> is_new(clean_->num_vertices(), false);
  for (int v : report_->filled_vertices) is_new[v] = true;
  double sum = 0;
  int count = 0;
  for (int f = 0; f < clean_->num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = clean_->F(f, k), b = clean_->F(f, (k + 1) % 3);
      if (!is_new[a] && !is_new[b]) continue;
      sum += (clean_->V.row(a) - clean_->V.row(b)).norm();
      ++count;
    }
  }
  ASSERT_GT(count, 0);
  EXPECT_GT(sum / count, 0.6);
  EXPECT_LT(sum / count, 1.6);
}

TEST_F(CleanDefects, SurvivingVerticesKeepOrderAndPosition) {
  const auto& map = report_->new_from_old;
  ASSERT_EQ(static_cast<int>(map.size()), raw_->mesh.num_vertices());
  int last = -1, kept = 0;
  for (int v = 0; v < raw_->grid_vertices; ++v) {
    if (map[v] < 0) continue;
    EXPECT_GT(map[v], last);
    last = map[v];
    ++kept;
    ASSERT_LT((clean_->V.row(map[v]) - raw_->mesh.V.row(v)).norm(), 1e-12);
    ASSERT_EQ(clean_->C.row(map[v]), raw_->mesh.C.row(v));
  }
  // Only the big hole's inside, the spike tips and merged-away vertices are gone.
  EXPECT_GT(kept, raw_->grid_vertices - 600);
  EXPECT_GE(map[GridAt(0, 0)], 0);
  // Every filled vertex is not the image of an input vertex.
  std::vector<bool> hit(clean_->num_vertices(), false);
  for (int m : map)
    if (m >= 0) hit[m] = true;
  for (int v : report_->filled_vertices) EXPECT_FALSE(hit[v]);
}

TEST(Clean, BadInputIsRejected) {
  Mesh empty;
  EXPECT_THROW(CleanMesh(empty), InvalidInput);
  Mesh points = Grid(5, 5, 1, 0, 0);
  points.F.resize(0, 3);
  try {
    CleanMesh(points);
    ADD_FAILURE() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("no faces"), std::string::npos) << e.what();
  }
  // All fins: eight triangles on one edge.
  Mesh fins;
  fins.V.resize(10, 3);
  fins.V.row(0) << 0, 0, 0;
  fins.V.row(1) << 1, 0, 0;
  for (int k = 0; k < 8; ++k) fins.V.row(2 + k) << 0.5, std::cos(k * 0.7), std::sin(k * 0.7);
  fins.F.resize(8, 3);
  for (int k = 0; k < 8; ++k) fins.F.row(k) << 0, 1, 2 + k;
  try {
    CleanMesh(fins);
    ADD_FAILURE() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("not a surface"), std::string::npos) << e.what();
  }
  Mesh nan = Grid(5, 5, 1, 0, 0);
  nan.V(3, 1) = std::nan("");
  EXPECT_THROW(CleanMesh(nan), InvalidInput);
  Mesh bad_index = Grid(5, 5, 1, 0, 0);
  bad_index.F(2, 1) = 1000;
  EXPECT_THROW(CleanMesh(bad_index), InvalidInput);
  Mesh all_degenerate = Grid(5, 5, 1, 0, 0);
  all_degenerate.F.col(1) = all_degenerate.F.col(0);
  EXPECT_THROW(CleanMesh(all_degenerate), InvalidInput);
}

TEST(Clean, CleanMeshIsUnchanged) {
  Mesh m = Grid(60, 50, 1.0, -30, -25);
  const Mesh original = m;
  const CleanReport r = CleanMesh(m);
  EXPECT_EQ(m.num_vertices(), original.num_vertices());
  EXPECT_EQ(m.num_faces(), original.num_faces());
  EXPECT_EQ((m.V - original.V).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((m.F - original.F).cwiseAbs().maxCoeff(), 0);
  EXPECT_EQ(r.border_spikes_trimmed, 0);
  EXPECT_EQ(r.holes_found, 0);
}

TEST(Clean, FlippedFacesAreReoriented) {
  Mesh m = Grid(30, 30, 1.0, -15, -15);
  for (int f = 0; f < 100; f += 3) std::swap(m.F(f, 1), m.F(f, 2));
  const CleanReport r = CleanMesh(m);
  EXPECT_EQ(r.faces_flipped, 34);
  EXPECT_NO_THROW(ToTriMesh(m));
  // Majority orientation kept: normals still point up.
  const RowMatrixX3d n = ComputeFaceNormals(m);
  EXPECT_GT(n.col(2).minCoeff(), 0.5);
}

TEST(Clean, KeepsTheComponentNearestTheCentre) {
  Mesh face = Grid(101, 101, 1.0, -50, -50);
  Mesh body = Grid(201, 61, 1.0, -100, -200);  // larger, below the face
  Mesh both = face;
  Append(both, body);
  Mesh largest = both;
  CleanReport r = CleanMesh(largest);
  EXPECT_EQ(largest.num_faces(), body.num_faces());
  EXPECT_EQ(r.large_components_removed, 1);
  CleanOptions o;
  o.keep_component = KeepComponent::kNearestCentre;
  Mesh nearest = both;
  r = CleanMesh(nearest, o);
  EXPECT_EQ(nearest.num_faces(), face.num_faces());
  EXPECT_EQ(r.large_component_faces_removed, body.num_faces());
  EXPECT_EQ(r.new_from_old[0], 0);
  EXPECT_EQ(r.new_from_old[face.num_vertices()], -1);
}

TEST(Clean, BorderBandIsTrimmed) {
  Mesh m = Grid(41, 41, 1.0, -20, -20);
  CleanOptions o;
  o.border_trim_width_mm = 2.5;
  const CleanReport r = CleanMesh(m, o);
  // Vertices within 2.5 mm (along edges) of the border go: 3 rings, 35 x 35 remain.
  EXPECT_EQ(m.num_vertices(), 35 * 35);
  EXPECT_EQ(r.border_faces_trimmed, 2 * 40 * 40 - 2 * 34 * 34);
}

TEST(Clean, DenoiseReducesNoise) {
  Mesh m = Grid(81, 81, 1.0, -40, -40);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.15);
  for (int v = 0; v < m.num_vertices(); ++v) m.V(v, 2) += noise(rng);
  auto rms = [](const Mesh& mesh) {
    double s = 0;
    for (int v = 0; v < mesh.num_vertices(); ++v)
      s += std::pow(mesh.V(v, 2) - Height(mesh.V(v, 0), mesh.V(v, 1)), 2);
    return std::sqrt(s / mesh.num_vertices());
  };
  const double before = rms(m);
  CleanOptions o;
  o.denoise_iterations = 3;
  const CleanReport r = CleanMesh(m, o);
  const double after = rms(m);
  EXPECT_EQ(r.denoise_iterations, 3);
  EXPECT_GT(r.denoise_mean_displacement_mm, 0.02);
  EXPECT_LT(after, 0.6 * before) << before << " -> " << after;
}

TEST(Clean, DecimatesToTarget) {
  Mesh m = Grid(101, 101, 1.0, -50, -50);
  const Mesh original = m;
  CleanOptions o;
  o.target_vertices = 3000;
  const CleanReport r = CleanMesh(m, o);
  EXPECT_LE(m.num_vertices(), 3000);
  EXPECT_GE(m.num_vertices(), 2900);
  EXPECT_EQ(r.decimated_vertices_removed, original.num_vertices() - m.num_vertices());
  const TopologyStats s = ComputeTopologyStats(m);
  EXPECT_EQ(s.components, 1);
  EXPECT_EQ(s.nonmanifold_edges + s.nonmanifold_vertices + s.degenerate_faces, 0);
  EXPECT_EQ(s.boundary_loops, 1);
  // Survivors keep their position and order; the surface stays within 0.3 mm of the truth.
  int last = -1;
  for (int v = 0; v < original.num_vertices(); ++v) {
    const int n = r.new_from_old[v];
    if (n < 0) continue;
    EXPECT_GT(n, last);
    last = n;
    ASSERT_EQ((m.V.row(n) - original.V.row(v)).norm(), 0.0);
  }
  double worst = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) c += m.V.row(m.F(f, k)).transpose() / 3.0;
    worst = std::max(worst, std::abs(c.z() - Height(c.x(), c.y())));
  }
  EXPECT_LT(worst, 0.3);
}

TEST(FillHoles, LaplacianAndNoFairingAlsoClose) {
  for (Fairing fairing : {Fairing::kNone, Fairing::kLaplacian, Fairing::kBiLaplacian}) {
    Mesh m = Grid(41, 41, 1.0, -20, -20);
    CutHole(m, 0, 0, 4.5);
    FillHolesOptions o;
    o.fairing = fairing;
    const FillHolesResult r = FillHoles(m, o);
    EXPECT_EQ(r.holes_found, 1);
    EXPECT_EQ(r.holes_filled, 1);
    const TopologyStats s = ComputeTopologyStats(m);
    EXPECT_EQ(s.boundary_loops, 1);
    EXPECT_EQ(s.nonmanifold_edges + s.nonmanifold_vertices, 0);
    double worst = 0;
    for (int v : r.new_vertices)
      worst = std::max(worst, std::abs(m.V(v, 2) - Height(m.V(v, 0), m.V(v, 1))));
    // A bi-Laplacian patch follows the curvature; the flat refinement does not.
    if (fairing == Fairing::kBiLaplacian) {
      EXPECT_LT(worst, 0.1);
    } else if (fairing == Fairing::kLaplacian) {
      EXPECT_LT(worst, 0.5);
    }
  }
}

TEST(Clean, RandomDamageAlwaysGivesOneManifoldComponent) {
  for (int seed = 1; seed <= 6; ++seed) {
    std::mt19937 rng(seed);
    Mesh m = Grid(70, 70, 1.0, -35, -35);
    std::uniform_real_distribution<double> pos(-36, 36), radius(0.5, 4.0), unit(0, 1);
    // Holes anywhere, overlapping each other and the border.
    for (int h = 0; h < 25; ++h) CutHole(m, pos(rng), pos(rng), radius(rng));
    std::uniform_int_distribution<int> face(0, m.num_faces() - 1);
    const int nf = m.num_faces();
    for (int k = 0; k < 30; ++k) {
      const int f = face(rng) % nf;
      const double u = unit(rng);
      if (u < 0.3) {  // fin
        const int p = AddVertex(m, m.V.row(m.F(f, 0)).transpose() + Eigen::Vector3d(0, 0, 2));
        AddFace(m, m.F(f, 0), m.F(f, 1), p);
      } else if (u < 0.6) {  // duplicate, reversed
        AddFace(m, m.F(f, 0), m.F(f, 2), m.F(f, 1));
      } else if (u < 0.8) {  // bow-tie on a corner
        const int p = AddVertex(m, m.V.row(m.F(f, 2)).transpose() + Eigen::Vector3d(1, 0, 3));
        const int q = AddVertex(m, m.V.row(m.F(f, 2)).transpose() + Eigen::Vector3d(0, 1, 3));
        AddFace(m, m.F(f, 2), p, q);
      } else {  // flipped face
        std::swap(m.F(f, 1), m.F(f, 2));
      }
    }
    const CleanReport r = CleanMesh(m);
    const TopologyStats s = ComputeTopologyStats(m);
    EXPECT_EQ(s.components, 1) << "seed " << seed;
    EXPECT_EQ(s.nonmanifold_edges + s.nonmanifold_vertices, 0) << "seed " << seed;
    EXPECT_EQ(s.degenerate_faces, 0) << "seed " << seed;
    EXPECT_EQ(s.duplicate_faces, 0) << "seed " << seed;
    EXPECT_EQ(s.isolated_vertices, 0) << "seed " << seed;
    EXPECT_NO_THROW(ToTriMesh(m)) << "seed " << seed;
    EXPECT_EQ(r.holes_found, r.holes_filled + r.holes_left_too_large + r.holes_left_failed);
    EXPECT_EQ(s.boundary_loops, 1 + r.holes_left_too_large + r.holes_left_failed)
        << "seed " << seed;
    EXPECT_GT(m.num_vertices(), 4000) << "seed " << seed;
  }
}

// Closed UV sphere (radius r mm) with `rings` latitude rings.
Mesh Sphere(double r, int rings, int segments) {
  Mesh m;
  m.V.resize(2 + (rings - 1) * segments, 3);
  m.V.row(0) << 0, 0, r;
  m.V.row(1) << 0, 0, -r;
  auto at = [&](int ring, int s) { return 2 + (ring - 1) * segments + (s % segments); };
  for (int ring = 1; ring < rings; ++ring) {
    const double theta = M_PI * ring / rings;
    for (int s = 0; s < segments; ++s) {
      const double phi = 2 * M_PI * s / segments;
      m.V.row(at(ring, s)) << r * std::sin(theta) * std::cos(phi),
          r * std::sin(theta) * std::sin(phi), r * std::cos(theta);
    }
  }
  std::vector<std::array<int, 3>> faces;
  for (int s = 0; s < segments; ++s) {
    faces.push_back({0, at(1, s), at(1, s + 1)});
    faces.push_back({1, at(rings - 1, s + 1), at(rings - 1, s)});
    for (int ring = 1; ring + 1 < rings; ++ring) {
      faces.push_back({at(ring, s), at(ring + 1, s), at(ring + 1, s + 1)});
      faces.push_back({at(ring, s), at(ring + 1, s + 1), at(ring, s + 1)});
    }
  }
  m.F.resize(faces.size(), 3);
  for (size_t f = 0; f < faces.size(); ++f) m.F.row(f) << faces[f][0], faces[f][1], faces[f][2];
  return m;
}

TEST(FillHoles, ClosedSurfaceWithHolesIsClosed) {
  Mesh m = Sphere(40, 60, 120);
  std::vector<bool> remove(m.num_faces(), false);
  for (int f = 0; f < m.num_faces(); ++f) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) c += m.V.row(m.F(f, k)).transpose() / 3.0;
    remove[f] =
        (c - Eigen::Vector3d(40, 0, 0)).norm() < 4 || (c - Eigen::Vector3d(0, 40, 0)).norm() < 3;
  }
  RemoveFaces(m, remove);
  RemoveUnreferencedVertices(m);
  ASSERT_EQ(ComputeTopologyStats(m).boundary_loops, 2);
  const CleanReport r = CleanMesh(m);
  EXPECT_EQ(r.holes_found, 2);
  EXPECT_EQ(r.holes_filled, 2);
  const TopologyStats s = ComputeTopologyStats(m);
  EXPECT_EQ(s.boundary_edges, 0);
  EXPECT_EQ(s.nonmanifold_edges + s.nonmanifold_vertices, 0);
  double worst = 0;
  for (int v : r.filled_vertices) worst = std::max(worst, std::abs(m.V.row(v).norm() - 40.0));
  EXPECT_LT(worst, 0.1) << "mm off the sphere";
}

// The ICT-FaceKit face area (vertices 0..9408 of the generic neutral), in mm.
Mesh IctFace() {
  const std::string path =
      std::string(FACERIG_SHARED_DATA) + "/ict-facekit/generic_neutral_mesh.obj";
  if (!std::filesystem::exists(path)) return Mesh();
  ReadMeshOptions ro;
  ro.scale = 10.0;  // cm -> mm
  ro.load_texture = false;
  const Mesh full = ReadMesh(path, ro);
  std::vector<bool> keep(full.num_faces(), false);
  for (int f = 0; f < full.num_faces(); ++f) keep[f] = full.F.row(f).maxCoeff() <= 9408;
  return SubMesh(full, keep);
}

TEST(Clean, IctFaceKeepsEyesAndMouthOpen) {
  Mesh face = IctFace();
  if (face.num_vertices() == 0) GTEST_SKIP() << "no ICT-FaceKit data";
  ASSERT_EQ(face.num_vertices(), 9409);
  const Mesh original = face;
  const CleanReport r = CleanMesh(face);
  EXPECT_EQ(face.num_vertices(), 9409);
  EXPECT_EQ(face.num_faces(), original.num_faces());
  EXPECT_EQ(r.holes_filled, 0);
  EXPECT_EQ(r.holes_left_too_large, 3);  // two eyes and the mouth
  EXPECT_EQ(r.border_spikes_trimmed, 0);
  EXPECT_EQ(r.after.components, 1);
  EXPECT_EQ(r.after.nonmanifold_edges + r.after.nonmanifold_vertices, 0);
  EXPECT_EQ((face.V - original.V).cwiseAbs().maxCoeff(), 0.0);
}

TEST(Clean, IctFaceHolesAreFilledOnTheSurface) {
  const Mesh original = IctFace();
  if (original.num_vertices() == 0) GTEST_SKIP() << "no ICT-FaceKit data";
  // Two centres far from every boundary (eyes, mouth, outline): the farthest vertex, then the
  // farthest one at least 40 mm from it.
  const std::vector<char> boundary = BoundaryVertices(original);
  std::vector<double> clearance(original.num_vertices(), 1e300);
  for (int v = 0; v < original.num_vertices(); ++v)
    for (int b = 0; b < original.num_vertices(); ++b)
      if (boundary[b])
        clearance[v] = std::min(clearance[v], (original.V.row(v) - original.V.row(b)).norm());
  int c0 = 0, c1 = -1;
  for (int v = 0; v < original.num_vertices(); ++v)
    if (clearance[v] > clearance[c0]) c0 = v;
  for (int v = 0; v < original.num_vertices(); ++v)
    if ((original.V.row(v) - original.V.row(c0)).norm() > 40 &&
        (c1 < 0 || clearance[v] > clearance[c1]))
      c1 = v;
  ASSERT_GE(c1, 0);
  ASSERT_GT(clearance[c1], 10.0);
  Mesh holed = original;
  std::vector<bool> remove(holed.num_faces(), false);
  for (int f = 0; f < holed.num_faces(); ++f) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) c += holed.V.row(holed.F(f, k)).transpose() / 3.0;
    remove[f] = (c - holed.V.row(c0).transpose()).norm() < 5.0 ||
                (c - holed.V.row(c1).transpose()).norm() < 5.0;
  }
  RemoveFaces(holed, remove);
  // The face's edges are 2-4 mm: the rims of these 10 mm cuts span up to about 16 mm.
  CleanOptions options;
  options.max_hole_diameter_mm = 20.0;
  const CleanReport r = CleanMesh(holed, options);
  EXPECT_EQ(r.holes_filled, 2);
  EXPECT_EQ(r.holes_left_too_large, 3);
  ASSERT_FALSE(r.filled_vertices.empty());
  const MeshDistanceQuery query(original, 10.0);
  double worst = 0;
  for (int v : r.filled_vertices)
    worst = std::max(worst, query.Distance(holed.V.row(v).transpose()));
  std::cout << "ICT: " << r.filled_vertices.size() << " filled vertices, worst distance to the "
            << "original surface " << worst << " mm\n";
  EXPECT_LT(worst, 0.5);
}

}  // namespace
}  // namespace facerig
