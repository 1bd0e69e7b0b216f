// Geodesic farthest-point sampling and features.json.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/errors.h"
#include "landmarks/features_io.h"
#include "landmarks/sample_features.h"

namespace facerig {
namespace {

// nx by ny grid of unit squares (size `h` mm) split into triangles, optionally without the
// faces of a horizontal slit (an "opening") through the middle.
Mesh Grid(int nx, int ny, double h, bool slit = false) {
  Mesh m;
  m.V.resize((nx + 1) * (ny + 1), 3);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) m.V.row(j * (nx + 1) + i) << i * h, j * h, 0.0;
  std::vector<Eigen::Vector3i> f;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      if (slit && j == ny / 2 && i >= nx / 4 && i < 3 * nx / 4) continue;
      const int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      f.emplace_back(a, b, d);
      f.emplace_back(a, d, c);
    }
  }
  m.F.resize(f.size(), 3);
  for (size_t k = 0; k < f.size(); ++k) m.F.row(k) = f[k].transpose();
  return m;
}

TEST(SampleFeaturesOptions, DefaultsAreValid) {
  EXPECT_TRUE(SampleFeaturesOptions().Check());
  SampleFeaturesOptions o;
  o.count = 0;
  EXPECT_FALSE(o.Check());
  o.spacing_mm = -1.0;
  EXPECT_FALSE(o.Check());
  o.spacing_mm = 5.0;
  EXPECT_TRUE(o.Check());
}

TEST(GeodesicDistances, FlatGridIsNearlyEuclidean) {
  const Mesh m = Grid(40, 40, 1.0);
  const std::vector<double> d = GeodesicDistances(m, {0});
  double worst = 0.0;
  for (int v = 1; v < m.num_vertices(); ++v) {
    const double e = m.V.row(v).norm();
    worst = std::max(worst, std::abs(d[v] - e) / e);
  }
  // Pure edge Dijkstra is off by up to 8% here (the diagonal-free directions); the
  // triangle-unfolding correction keeps it within 2%.
  EXPECT_LT(worst, 0.02);
  EXPECT_GE(worst, 0.0);
}

TEST(GeodesicDistances, DoNotCrossAnOpening) {
  const Mesh m = Grid(40, 40, 1.0, /*slit=*/true);
  const int below = 19 * 41 + 20, above = 21 * 41 + 20;  // either side of the slit's middle
  const std::vector<double> d = GeodesicDistances(m, {below});
  const double euclid = (m.V.row(above) - m.V.row(below)).norm();
  EXPECT_NEAR(euclid, 2.0, 1e-12);
  // Around the slit end: at least 2 * 10 mm sideways.
  EXPECT_GT(d[above], 19.9);
}

TEST(FarthestPointSampling, SeedsFirstCountAndDeterminism) {
  const Mesh m = Grid(30, 30, 1.0);
  SampleFeaturesOptions o;
  o.count = 40;
  SamplingStats stats;
  const std::vector<int> a = FarthestPointSampling(m, {465, 3}, {}, o, &stats);
  const std::vector<int> b = FarthestPointSampling(m, {465, 3}, {}, o);
  ASSERT_EQ(a.size(), 40u);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a[0], 465);
  EXPECT_EQ(a[1], 3);
  // Farthest from the two seeds is a grid corner.
  EXPECT_EQ(a[2], 30 * 31 + 30);
  // 40 points on 900 mm^2: spacing of a well spread set is around 4-6 mm.
  EXPECT_GT(stats.min_spacing_mm, 2.5);
  EXPECT_LT(stats.coverage_radius_mm, 6.0);
  EXPECT_LE(stats.min_spacing_mm, stats.mean_spacing_mm);
  EXPECT_LE(stats.mean_spacing_mm, stats.max_spacing_mm);
}

TEST(FarthestPointSampling, SpacingStopsWhenCovered) {
  const Mesh m = Grid(30, 30, 1.0);
  SampleFeaturesOptions o;
  o.count = 0;
  o.spacing_mm = 5.0;
  SamplingStats stats;
  const std::vector<int> f = FarthestPointSampling(m, {}, {}, o, &stats);
  EXPECT_LT(stats.coverage_radius_mm, 5.0);
  EXPECT_GT(f.size(), 10u);
  EXPECT_LT(f.size(), 60u);
}

TEST(FarthestPointSampling, StaysInRegion) {
  const Mesh m = Grid(20, 20, 1.0);
  std::vector<bool> region(m.num_vertices(), false);
  for (int v = 0; v < m.num_vertices(); ++v) region[v] = m.V(v, 0) <= 10.0;
  SampleFeaturesOptions o;
  o.count = 15;
  const std::vector<int> f = FarthestPointSampling(m, {0}, region, o);
  ASSERT_EQ(f.size(), 15u);
  for (int v : f) EXPECT_LE(m.V(v, 0), 10.0);
}

TEST(FarthestPointSampling, BadInputThrows) {
  const Mesh m = Grid(10, 10, 1.0);
  SampleFeaturesOptions o;
  o.count = 5;
  EXPECT_THROW(FarthestPointSampling(m, {-1}, {}, o), InvalidInput);
  EXPECT_THROW(FarthestPointSampling(m, {1000}, {}, o), InvalidInput);
  EXPECT_THROW(FarthestPointSampling(m, {3, 3}, {}, o), InvalidInput);
  EXPECT_THROW(FarthestPointSampling(m, {1, 2, 3, 4, 5, 6}, {}, o), InvalidInput);
  EXPECT_THROW(FarthestPointSampling(m, {}, std::vector<bool>(m.num_vertices(), false), o),
               InvalidInput);
  EXPECT_THROW(FarthestPointSampling(m, {}, std::vector<bool>(3, true), o), InvalidInput);
  o.count = 0;
  EXPECT_THROW(FarthestPointSampling(m, {}, {}, o), InvalidInput);
}

TEST(FeaturesIo, RoundTripAndRejection) {
  const Mesh m = Grid(10, 10, 2.0);
  SampleFeaturesOptions o;
  o.count = 12;
  const Features f = SampleFeatures(m, {60}, {"pronasale"}, {}, o);
  ASSERT_EQ(f.size(), 12);
  EXPECT_EQ(f.items[0].landmark, "pronasale");
  EXPECT_TRUE(f.items[1].landmark.empty());
  EXPECT_NO_THROW(ValidateFeatures(f, m, "test"));
  const std::filesystem::path dir = std::filesystem::path(FACERIG_TEST_TMP) / "landmarks";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "features.json").string();
  WriteFeatures(path, f);
  const Features g = ReadFeatures(path);
  ASSERT_EQ(g.size(), f.size());
  for (int i = 0; i < f.size(); ++i) {
    EXPECT_EQ(g.items[i].id, f.items[i].id);
    EXPECT_EQ(g.items[i].vertex, f.items[i].vertex);
    EXPECT_NEAR((g.items[i].position - f.items[i].position).norm(), 0.0, 1e-9);
    EXPECT_EQ(g.items[i].landmark, f.items[i].landmark);
  }
  EXPECT_EQ(g.mesh_sha256, MeshChecksum(m));
  nlohmann::json j = FeaturesToJson(f);
  j["format"] = "facerig.landmarks";
  EXPECT_THROW(FeaturesFromJson(j, "t"), InvalidInput);
  j = FeaturesToJson(f);
  j["version"] = 2;
  EXPECT_THROW(FeaturesFromJson(j, "t"), InvalidInput);
  j = FeaturesToJson(f);
  j["features"][0].erase("vertex");
  EXPECT_THROW(FeaturesFromJson(j, "t"), InvalidInput);
  j = FeaturesToJson(f);
  j["features"][0]["position"] = {1, 2};
  EXPECT_THROW(FeaturesFromJson(j, "t"), InvalidInput);
  EXPECT_THROW(ReadFeatures((dir / "missing.json").string()), IoError);
  // Features against another mesh: checksum mismatch.
  Mesh other = m;
  other.V(0, 2) += 1.0;
  EXPECT_THROW(ValidateFeatures(f, other, "t"), InvalidInput);
  Features dup = f;
  dup.items[1].vertex = dup.items[0].vertex;
  dup.mesh_sha256.clear();
  EXPECT_THROW(ValidateFeatures(dup, m, "t"), InvalidInput);
  EXPECT_THROW(MakeFeatures(m, {1, 1}), InvalidInput);
}

}  // namespace
}  // namespace facerig
