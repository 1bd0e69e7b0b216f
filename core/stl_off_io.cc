// STL (ASCII and binary) and OFF (OFF, COFF, NOFF, STOFF and combinations) readers/writers.
//
// STL stores every triangle with its own three corners and no shared vertices. The reader
// merges corners with exactly equal positions (bitwise after -0 -> +0; no tolerance), in
// order of first appearance, so that the vertex count and the connectivity are meaningful.
// Binary vs ASCII: a file whose size is exactly 84 + 50 * (its triangle count) is binary
// (even if it starts with "solid", as some exporters write); otherwise a file starting with
// "solid" is ASCII; anything else is treated as (malformed) binary.
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "core/atomic_file.h"
#include "core/io_detail.h"

namespace facerig {
namespace io_detail {
namespace {

// Merges exactly-equal positions into shared vertices (open-addressing hash table).
class VertexMerger {
 public:
  int Add(double x, double y, double z) {
    // -0 and +0 compare equal but have different bits: normalize.
    const double k[3] = {x == 0.0 ? 0.0 : x, y == 0.0 ? 0.0 : y, z == 0.0 ? 0.0 : z};
    if (2 * (pos_.size() / 3 + 1) > table_.size()) Grow();
    const std::size_t mask = table_.size() - 1;
    for (std::size_t h = Hash(k) & mask;; h = (h + 1) & mask) {
      const int idx = table_[h];
      if (idx < 0) {
        table_[h] = static_cast<int>(pos_.size() / 3);
        pos_.insert(pos_.end(), k, k + 3);
        return table_[h];
      }
      const double* p = &pos_[3 * static_cast<std::size_t>(idx)];
      if (p[0] == k[0] && p[1] == k[1] && p[2] == k[2]) return idx;
    }
  }
  void Reserve(std::size_t n) {
    pos_.reserve(3 * n);
    std::size_t size = 16;
    while (size < 2 * n) size *= 2;
    if (size > table_.size()) Rehash(size);
  }
  std::vector<double>& positions() { return pos_; }

 private:
  static std::size_t Hash(const double* k) {
    std::uint64_t h = 0x9e3779b97f4a7c15ULL;
    for (int i = 0; i < 3; ++i) {
      std::uint64_t u;
      std::memcpy(&u, &k[i], 8);
      h = (h ^ u) * 0xff51afd7ed558ccdULL;
      h ^= h >> 32;
    }
    return static_cast<std::size_t>(h);
  }
  void Grow() { Rehash(table_.empty() ? 16 : 2 * table_.size()); }
  void Rehash(std::size_t size) {
    table_.assign(size, -1);
    const std::size_t mask = size - 1;
    const int n = static_cast<int>(pos_.size() / 3);
    for (int i = 0; i < n; ++i) {
      std::size_t h = Hash(&pos_[3 * static_cast<std::size_t>(i)]) & mask;
      while (table_[h] >= 0) h = (h + 1) & mask;
      table_[h] = i;
    }
  }

  std::vector<int> table_;
  std::vector<double> pos_;
};

Mesh Assemble(std::vector<double>& pos, std::vector<int>& tris) {
  Mesh mesh;
  const long long nv = static_cast<long long>(pos.size() / 3);
  const long long nt = static_cast<long long>(tris.size() / 3);
  mesh.V = Eigen::Map<RowMatrixX3d>(pos.data(), nv, 3);
  mesh.F = Eigen::Map<RowMatrixX3i>(tris.data(), nt, 3);
  return mesh;
}

bool StartsWithSolid(std::string_view data) {
  std::size_t i = 0;
  while (i < data.size() && (IsBlank(data[i]) || data[i] == '\n')) ++i;
  return data.compare(i, 5, "solid") == 0;
}

Mesh ReadBinaryStl(std::string_view data, const std::string& path) {
  if (data.size() < 84) {
    Fail("binary STL is " + std::to_string(data.size()) + " bytes, shorter than its 84-byte header",
         AtByte(path, data.size()), "the file is truncated; " + std::string(kFixFile));
  }
  std::uint32_t n;
  std::memcpy(&n, data.data() + 80, 4);
  if constexpr (__BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__) n = __builtin_bswap32(n);
  const unsigned long long need = 84ULL + 50ULL * n;
  if (need != data.size()) {
    Fail("binary STL declares " + std::to_string(n) + " triangles (" + std::to_string(need) +
             " bytes) but the file is " + std::to_string(data.size()) + " bytes",
         AtByte(path, 80), "the file is truncated or not an STL; " + std::string(kFixFile));
  }
  if (n == 0) Fail("binary STL has no triangles", AtByte(path, 80), "give a file with a mesh");
  VertexMerger merger;
  merger.Reserve(n / 2 + 3);
  std::vector<int> tris;
  tris.reserve(3ULL * n);
  const char* p = data.data() + 84;
  for (std::uint32_t t = 0; t < n; ++t, p += 50) {
    for (int c = 0; c < 3; ++c) {
      float xyz[3];
      std::memcpy(xyz, p + 12 + 12 * c, 12);
      if constexpr (__BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__) {
        for (float& f : xyz) {
          std::uint32_t u;
          std::memcpy(&u, &f, 4);
          u = __builtin_bswap32(u);
          std::memcpy(&f, &u, 4);
        }
      }
      if (!std::isfinite(xyz[0]) || !std::isfinite(xyz[1]) || !std::isfinite(xyz[2])) {
        Fail("triangle " + std::to_string(t) + " has a non-finite coordinate (NaN or Inf)",
             AtByte(path, static_cast<std::size_t>(p - data.data()) + 12 + 12 * c));
      }
      tris.push_back(merger.Add(xyz[0], xyz[1], xyz[2]));
    }
  }
  return Assemble(merger.positions(), tris);
}

Mesh ReadAsciiStl(std::string_view data, const std::string& path) {
  VertexMerger merger;
  std::vector<int> tris, poly;
  LineReader lines(data.data(), data.data() + data.size());
  std::string_view line;
  enum State { kOutside, kInSolid, kInFacet, kInLoop } state = kOutside;
  bool finished = false;
  while (lines.Next(&line)) {
    Tokens tok(line);
    std::string_view key;
    if (!tok.Next(&key)) continue;
    const long ln = lines.line();
    auto bad = [&](const std::string& what) { Fail(what, AtLine(path, ln)); };
    if (key == "solid") {
      if (state != kOutside) bad("'solid' inside a solid");
      state = kInSolid;
      finished = false;
    } else if (key == "facet") {
      if (state != kInSolid) bad("'facet' outside a solid or inside another facet");
      state = kInFacet;
    } else if (key == "outer") {
      if (state != kInFacet) bad("'outer loop' outside a facet");
      state = kInLoop;
      poly.clear();
    } else if (key == "vertex") {
      if (state != kInLoop) bad("'vertex' outside an outer loop");
      double x[3];
      std::string_view t;
      for (double& v : x) {
        if (!tok.Next(&t) || !ParseDouble(t, &v)) bad("vertex line needs 3 numbers");
      }
      if (!std::isfinite(x[0]) || !std::isfinite(x[1]) || !std::isfinite(x[2])) {
        bad("vertex has a non-finite coordinate (NaN or Inf)");
      }
      poly.push_back(merger.Add(x[0], x[1], x[2]));
    } else if (key == "endloop") {
      if (state != kInLoop) bad("'endloop' without 'outer loop'");
      if (poly.size() < 3) {
        bad("facet has " + std::to_string(poly.size()) + " vertices, a face needs at least 3");
      }
      for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
        tris.insert(tris.end(), {poly[0], poly[k], poly[k + 1]});
      }
      state = kInFacet;
    } else if (key == "endfacet") {
      if (state != kInFacet) bad("'endfacet' without 'facet'");
      state = kInSolid;
    } else if (key == "endsolid") {
      if (state != kInSolid) bad("'endsolid' inside a facet");
      state = kOutside;
      finished = true;
    } else {
      bad("unknown ASCII STL keyword '" + std::string(key.substr(0, 40)) + "'");
    }
  }
  if (!finished || state != kOutside) {
    Fail("ASCII STL ends before 'endsolid'", AtLine(path, lines.line()),
         "the file is truncated; " + std::string(kFixFile));
  }
  return Assemble(merger.positions(), tris);
}

// Next line that is not empty or a comment, with any '#' comment cut off.
bool NextContentLine(LineReader& lines, std::string_view* line) {
  while (lines.Next(line)) {
    const std::size_t hash = line->find('#');
    if (hash != std::string_view::npos) *line = line->substr(0, hash);
    std::string_view t;
    if (Tokens(*line).Next(&t)) return true;
  }
  return false;
}

bool LooksFloat(std::string_view t) { return t.find_first_of(".eE") != std::string_view::npos; }

}  // namespace

Mesh ReadStl(std::string_view data, const std::string& path, const ReadMeshOptions&) {
  if (data.size() >= 84) {
    std::uint32_t n;
    std::memcpy(&n, data.data() + 80, 4);
    if constexpr (__BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__) n = __builtin_bswap32(n);
    if (84ULL + 50ULL * n == data.size()) return ReadBinaryStl(data, path);
  }
  if (StartsWithSolid(data)) return ReadAsciiStl(data, path);
  return ReadBinaryStl(data, path);
}

Mesh ReadOff(std::string_view data, const std::string& path, const ReadMeshOptions&) {
  LineReader lines(data.data(), data.data() + data.size());
  std::string_view line;
  if (!NextContentLine(lines, &line)) {
    Fail("OFF file is empty (no 'OFF' header)", AtLine(path, 1), "give an OFF file");
  }
  Tokens head(line);
  std::string_view magic;
  head.Next(&magic);
  std::string_view m = magic;
  const bool st = m.substr(0, 2) == "ST";
  if (st) m.remove_prefix(2);
  const bool color = !m.empty() && m.front() == 'C';
  if (color) m.remove_prefix(1);
  const bool normal = !m.empty() && m.front() == 'N';
  if (normal) m.remove_prefix(1);
  if (m != "OFF") {
    Fail("not an OFF file: header '" + std::string(magic.substr(0, 40)) +
             "' (supported: OFF, COFF, NOFF, CNOFF, STOFF and combinations)",
         AtLine(path, lines.line()), "give an ASCII OFF file");
  }
  long header_line = lines.line();
  std::string_view t;
  long long counts[3] = {0, 0, 0};
  int got = 0;
  Tokens count_tok = head;
  if (count_tok.Next(&t) && t == "BINARY") {
    Fail("binary OFF is not supported", AtLine(path, header_line), "convert it to ASCII OFF");
  }
  count_tok = head;
  for (;;) {
    while (got < 3 && count_tok.Next(&t)) {
      if (!ParseInt(t, &counts[got]) || counts[got] < 0) {
        Fail("OFF counts must be non-negative integers, got '" + std::string(t.substr(0, 40)) + "'",
             AtLine(path, lines.line()));
      }
      ++got;
    }
    if (got >= 2) break;
    if (!NextContentLine(lines, &line)) {
      Fail("OFF file ends before the vertex and face counts", AtLine(path, lines.line()),
           "the file is truncated; " + std::string(kFixFile));
    }
    count_tok = Tokens(line);
    header_line = lines.line();
  }
  const long long nv = counts[0], nf = counts[1];
  // Each vertex line needs at least "x y z\n" (6 bytes), each face "3 a b c\n" (8 bytes).
  const unsigned long long bytes = data.size();
  if (static_cast<unsigned long long>(nv) > bytes / 6 ||
      static_cast<unsigned long long>(nf) > bytes / 8) {
    Fail("OFF declares " + std::to_string(nv) + " vertices and " + std::to_string(nf) +
             " faces, more than a " + std::to_string(bytes) + "-byte file can hold",
         AtLine(path, header_line), "the file is truncated or its header is wrong");
  }
  if (nv == 0)
    Fail("OFF file has no vertices", AtLine(path, header_line), "give a file with a mesh");
  Mesh mesh;
  mesh.V.resize(nv, 3);
  if (normal) mesh.N.resize(nv, 3);
  if (color) mesh.C.resize(nv, 3);
  if (st) mesh.UV.resize(nv, 2);
  std::vector<double> vals;
  std::vector<std::string_view> toks;
  for (long long i = 0; i < nv; ++i) {
    if (!NextContentLine(lines, &line)) {
      Fail("OFF file ends after " + std::to_string(i) + " of " + std::to_string(nv) + " vertices",
           AtLine(path, lines.line()), "the file is truncated; " + std::string(kFixFile));
    }
    const long ln = lines.line();
    Tokens tok(line);
    vals.clear();
    toks.clear();
    while (tok.Next(&t)) {
      double v;
      if (!ParseDouble(t, &v)) {
        Fail("'" + std::string(t.substr(0, 40)) + "' is not a number", AtLine(path, ln));
      }
      vals.push_back(v);
      toks.push_back(t);
    }
    const std::size_t need = 3 + (normal ? 3 : 0) + (color ? 3 : 0) + (st ? 2 : 0);
    if (vals.size() < need) {
      Fail("OFF vertex " + std::to_string(i) + " has " + std::to_string(vals.size()) +
               " values, expected " + std::to_string(need),
           AtLine(path, ln));
    }
    if (!std::isfinite(vals[0]) || !std::isfinite(vals[1]) || !std::isfinite(vals[2])) {
      Fail("vertex " + std::to_string(i) + " has a non-finite coordinate (NaN or Inf)",
           AtLine(path, ln));
    }
    for (int k = 0; k < 3; ++k) mesh.V(i, k) = vals[k];
    std::size_t at = 3;
    if (normal) {
      for (int k = 0; k < 3; ++k) mesh.N(i, k) = vals[at + k];
      at += 3;
    }
    // Colour: 3 or 4 values (alpha ignored); the texture coordinates, if any, are last.
    if (color) {
      const bool as_float =
          LooksFloat(toks[at]) || LooksFloat(toks[at + 1]) || LooksFloat(toks[at + 2]);
      for (int k = 0; k < 3; ++k) {
        const double v = vals[at + k];
        mesh.C(i, k) = as_float ? UnitToByte(v)
                                : static_cast<std::uint8_t>(v <= 0     ? 0
                                                            : v >= 255 ? 255
                                                                       : v);
      }
    }
    if (st) {
      mesh.UV(i, 0) = vals[vals.size() - 2];
      mesh.UV(i, 1) = vals[vals.size() - 1];
    }
  }
  std::vector<int> tris, poly;
  for (long long f = 0; f < nf; ++f) {
    if (!NextContentLine(lines, &line)) {
      Fail("OFF file ends after " + std::to_string(f) + " of " + std::to_string(nf) + " faces",
           AtLine(path, lines.line()), "the file is truncated; " + std::string(kFixFile));
    }
    const long ln = lines.line();
    Tokens tok(line);
    long long n;
    if (!tok.Next(&t) || !ParseInt(t, &n)) {
      Fail("OFF face line must start with its vertex count", AtLine(path, ln));
    }
    if (n < 3) {
      Fail("face " + std::to_string(f) + " has " + std::to_string(n) +
               " vertices, a face needs at least 3",
           AtLine(path, ln));
    }
    if (static_cast<std::size_t>(n) > line.size()) {
      Fail("face " + std::to_string(f) + " declares " + std::to_string(n) +
               " vertices but its line is too short",
           AtLine(path, ln));
    }
    poly.clear();
    for (long long k = 0; k < n; ++k) {
      long long idx;
      if (!tok.Next(&t)) {
        Fail("face " + std::to_string(f) + " lists fewer than " + std::to_string(n) +
                 " vertex indices",
             AtLine(path, ln));
      }
      if (!ParseInt(t, &idx)) {
        Fail("face index '" + std::string(t.substr(0, 40)) + "' is not an integer",
             AtLine(path, ln));
      }
      if (idx < 0 || idx >= nv) {
        Fail("face " + std::to_string(f) + " refers to vertex " + std::to_string(idx) +
                 ", out of range [0, " + std::to_string(nv - 1) + "]",
             AtLine(path, ln));
      }
      poly.push_back(static_cast<int>(idx));
    }
    for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
      tris.insert(tris.end(), {poly[0], poly[k], poly[k + 1]});
    }
  }
  mesh.F = Eigen::Map<RowMatrixX3i>(tris.data(), static_cast<long long>(tris.size() / 3), 3);
  if (st) mesh.FUV = mesh.F;
  return mesh;
}

void WriteStl(const std::string& path, const Mesh& mesh, const WriteMeshOptions&) {
  const long long nf = mesh.F.rows();
  if (nf > 0xffffffffLL) throw InvalidInput("too many faces for STL, " + path);
  std::string out(84 + 50 * static_cast<std::size_t>(nf), '\0');
  const char header[] = "binary STL written by facerig " FACERIG_VERSION;
  std::memcpy(&out[0], header, std::min<std::size_t>(sizeof(header) - 1, 80));
  std::uint32_t n = static_cast<std::uint32_t>(nf);
  auto put = [&](std::size_t at, const void* p, std::size_t bytes) {
    std::memcpy(&out[at], p, bytes);
    if constexpr (__BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__) {
      for (std::size_t i = 0; i < bytes / 2; ++i) std::swap(out[at + i], out[at + bytes - 1 - i]);
    }
  };
  put(80, &n, 4);
  for (long long f = 0; f < nf; ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    Eigen::Vector3d nrm = (b - a).cross(c - a);
    const double len = nrm.norm();
    if (len > 0) nrm /= len;
    const std::size_t at = 84 + 50 * static_cast<std::size_t>(f);
    const Eigen::Vector3d* vs[4] = {&nrm, &a, &b, &c};
    for (int r = 0; r < 4; ++r) {
      for (int k = 0; k < 3; ++k) {
        const float v = static_cast<float>((*vs[r])(k));
        put(at + 12 * r + 4 * k, &v, 4);
      }
    }
  }
  WriteTextFileAtomically(path, out);
}

void WriteOff(const std::string& path, const Mesh& mesh, const WriteMeshOptions& options) {
  const bool colors = options.colors && mesh.has_colors();
  const long long nv = mesh.V.rows(), nf = mesh.F.rows();
  std::string out;
  out.reserve(static_cast<std::size_t>(nv) * 40 + static_cast<std::size_t>(nf) * 24 + 64);
  out += colors ? "COFF\n" : "OFF\n";
  out += std::to_string(nv) + " " + std::to_string(nf) + " 0\n";
  for (long long i = 0; i < nv; ++i) {
    for (int k = 0; k < 3; ++k) {
      if (k) out.push_back(' ');
      AppendNumber(out, mesh.V(i, k));
    }
    if (colors) {
      for (int k = 0; k < 3; ++k) {
        out.push_back(' ');
        AppendNumber(out, static_cast<long long>(mesh.C(i, k)));
      }
      out += " 255";
    }
    out.push_back('\n');
  }
  for (long long f = 0; f < nf; ++f) {
    out += "3";
    for (int k = 0; k < 3; ++k) {
      out.push_back(' ');
      AppendNumber(out, static_cast<long long>(mesh.F(f, k)));
    }
    out.push_back('\n');
  }
  WriteTextFileAtomically(path, out);
}

}  // namespace io_detail
}  // namespace facerig
