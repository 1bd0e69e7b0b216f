// Wavefront OBJ reader and writer (+ MTL + texture).
//
// Reader: v x y z [w | r g b] (colours 0..1, kept only when every v line has them), vt,
// vn (counted, not kept: OBJ normals live on corners), f with v, v/vt, v//vn, v/vt/vn and
// negative (relative) indices; quads and n-gons fan-triangulated. UVs stay on corners
// (UV/FUV), so V has exactly the file's v lines in order. Faces without vt in a file where
// others have them point to one extra (0, 0) UV. mtllib/usemtl/map_Kd: the texture of the
// first used material that has a map_Kd is loaded (one texture per mesh); a missing MTL
// or image leaves the texture and texture_path empty and the mesh is still returned.
// Comments, blank lines and g, o, s, l, p, and any other statements are ignored.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <vector>

#include "core/atomic_file.h"
#include "core/io_detail.h"
#include "core/safe_path.h"

namespace facerig {
namespace io_detail {
namespace {

// An OBJ names at most this many material libraries (each read up to 64 MiB).
constexpr std::size_t kMaxMaterialLibraries = 16;

// Texture file of each material in an MTL file ("" if it has no map_Kd).
void ParseMtl(const std::string& mtl_path, std::map<std::string, std::string>* textures,
              std::vector<std::string>* order) {
  std::string data;
  try {
    data = ReadFileToString(mtl_path, 64LL << 20);
  } catch (const Error&) {
    return;  // missing or unreadable MTL: no texture
  }
  LineReader lines(data.data(), data.data() + data.size());
  std::string_view line;
  std::string current;
  bool in_material = false;
  while (lines.Next(&line)) {
    Tokens tok(line);
    std::string_view key;
    if (!tok.Next(&key) || key.front() == '#') continue;
    if (key == "newmtl") {
      current = std::string(tok.Rest());
      in_material = true;
      if (!textures->count(current)) {
        (*textures)[current] = "";
        order->push_back(current);
      }
    } else if (key == "map_Kd" && in_material) {
      // Skip options ("-o u v w", "-s u v w", "-bm 1", ...); the rest is the file name.
      std::string_view rest = tok.Rest();
      while (!rest.empty() && rest.front() == '-') {
        Tokens opt(rest);
        std::string_view name, arg;
        opt.Next(&name);
        int args = 1;
        if (name == "-o" || name == "-s" || name == "-t") args = 3;
        if (name == "-mm") args = 2;
        for (int i = 0; i < args; ++i) {
          Tokens probe(opt.Rest());
          std::string_view next;
          if (!probe.Next(&next)) break;
          double d;
          // -o/-s/-t take 1 to 3 numbers.
          if (i > 0 && !ParseDouble(next, &d)) break;
          opt.Next(&arg);
        }
        rest = opt.Rest();
      }
      if (!rest.empty() && (*textures)[current].empty()) (*textures)[current] = std::string(rest);
    }
  }
}

// One corner of an OBJ face: "v", "v/vt", "v//vn" or "v/vt/vn" (1-based or negative).
struct Corner {
  long long v = 0, vt = 0;
  bool has_vt = false;
};

bool ParseCorner(std::string_view tok, Corner* c) {
  const std::size_t s1 = tok.find('/');
  if (!ParseInt(tok.substr(0, s1), &c->v)) return false;
  c->has_vt = false;
  if (s1 == std::string_view::npos) return true;
  std::string_view rest = tok.substr(s1 + 1);
  const std::size_t s2 = rest.find('/');
  std::string_view vt = rest.substr(0, s2);
  if (!vt.empty()) {
    if (!ParseInt(vt, &c->vt)) return false;
    c->has_vt = true;
  }
  if (s2 != std::string_view::npos) {
    long long vn;
    std::string_view n = rest.substr(s2 + 1);
    if (!n.empty() && !ParseInt(n, &vn)) return false;
  }
  return true;
}

}  // namespace

namespace {

// What the lines of an OBJ file declare, gathered in one pass (indices 0-based, checked at the
// end against the final counts).
struct ObjParser {
  std::string path;
  std::vector<double> pos, colors, uvs;
  long long colored_lines = 0;
  std::vector<int> tris, tri_uvs;
  bool any_uv = false, any_no_uv = false;
  long long max_v = -1, max_vt = -1;  // largest positive 0-based index (checked at the end)
  long max_v_line = 0, max_vt_line = 0;
  std::vector<std::string> mtllibs, used_materials;
  std::set<std::string> mtllib_seen, used_seen;
  std::vector<Corner> corners;
  std::vector<int> cv, ct;

  void Vertex(Tokens& tok, long ln);
  void Texcoord(Tokens& tok, long ln);
  void Face(Tokens& tok, long ln);
  Mesh Build() const;
  void LoadTexture(Mesh& mesh) const;
};

void ObjParser::Vertex(Tokens& tok, long ln) {
  double x[7];
  int n = 0;
  std::string_view t;
  while (n < 7 && tok.Next(&t)) {
    if (t.front() == '#') break;
    if (!ParseDouble(t, &x[n])) {
      Fail("'" + std::string(t.substr(0, 40)) + "' is not a number in a v line",
           AtLine(path, ln));
    }
    ++n;
  }
  if (n < 3) Fail("v line needs 3 coordinates", AtLine(path, ln));
  if (!std::isfinite(x[0]) || !std::isfinite(x[1]) || !std::isfinite(x[2])) {
    Fail("vertex " + std::to_string(pos.size() / 3) +
             " has a non-finite coordinate (NaN or Inf)",
         AtLine(path, ln));
  }
  pos.insert(pos.end(), x, x + 3);
  if (n >= 6) {
    colors.insert(colors.end(), x + 3, x + 6);
    ++colored_lines;
  } else {
    colors.insert(colors.end(), {0.0, 0.0, 0.0});
  }
}

void ObjParser::Texcoord(Tokens& tok, long ln) {
  double u[2] = {0.0, 0.0};
  int n = 0;
  std::string_view t;
  while (n < 2 && tok.Next(&t)) {
    if (!ParseDouble(t, &u[n])) {
      Fail("'" + std::string(t.substr(0, 40)) + "' is not a number in a vt line",
           AtLine(path, ln));
    }
    ++n;
  }
  if (n < 1) Fail("vt line needs a texture coordinate", AtLine(path, ln));
  if (!std::isfinite(u[0]) || !std::isfinite(u[1])) {
    Fail("texture coordinate is not finite", AtLine(path, ln));
  }
  uvs.insert(uvs.end(), u, u + 2);
}

void ObjParser::Face(Tokens& tok, long ln) {
  corners.clear();
  std::string_view t;
  while (tok.Next(&t)) {
    if (t.front() == '#') break;
    Corner c;
    if (!ParseCorner(t, &c)) {
      Fail("bad face corner '" + std::string(t.substr(0, 40)) + "'", AtLine(path, ln));
    }
    corners.push_back(c);
  }
  if (corners.size() < 3) {
    Fail("face has " + std::to_string(corners.size()) + " vertices, a face needs at least 3",
         AtLine(path, ln));
  }
  const bool face_uv = corners[0].has_vt;
  cv.clear();
  ct.clear();
  const long long nv_now = static_cast<long long>(pos.size() / 3);
  const long long nt_now = static_cast<long long>(uvs.size() / 2);
  for (const Corner& c : corners) {
    if (c.has_vt != face_uv) {
      Fail("face mixes corners with and without texture coordinates", AtLine(path, ln));
    }
    long long v = c.v;
    if (v == 0) Fail("face vertex index 0 (OBJ indices start at 1)", AtLine(path, ln));
    v = v > 0 ? v - 1 : nv_now + v;
    if (v < 0 || v > 2147483646LL) {
      Fail("face vertex index " + std::to_string(c.v) + " is out of range (" +
               std::to_string(nv_now) + " vertices so far)",
           AtLine(path, ln));
    }
    if (v > max_v) {
      max_v = v;
      max_v_line = ln;
    }
    cv.push_back(static_cast<int>(v));
    if (face_uv) {
      long long vt = c.vt;
      if (vt == 0) Fail("face texture index 0 (OBJ indices start at 1)", AtLine(path, ln));
      vt = vt > 0 ? vt - 1 : nt_now + vt;
      if (vt < 0 || vt > 2147483646LL) {
        Fail("face texture index " + std::to_string(c.vt) + " is out of range (" +
                 std::to_string(nt_now) + " vt so far)",
             AtLine(path, ln));
      }
      if (vt > max_vt) {
        max_vt = vt;
        max_vt_line = ln;
      }
      ct.push_back(static_cast<int>(vt));
    }
  }
  (face_uv ? any_uv : any_no_uv) = true;
  for (std::size_t k = 1; k + 1 < cv.size(); ++k) {
    tris.insert(tris.end(), {cv[0], cv[k], cv[k + 1]});
    if (face_uv)
      tri_uvs.insert(tri_uvs.end(), {ct[0], ct[k], ct[k + 1]});
    else
      tri_uvs.insert(tri_uvs.end(), {-1, -1, -1});
  }
}

Mesh ObjParser::Build() const {
  const long long nv = static_cast<long long>(pos.size() / 3);
  if (nv == 0) Fail("OBJ file has no vertices (no v lines)", path, "give a file with a mesh");
  if (max_v >= nv) {
    Fail("face refers to vertex " + std::to_string(max_v + 1) + " but the file has " +
             std::to_string(nv) + " vertices",
         AtLine(path, max_v_line));
  }
  const long long nuv = static_cast<long long>(uvs.size() / 2);
  if (max_vt >= nuv) {
    Fail("face refers to texture coordinate " + std::to_string(max_vt + 1) + " but the file has " +
             std::to_string(nuv) + " vt lines",
         AtLine(path, max_vt_line));
  }
  Mesh mesh;
  mesh.V = Eigen::Map<const RowMatrixX3d>(pos.data(), nv, 3);
  const long long nt = static_cast<long long>(tris.size() / 3);
  mesh.F = Eigen::Map<const RowMatrixX3i>(tris.data(), nt, 3);
  if (colored_lines == nv) {
    mesh.C.resize(nv, 3);
    for (long long i = 0; i < 3 * nv; ++i) mesh.C.data()[i] = UnitToByte(colors[i]);
  }
  if (any_uv) {
    const bool dummy = any_no_uv;
    mesh.UV.resize(nuv + (dummy ? 1 : 0), 2);
    if (nuv > 0) mesh.UV.topRows(nuv) = Eigen::Map<const RowMatrixX2d>(uvs.data(), nuv, 2);
    if (dummy) mesh.UV.row(nuv).setZero();
    mesh.FUV.resize(nt, 3);
    for (long long i = 0; i < 3 * nt; ++i) {
      mesh.FUV.data()[i] = tri_uvs[i] < 0 ? static_cast<int>(nuv) : tri_uvs[i];
    }
  }
  return mesh;
}

// The texture of the first used material that has one (else the first library's), read only
// from inside the OBJ's folder.
void ObjParser::LoadTexture(Mesh& mesh) const {
  std::map<std::string, std::string> textures;
  std::vector<std::string> order;
  const std::string dir = DirName(path);
  for (const std::string& lib : mtllibs) {
    const std::string full = FileNamedIn(dir, lib);
    std::error_code ec;
    if (std::filesystem::is_regular_file(full, ec)) {
      ParseMtl(full, &textures, &order);
    } else {
      // "mtllib a.mtl b.mtl": several names on one line.
      Tokens names(lib);
      std::string_view n;
      while (names.Next(&n)) {
        const std::string one = FileNamedIn(dir, std::string(n));
        if (std::filesystem::is_regular_file(one, ec)) ParseMtl(one, &textures, &order);
      }
    }
  }
  std::string chosen;
  const std::vector<std::string>& candidates = used_materials.empty() ? order : used_materials;
  for (const std::string& m : candidates) {
    auto it = textures.find(m);
    if (it != textures.end() && !it->second.empty()) {
      chosen = it->second;
      break;
    }
  }
  if (!chosen.empty()) {
    const std::string tex = FileNamedIn(dir, chosen);
    cv::Mat image;
    std::error_code ec;
    if (std::filesystem::is_regular_file(tex, ec)) image = cv::imread(tex, cv::IMREAD_COLOR);
    if (!image.empty()) {
      mesh.texture = image;
      mesh.texture_path = tex;
    }
  }
}

}  // namespace

Mesh ReadObj(std::string_view data, const std::string& path, const ReadMeshOptions& options) {
  ObjParser obj;
  obj.path = path;
  LineReader lines(data.data(), data.data() + data.size());
  std::string_view line;
  while (lines.Next(&line)) {
    Tokens tok(line);
    std::string_view key;
    if (!tok.Next(&key) || key.front() == '#') continue;
    const long ln = lines.line();
    if (key == "v") {
      obj.Vertex(tok, ln);
    } else if (key == "vt") {
      obj.Texcoord(tok, ln);
    } else if (key == "f" || key == "fo") {
      obj.Face(tok, ln);
    } else if (key == "mtllib") {
      // Each library is read once, and at most kMaxMaterialLibraries of them.
      const std::string rest(tok.Rest());
      if (!rest.empty() && obj.mtllibs.size() < kMaxMaterialLibraries &&
          obj.mtllib_seen.insert(rest).second)
        obj.mtllibs.push_back(rest);
    } else if (key == "usemtl") {
      std::string name(tok.Rest());
      if (obj.used_seen.insert(name).second) obj.used_materials.push_back(std::move(name));
    }
    // vn, g, o, s, l, p, curves and anything else: ignored.
  }
  Mesh mesh = obj.Build();
  if (options.load_texture && obj.any_uv && !obj.mtllibs.empty()) obj.LoadTexture(mesh);
  return mesh;
}

void WriteObj(const std::string& path, const Mesh& mesh, const WriteMeshOptions& options) {
  const bool colors = options.colors && mesh.has_colors();
  const bool normals = options.normals && mesh.has_normals();
  const bool uvs = mesh.has_uvs();
  const std::string dir = DirName(path);
  const std::string stem = StemName(path);
  std::string mtl_name;
  if (mesh.has_texture()) {
    const std::string png = stem + ".png";
    mtl_name = stem + ".mtl";
    WriteImageAtomically((std::filesystem::path(dir) / png).string(), mesh.texture);
    WriteTextFileAtomically((std::filesystem::path(dir) / mtl_name).string(),
                            "# written by facerig " FACERIG_VERSION
                            "\nnewmtl material0\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nillum 1\nmap_Kd " +
                                png + "\n");
  }
  const long long nv = mesh.V.rows(), nf = mesh.F.rows();
  std::string out;
  out.reserve(static_cast<std::size_t>(nv) * 40 + static_cast<std::size_t>(nf) * 40 + 256);
  out += "# written by facerig " FACERIG_VERSION "\n";
  if (!mtl_name.empty()) out += "mtllib " + mtl_name + "\nusemtl material0\n";
  for (long long i = 0; i < nv; ++i) {
    out += "v";
    for (int k = 0; k < 3; ++k) {
      out.push_back(' ');
      AppendNumber(out, mesh.V(i, k));
    }
    if (colors) {
      for (int k = 0; k < 3; ++k) {
        out.push_back(' ');
        AppendNumber(out, mesh.C(i, k) / 255.0);
      }
    }
    out.push_back('\n');
  }
  if (uvs) {
    for (long long i = 0; i < mesh.UV.rows(); ++i) {
      out += "vt ";
      AppendNumber(out, mesh.UV(i, 0));
      out.push_back(' ');
      AppendNumber(out, mesh.UV(i, 1));
      out.push_back('\n');
    }
  }
  if (normals) {
    for (long long i = 0; i < nv; ++i) {
      out += "vn";
      for (int k = 0; k < 3; ++k) {
        out.push_back(' ');
        AppendNumber(out, mesh.N(i, k));
      }
      out.push_back('\n');
    }
  }
  for (long long f = 0; f < nf; ++f) {
    out += "f";
    for (int k = 0; k < 3; ++k) {
      out.push_back(' ');
      AppendNumber(out, static_cast<long long>(mesh.F(f, k)) + 1);
      if (uvs || normals) {
        out.push_back('/');
        if (uvs) AppendNumber(out, static_cast<long long>(mesh.FUV(f, k)) + 1);
        if (normals) {
          out.push_back('/');
          AppendNumber(out, static_cast<long long>(mesh.F(f, k)) + 1);
        }
      }
    }
    out.push_back('\n');
  }
  WriteTextFileAtomically(path, out);
}

}  // namespace io_detail
}  // namespace facerig
