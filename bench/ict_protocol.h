// The ICT-FaceKit rig protocol of tests/rig/test_ict.cc, for the benchmarks: face area
// (vertices 0..9408, quads fan-split), cm -> mm, 57 expressions at weight 1, features by
// geodesic FPS seeded with the 68 Multi-PIE landmark vertices, errors at every non-feature face
// vertex. The data is read from FACERIG_SHARED_DATA (../shared/data) and the expressions archive
// is extracted into the build folder (FACERIG_BENCH_TMP), never into the source tree.
#pragma once

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/mesh.h"
#include "landmarks/sample_features.h"
#include "tests/extract_archive.h"

namespace facerig::bench {

constexpr int kIctFaceVertices = 9409;

// Minimal OBJ reading for this fixed data set: "v" lines and fan-triangulated "f" lines
// (the same as tests/rig/test_ict.cc, so the two protocols see identical meshes).
inline void ParseIctObj(const std::string& path, int max_vertices, RowMatrixX3d* V,
                        RowMatrixX3i* F) {
  const std::string text = ReadFileToString(path);
  std::vector<double> v;
  std::vector<int> f;
  const char* p = text.c_str();
  const char* end = p + text.size();
  while (p < end) {
    const char* eol = static_cast<const char*>(memchr(p, '\n', end - p));
    if (!eol) eol = end;
    if (p[0] == 'v' && p[1] == ' ') {
      if (static_cast<int>(v.size()) < 3 * max_vertices) {
        char* q;
        const double x = std::strtod(p + 2, &q);
        const double y = std::strtod(q, &q);
        const double z = std::strtod(q, &q);
        v.insert(v.end(), {x, y, z});
      }
    } else if (F && p[0] == 'f' && p[1] == ' ') {
      std::vector<int> idx;
      const char* q = p + 2;
      while (q < eol) {
        while (q < eol && *q == ' ') ++q;
        if (q >= eol || *q == '\r') break;
        idx.push_back(std::atoi(q) - 1);
        while (q < eol && *q != ' ') ++q;
      }
      bool face = true;
      for (int i : idx) face = face && i < max_vertices;
      for (size_t k = 1; face && k + 1 < idx.size(); ++k)
        f.insert(f.end(), {idx[0], idx[k], idx[k + 1]});
    }
    p = eol + 1;
  }
  *V = Eigen::Map<RowMatrixX3d>(v.data(), v.size() / 3, 3) * 10.0;  // cm -> mm
  if (F) *F = Eigen::Map<RowMatrixX3i>(f.data(), f.size() / 3, 3);
}

struct IctData {
  bool ok = false;
  std::string why;
  Mesh face;
  std::vector<int> landmarks;
  std::vector<std::string> names;
  std::vector<Mesh> expressions;
};

/// Loads the neutral face area, the 68 landmarks and the 57 expressions (extracted once into
/// `tmp_dir`/ict_expressions).
inline IctData LoadIctData(const std::string& shared_data, const std::string& tmp_dir) {
  namespace fs = std::filesystem;
  IctData d;
  const fs::path root = fs::path(shared_data) / "ict-facekit";
  if (!fs::exists(root / "generic_neutral_mesh.obj")) {
    d.why = "ICT-FaceKit not found under " + root.string();
    return d;
  }
  ParseIctObj((root / "generic_neutral_mesh.obj").string(), kIctFaceVertices, &d.face.V,
              &d.face.F);
  std::ifstream lm(root / "landmarks_multipie68_vertex_indices.txt");
  std::string line;
  while (std::getline(lm, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream is(line);
    int i;
    while (is >> i)
      if (std::find(d.landmarks.begin(), d.landmarks.end(), i) == d.landmarks.end())
        d.landmarks.push_back(i);
  }
  const fs::path dir = fs::path(tmp_dir) / "ict_expressions";
  if (!facerig::testing::ExtractArchiveOnce((root / "expressions.tar.xz").string(),
                                            dir.string())) {
    d.why = "could not extract expressions.tar.xz";
    return d;
  }
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".obj") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) {
    Mesh m = d.face;
    ParseIctObj(f.string(), kIctFaceVertices, &m.V, nullptr);
    if (m.V.rows() != kIctFaceVertices) {
      d.why = f.string() + " has too few vertices";
      return d;
    }
    d.names.push_back(f.stem().string());
    d.expressions.push_back(std::move(m));
  }
  d.ok = d.face.num_vertices() == kIctFaceVertices && d.landmarks.size() == 68 &&
         d.expressions.size() == 57;
  if (!d.ok) d.why = "unexpected ICT-FaceKit contents";
  return d;
}

/// Features by geodesic FPS seeded with the 68 landmarks (names dlib68_<i>).
inline Features IctFeatures(const IctData& d, int count) {
  SampleFeaturesOptions o;
  o.count = count;
  std::vector<std::string> names;
  for (size_t i = 0; i < d.landmarks.size(); ++i) names.push_back("dlib68_" + std::to_string(i));
  return SampleFeatures(d.face, d.landmarks, names, {}, o);
}

}  // namespace facerig::bench
