// ICT-FaceKit (../shared/data/ict-facekit, MIT) on the rig protocol: face area
// (vertices 0..9408, quads fan-split), cm -> mm, the 57 expressions at weight 1, the 68
// Multi-PIE landmark vertices as FPS seeds. Shared by test_ict and the ict_table tool.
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
#include "core/topology.h"
#include "landmarks/sample_features.h"
#include "tests/extract_archive.h"

namespace facerig::testing {

constexpr int kIctFaceVertices = 9409;

// Minimal OBJ reading for this fixed data set: "v" lines and fan-triangulated "f" lines.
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

/// Splits a comma-separated list, dropping empty items (the table tools' list options).
inline std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string t;
  while (std::getline(ss, t, ','))
    if (!t.empty()) out.push_back(t);
  return out;
}

/// The .obj files of `dir`, sorted by name (the order of the expression / identity lists).
inline std::vector<std::filesystem::path> SortedObjFiles(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".obj") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

struct IctData {
  bool ok = false;
  Mesh face;
  std::vector<int> landmarks;
  std::vector<std::string> names;
  std::vector<Mesh> expressions;
};

/// Loads (once) the face area and its 57 expressions; `ok` false when the data is absent.
/// `tmp` is the folder the expression archive is extracted into.
inline const IctData& LoadIctData(const std::string& shared_data, const std::string& tmp) {
  namespace fs = std::filesystem;
  static const IctData ict = [&] {
    IctData d;
    const fs::path root = fs::path(shared_data) / "ict-facekit";
    if (!fs::exists(root / "generic_neutral_mesh.obj")) return d;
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
    const fs::path dir = fs::path(tmp) / "ict_expressions";
    if (!ExtractArchiveOnce((root / "expressions.tar.xz").string(), dir.string())) return d;
    for (const fs::path& f : SortedObjFiles(dir)) {
      Mesh m = d.face;
      ParseIctObj(f.string(), kIctFaceVertices, &m.V, nullptr);
      if (m.V.rows() != kIctFaceVertices) return d;
      d.names.push_back(f.stem().string());
      d.expressions.push_back(std::move(m));
    }
    d.ok = d.face.num_vertices() == kIctFaceVertices && d.landmarks.size() == 68 &&
           d.expressions.size() == 57;
    return d;
  }();
  return ict;
}

/// The protocol's features: geodesic FPS seeded with the 68 landmarks, `count` in all.
inline Features IctFeatures(const IctData& d, int count) {
  SampleFeaturesOptions o;
  o.count = count;
  std::vector<std::string> names;
  for (size_t i = 0; i < d.landmarks.size(); ++i) names.push_back("dlib68_" + std::to_string(i));
  return SampleFeatures(d.face, d.landmarks, names, {}, o);
}

// Lip labels: +1 upper lip side, -1 lower, 0 elsewhere (farther than `radius` mm from the
// mouth opening). The mouth loop is the boundary loop nearest landmark 62 (inner upper lip);
// its corners are the loop vertices nearest landmarks 60 and 64.
inline std::vector<int> LipSides(const IctData& d, double radius, std::vector<double>* mouth_dist) {
  const Mesh& m = d.face;
  const auto loops = BoundaryLoops(m);
  auto nearest_on = [&](const std::vector<int>& loop, int v) {
    int best = 0;
    double bd = 1e300;
    for (size_t i = 0; i < loop.size(); ++i) {
      const double dd = (m.V.row(loop[i]) - m.V.row(v)).squaredNorm();
      if (dd < bd) bd = dd, best = static_cast<int>(i);
    }
    return std::make_pair(best, bd);
  };
  const int l60 = d.landmarks[60], l62 = d.landmarks[62], l64 = d.landmarks[64];
  size_t mouth = 0;
  double bd = 1e300;
  for (size_t i = 0; i < loops.size(); ++i) {
    const double dd = nearest_on(loops[i], l62).second;
    if (dd < bd) bd = dd, mouth = i;
  }
  const auto& loop = loops[mouth];
  const int n = static_cast<int>(loop.size());
  const int c0 = nearest_on(loop, l60).first, c1 = nearest_on(loop, l64).first;
  const int up = nearest_on(loop, l62).first;
  // Arc from c0 forward to c1; is `up` on it?
  auto on_arc = [&](int i) { return ((i - c0 + n) % n) <= ((c1 - c0 + n) % n); };
  const bool forward_is_upper = on_arc(up);
  std::vector<int> upper, lower;
  for (int i = 0; i < n; ++i) {
    if (i == c0 || i == c1) continue;
    (on_arc(i) == forward_is_upper ? upper : lower).push_back(loop[i]);
  }
  std::vector<int> src = upper;
  src.insert(src.end(), lower.begin(), lower.end());
  std::vector<int> label;
  *mouth_dist = GeodesicDistances(m, src, {}, &label);
  std::vector<int> side(m.num_vertices(), 0);
  for (int v = 0; v < m.num_vertices(); ++v)
    if ((*mouth_dist)[v] <= radius && label[v] >= 0)
      side[v] = label[v] < static_cast<int>(upper.size()) ? 1 : -1;
  return side;
}


// Seam measure: mean |d(u) - d(w)| / |u - w| of the displacement over mesh edges whose ends
// lie in different segments, over the same for edges inside one segment, pooled over frames.
// A C0 patchwork with creases or steps along its segment edges scores above the truth.
inline double SeamRatio(const Mesh& rest, const std::vector<RowMatrixX3d>& frames,
                 const std::vector<int>& vertex_segment) {
  double sc = 0.0, si = 0.0;
  long long nc = 0, ni = 0;
  for (const RowMatrixX3d& X : frames) {
    for (int f = 0; f < rest.num_faces(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int u = rest.F(f, k), w = rest.F(f, (k + 1) % 3);
        if (u > w || vertex_segment[u] < 0 || vertex_segment[w] < 0) continue;
        const double len = (rest.V.row(u) - rest.V.row(w)).norm();
        if (len <= 0.0) continue;
        const double g = ((X.row(u) - rest.V.row(u)) - (X.row(w) - rest.V.row(w))).norm() / len;
        if (vertex_segment[u] != vertex_segment[w]) {
          sc += g;
          ++nc;
        } else {
          si += g;
          ++ni;
        }
      }
    }
  }
  return nc && ni && si > 0.0 ? (sc / nc) / (si / ni) : 0.0;
}

}  // namespace facerig::testing
