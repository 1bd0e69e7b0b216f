// Tests of the mesh readers/writers (core/mesh_io.h) and atomic file output (core/atomic_file.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <opencv2/core.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/mesh.h"
#include "core/mesh_io.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;

// A fresh folder per test under the build tree.
std::string TestDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(FACERIG_TEST_TMP) / "mesh_io" / info->name();
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

std::string Join(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).string();
}

void WriteRaw(const std::string& path, const std::string& bytes) {
  // Remove first: truncating a just-written file makes some file systems flush it (slow).
  std::error_code ec;
  fs::remove(path, ec);
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<long>(bytes.size()));
}

std::string ReadRaw(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Unit cube, 8 vertices, 12 triangles (outward), per-vertex colours, per-corner UVs with
// seams (one UV per face corner: 36 UVs), and a small texture.
Mesh MakeCube(bool colors = true, bool uvs = true) {
  Mesh m;
  m.V.resize(8, 3);
  for (int i = 0; i < 8; ++i) {
    m.V(i, 0) = (i & 1) ? 10.25 : -10.5;
    m.V(i, 1) = (i & 2) ? 7.125 : -3.0;
    m.V(i, 2) = (i & 4) ? 1.0 / 3.0 : -2.75;
  }
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  m.F.resize(12, 3);
  for (int q = 0; q < 6; ++q) {
    m.F.row(2 * q) << quads[q][0], quads[q][1], quads[q][2];
    m.F.row(2 * q + 1) << quads[q][0], quads[q][2], quads[q][3];
  }
  if (colors) {
    m.C.resize(8, 3);
    for (int i = 0; i < 8; ++i) m.C.row(i) << 30 * i, 255 - 20 * i, (i * 77) % 256;
  }
  if (uvs) {
    m.UV.resize(36, 2);
    m.FUV.resize(12, 3);
    for (int f = 0; f < 12; ++f) {
      for (int k = 0; k < 3; ++k) {
        m.UV.row(3 * f + k) << (f + 0.25 * k) / 16.0, (k + 0.5) / 4.0;
        m.FUV(f, k) = 3 * f + k;
      }
    }
  }
  return m;
}

cv::Mat MakeTexture() {
  cv::Mat tex(16, 24, CV_8UC3);
  for (int y = 0; y < tex.rows; ++y) {
    for (int x = 0; x < tex.cols; ++x) {
      tex.at<cv::Vec3b>(y, x) = cv::Vec3b(10 * x, 15 * y, (x * y) % 256);
    }
  }
  return tex;
}

void ExpectSameGeometry(const Mesh& a, const Mesh& b, double tol) {
  ASSERT_EQ(a.V.rows(), b.V.rows());
  ASSERT_EQ(a.F.rows(), b.F.rows());
  EXPECT_LE((a.V - b.V).cwiseAbs().maxCoeff(), tol);
  EXPECT_TRUE(a.F == b.F);
}

// Expects `fn` to throw `E` whose message names `path` (and `also`, if given).
template <typename E>
void ExpectThrowNaming(const std::function<void()>& fn, const std::string& path,
                       const std::string& also = "") {
  try {
    fn();
    ADD_FAILURE() << "expected an exception for " << path;
  } catch (const E& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << "message does not name the file: " << msg;
    if (!also.empty()) {
      EXPECT_NE(msg.find(also), std::string::npos) << "message lacks '" << also << "': " << msg;
    }
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type for " << path << ": " << e.what();
  }
}

// Writes `text` to dir/name and expects ReadMesh to throw InvalidInput naming it.
void ExpectMalformed(const std::string& dir, const std::string& name, const std::string& text,
                     const std::string& also = "") {
  const std::string path = Join(dir, name);
  WriteRaw(path, text);
  SCOPED_TRACE(name);
  ExpectThrowNaming<InvalidInput>([&] { ReadMesh(path); }, path, also);
}

// Little helper to build binary PLY bodies with either endianness.
struct Bytes {
  bool big = false;
  std::string s;
  template <typename T>
  Bytes& put(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (big) std::reverse(b, b + sizeof(T));
    s.append(b, sizeof(T));
    return *this;
  }
};

// ---------------------------------------------------------------------------------------

TEST(MeshIo, DefaultsAreValid) {
  EXPECT_TRUE(ReadMeshOptions{}.Check());
  EXPECT_TRUE(WriteMeshOptions{}.Check());
  ReadMeshOptions bad;
  bad.scale = 0.0;
  EXPECT_FALSE(bad.Check());
  bad.scale = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(bad.Check());
  bad = {};
  bad.max_bytes = 0;
  EXPECT_FALSE(bad.Check());
}

TEST(MeshIo, FormatFromPath) {
  EXPECT_EQ(FormatFromPath("a/b.PLY"), MeshFormat::kPly);
  EXPECT_EQ(FormatFromPath("x.obj"), MeshFormat::kObj);
  EXPECT_EQ(FormatFromPath("x.Stl"), MeshFormat::kStl);
  EXPECT_EQ(FormatFromPath("x.off"), MeshFormat::kOff);
  EXPECT_EQ(FormatFromPath("x.xyz"), MeshFormat::kAuto);
  EXPECT_EQ(FormatFromPath("noext"), MeshFormat::kAuto);
}

TEST(MeshIo, PlyBinaryRoundTripWithColourAndUv) {
  const std::string dir = TestDir();
  const Mesh cube = MakeCube();
  const std::string path = Join(dir, "cube.ply");
  WriteMesh(path, cube);
  EXPECT_EQ(ReadRaw(path).find("binary_little_endian"), 11u);
  const Mesh back = ReadMesh(path);
  ExpectSameGeometry(cube, back, 1e-6);
  ASSERT_TRUE(back.has_colors());
  EXPECT_TRUE(back.C == cube.C);
  ASSERT_TRUE(back.has_uvs());
  for (int f = 0; f < 12; ++f) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR((back.UV.row(back.FUV(f, k)) - cube.UV.row(cube.FUV(f, k))).norm(), 0, 1e-6);
    }
  }
  EXPECT_FALSE(back.has_normals());
}

TEST(MeshIo, PlyAsciiRoundTripWithColourAndNormals) {
  const std::string dir = TestDir();
  Mesh cube = MakeCube(true, false);
  UpdateNormals(cube);
  const std::string path = Join(dir, "cube_ascii.ply");
  WriteMeshOptions opt;
  opt.binary = false;
  opt.normals = true;
  WriteMesh(path, cube, opt);
  EXPECT_NE(ReadRaw(path).find("format ascii 1.0"), std::string::npos);
  const Mesh back = ReadMesh(path);
  ExpectSameGeometry(cube, back, 1e-6);
  EXPECT_TRUE(back.C == cube.C);
  ASSERT_TRUE(back.has_normals());
  EXPECT_LE((back.N - cube.N).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_FALSE(back.has_uvs());
}

TEST(MeshIo, PlyWithoutColourOptionDropsColour) {
  const std::string dir = TestDir();
  WriteMeshOptions opt;
  opt.colors = false;
  WriteMesh(Join(dir, "c.ply"), MakeCube(), opt);
  EXPECT_FALSE(ReadMesh(Join(dir, "c.ply")).has_colors());
}

// The same mesh in big and little endian with unusual property types, an unknown element
// with a list before the faces, alpha, and extra face properties.
std::string OddPly(bool big) {
  std::string h = std::string("ply\nformat ") +
                  (big ? "binary_big_endian" : "binary_little_endian") +
                  " 1.0\ncomment odd types\n"
                  "element vertex 5\nproperty double x\nproperty float32 y\nproperty int16 z\n"
                  "property uchar red\nproperty uint8 green\nproperty uchar blue\n"
                  "property uchar alpha\nproperty int confidence\n"
                  "element material 2\nproperty list ushort float weights\nproperty char tag\n"
                  "element face 2\nproperty uint8 flags\nproperty list uint int16 vertex_index\n"
                  "property double quality\n"
                  "end_header\n";
  Bytes b;
  b.big = big;
  const double xs[5] = {0.5, 10.25, 10.25, 0.5, -3.0};
  const float ys[5] = {0.f, 0.f, 7.5f, 7.5f, 3.0f};
  const std::int16_t zs[5] = {1, 2, -3, 4, -300};
  for (int i = 0; i < 5; ++i) {
    b.put(xs[i]).put(ys[i]).put(zs[i]);
    b.put<std::uint8_t>(10 * i).put<std::uint8_t>(200 + i).put<std::uint8_t>(255 - i);
    b.put<std::uint8_t>(128).put<std::int32_t>(-7 * i);
  }
  b.put<std::uint16_t>(3).put(1.f).put(2.f).put(3.f).put<std::int8_t>(-1);
  b.put<std::uint16_t>(0).put<std::int8_t>(5);
  b.put<std::uint8_t>(9).put<std::uint32_t>(4);  // quad 0 1 2 3
  for (std::int16_t v : {0, 1, 2, 3}) b.put(v);
  b.put(0.5);
  b.put<std::uint8_t>(9).put<std::uint32_t>(3);  // triangle 3 2 4
  for (std::int16_t v : {3, 2, 4}) b.put(v);
  b.put(0.25);
  return h + b.s;
}

TEST(MeshIo, PlyBinaryBothEndiansOddTypesAndSkippedElements) {
  const std::string dir = TestDir();
  WriteRaw(Join(dir, "le.ply"), OddPly(false));
  WriteRaw(Join(dir, "be.ply"), OddPly(true));
  const Mesh le = ReadMesh(Join(dir, "le.ply"));
  const Mesh be = ReadMesh(Join(dir, "be.ply"));
  for (const Mesh* m : {&le, &be}) {
    ASSERT_EQ(m->num_vertices(), 5);
    ASSERT_EQ(m->num_faces(), 3);  // quad -> 2 triangles + 1
    EXPECT_DOUBLE_EQ(m->V(1, 0), 10.25);
    EXPECT_DOUBLE_EQ(m->V(2, 1), 7.5);
    EXPECT_DOUBLE_EQ(m->V(4, 2), -300.0);
    ASSERT_TRUE(m->has_colors());
    EXPECT_EQ(m->C(3, 0), 30);
    EXPECT_EQ(m->C(3, 1), 203);
    EXPECT_EQ(m->C(3, 2), 252);
    EXPECT_EQ(m->F.row(0), Eigen::RowVector3i(0, 1, 2));
    EXPECT_EQ(m->F.row(1), Eigen::RowVector3i(0, 2, 3));
    EXPECT_EQ(m->F.row(2), Eigen::RowVector3i(3, 2, 4));
  }
  EXPECT_TRUE(le.V == be.V);
}

TEST(MeshIo, PlyAsciiNgonsFloatColoursAndUnknownElements) {
  const std::string dir = TestDir();
  const std::string text =
      "ply\r\nformat ascii 1.0\r\ncomment crlf header\r\n"
      "element vertex 6\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\n"
      "property float red\r\nproperty float green\r\nproperty float blue\r\n"
      "element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\n"
      "element face 2\r\nproperty list uchar uint vertex_indices\r\n"
      "property list uchar float texcoord\r\nend_header\r\n"
      "0 0 0 1 0 0\n1 0 0 0 1 0\n1 1 0 0 0 1\n0 1 0 0.5 0.5 0.5\n"
      "-1 0.5 0 0 0 0\n2 2 2 1e-3 0.999 2.5\n"
      "0 1\n"
      "5 0 1 2 3 4 10 0 0 1 0 1 1 0 1 0.5 0.5\n"
      "3 1 5 2 0\n";
  WriteRaw(Join(dir, "ngon.ply"), text);
  const Mesh m = ReadMesh(Join(dir, "ngon.ply"));
  ASSERT_EQ(m.num_vertices(), 6);
  ASSERT_EQ(m.num_faces(), 4);  // pentagon -> 3, triangle -> 1
  EXPECT_EQ(m.F.row(2), Eigen::RowVector3i(0, 3, 4));
  EXPECT_EQ(m.F.row(3), Eigen::RowVector3i(1, 5, 2));
  ASSERT_TRUE(m.has_colors());
  EXPECT_EQ(m.C(0, 0), 255);
  EXPECT_EQ(m.C(3, 1), 128);
  EXPECT_EQ(m.C(5, 2), 255);  // clamped
  ASSERT_TRUE(m.has_uvs());
  // Fan corner (0, 3, 4) of the pentagon gets texcoords of its corners 0, 3 and 4.
  EXPECT_DOUBLE_EQ(m.UV(m.FUV(2, 1), 0), 0.0);
  EXPECT_DOUBLE_EQ(m.UV(m.FUV(2, 1), 1), 1.0);
  EXPECT_DOUBLE_EQ(m.UV(m.FUV(2, 2), 0), 0.5);
  // The face without texcoords points at the shared (0, 0) UV.
  EXPECT_DOUBLE_EQ(m.UV.row(m.FUV(3, 0)).norm(), 0.0);
}

TEST(MeshIo, PlyFacesBeforeVerticesAndPerVertexUv) {
  const std::string dir = TestDir();
  WriteRaw(Join(dir, "order.ply"),
           "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
           "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
           "property float s\nproperty float t\nend_header\n3 2 1 0\n"
           "0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n");
  const Mesh m = ReadMesh(Join(dir, "order.ply"));
  ASSERT_EQ(m.num_faces(), 1);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(2, 1, 0));
  ASSERT_TRUE(m.has_uvs());
  EXPECT_DOUBLE_EQ(m.UV(m.FUV(0, 0), 1), 1.0);
  WriteRaw(Join(dir, "order_bad.ply"),
           "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
           "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
           "end_header\n3 3 1 0\n0 0 0\n1 0 0\n0 1 0\n");
  ExpectThrowNaming<InvalidInput>([&] { ReadMesh(Join(dir, "order_bad.ply")); },
                                  Join(dir, "order_bad.ply"), "vertex 3");
}

TEST(MeshIo, ScaleOptionMultipliesPositions) {
  const std::string dir = TestDir();
  const Mesh cube = MakeCube(false, false);
  WriteMesh(Join(dir, "c.off"), cube);
  ReadMeshOptions opt;
  opt.scale = 10.0;
  const Mesh big = ReadMesh(Join(dir, "c.off"), opt);
  EXPECT_LE((big.V - 10.0 * cube.V).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(MeshIo, ObjRoundTripWithUvAndTexture) {
  const std::string dir = TestDir();
  Mesh cube = MakeCube();
  cube.texture = MakeTexture();
  const std::string path = Join(dir, "tex cube.obj");  // a space in the name
  WriteMesh(path, cube);
  EXPECT_TRUE(fs::exists(Join(dir, "tex cube.mtl")));
  EXPECT_TRUE(fs::exists(Join(dir, "tex cube.png")));
  const Mesh back = ReadMesh(path);
  ExpectSameGeometry(cube, back, 0.0);  // shortest round-trip decimal: exact
  EXPECT_TRUE(back.C == cube.C);
  ASSERT_TRUE(back.has_uvs());
  EXPECT_TRUE(back.FUV == cube.FUV);
  EXPECT_EQ((back.UV - cube.UV).cwiseAbs().maxCoeff(), 0.0);
  ASSERT_TRUE(back.has_texture());
  EXPECT_EQ(back.texture.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(back.texture, cube.texture, cv::NORM_INF), 0.0);
  EXPECT_EQ(fs::path(back.texture_path).filename().string(), "tex cube.png");
  EXPECT_TRUE(fs::path(back.texture_path).is_absolute());

  ReadMeshOptions no_tex;
  no_tex.load_texture = false;
  const Mesh plain = ReadMesh(path, no_tex);
  EXPECT_TRUE(plain.texture.empty());
  EXPECT_TRUE(plain.has_uvs());
}

TEST(MeshIo, ObjCubeWithSeamsKeepsEightVertices) {
  const std::string dir = TestDir();
  // A classic unwrapped cube: 8 positions, 14 texture coordinates, 6 quads.
  std::string obj = "# cube\nmtllib none.mtl\no Cube\n";
  for (int i = 0; i < 8; ++i) {
    obj += "v " + std::to_string(i & 1) + " " + std::to_string((i >> 1) & 1) + " " +
           std::to_string((i >> 2) & 1) + "\n";
  }
  for (int i = 0; i < 14; ++i) {
    obj += "vt " + std::to_string(i / 14.0) + " " + std::to_string((i % 3) / 2.0) + "\n";
  }
  obj +=
      "g cube\ns off\nusemtl mat\n"
      "f 1/1 3/2 4/3 2/4\nf 5/5 6/6 8/7 7/8\nf 1/9 2/10 6/11 5/12\n"
      "f 3/13 7/14 8/1 4/2\nf 1/3 5/4 7/5 3/6\nf 2/7 4/8 8/9 6/10\nl 1 2\n";
  WriteRaw(Join(dir, "cube.obj"), obj);
  const Mesh m = ReadMesh(Join(dir, "cube.obj"));
  EXPECT_EQ(m.num_vertices(), 8);
  EXPECT_EQ(m.num_faces(), 12);
  EXPECT_EQ(m.UV.rows(), 14);
  ASSERT_TRUE(m.has_uvs());
  EXPECT_EQ(m.FUV.maxCoeff(), 13);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 3, 1));
  EXPECT_EQ(m.FUV.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_DOUBLE_EQ(m.V(5, 0), 1.0);
  EXPECT_DOUBLE_EQ(m.V(5, 2), 1.0);
  EXPECT_TRUE(m.texture.empty());  // the MTL does not exist: mesh kept, no texture
  EXPECT_TRUE(m.texture_path.empty());
}

TEST(MeshIo, ObjCornerFormsNegativeIndicesNgonsAndColours) {
  const std::string dir = TestDir();
  const std::string obj =
      "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 0.5 0.5 0.5\n"
      "vn 0 0 1\nvt 0 0\nvt 1 0\nvt 1 1\n"
      "f 1//1 2//1 3//1\n"
      "f -4/-3/1 -2/-1/1 -1/-1/1\n"
      "v 0.5 2 0 1 1 1\n"
      "f 1 2 3 5 4   # pentagon with a comment\n";
  WriteRaw(Join(dir, "forms.obj"), obj);
  const Mesh m = ReadMesh(Join(dir, "forms.obj"));
  ASSERT_EQ(m.num_vertices(), 5);
  ASSERT_EQ(m.num_faces(), 5);
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.F.row(4), Eigen::RowVector3i(0, 4, 3));
  ASSERT_TRUE(m.has_colors());
  EXPECT_EQ(m.C(1, 1), 255);
  EXPECT_EQ(m.C(3, 2), 128);
  ASSERT_TRUE(m.has_uvs());
  EXPECT_EQ(m.FUV.row(1), Eigen::RowVector3i(0, 2, 2));
  EXPECT_EQ(m.UV.rows(), 4);  // 3 vt + the (0, 0) shared by faces without vt
  EXPECT_EQ(m.FUV(0, 0), 3);
}

TEST(MeshIo, ObjColoursOnlyWhenEveryVertexHasThem) {
  const std::string dir = TestDir();
  WriteRaw(Join(dir, "partial.obj"), "v 0 0 0 1 0 0\nv 1 0 0\nv 0 1 0 0 0 1\nf 1 2 3\n");
  const Mesh m = ReadMesh(Join(dir, "partial.obj"));
  EXPECT_EQ(m.num_vertices(), 3);
  EXPECT_FALSE(m.has_colors());
}

TEST(MeshIo, StlBinaryRoundTripMergesCorners) {
  const std::string dir = TestDir();
  const Mesh cube = MakeCube(false, false);
  const std::string path = Join(dir, "cube.stl");
  WriteMesh(path, cube);
  EXPECT_EQ(fs::file_size(path), 84u + 50u * 12u);
  const Mesh m = ReadMesh(path);
  ASSERT_EQ(m.num_vertices(), 8);
  ASSERT_EQ(m.num_faces(), 12);
  // Same triangles up to the vertex renumbering (first appearance) and float precision.
  for (int f = 0; f < 12; ++f) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_LE((m.V.row(m.F(f, k)) - cube.V.row(cube.F(f, k))).norm(), 1e-5);
    }
  }
}

TEST(MeshIo, StlAsciiAndBinaryStartingWithSolid) {
  const std::string dir = TestDir();
  WriteRaw(Join(dir, "two.stl"),
           "solid two\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n"
           "   vertex 1 1 0\n  endloop\n endfacet\n facet normal 0 0 1\n  outer loop\n"
           "   vertex 0 0 0\n   vertex 1 1 0\n   vertex -0 1 0\n  endloop\n endfacet\n"
           "endsolid two\n");
  const Mesh m = ReadMesh(Join(dir, "two.stl"));
  EXPECT_EQ(m.num_vertices(), 4);
  EXPECT_EQ(m.num_faces(), 2);
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 2, 3));

  // Binary whose 80-byte header starts with "solid" (as some exporters write).
  std::string bin(84 + 50, '\0');
  std::memcpy(&bin[0], "solid exported", 14);
  const std::uint32_t n = 1;
  std::memcpy(&bin[80], &n, 4);
  const float tri[9] = {0, 0, 0, 2, 0, 0, 0, 3, 0};
  std::memcpy(&bin[84 + 12], tri, sizeof(tri));
  WriteRaw(Join(dir, "solid_bin.stl"), bin);
  const Mesh b = ReadMesh(Join(dir, "solid_bin.stl"));
  EXPECT_EQ(b.num_vertices(), 3);
  EXPECT_DOUBLE_EQ(b.V(2, 1), 3.0);
}

TEST(MeshIo, OffRoundTripAndColourOff) {
  const std::string dir = TestDir();
  const Mesh cube = MakeCube(true, false);
  WriteMesh(Join(dir, "cube.off"), cube);
  EXPECT_EQ(ReadRaw(Join(dir, "cube.off")).substr(0, 5), "COFF\n");
  const Mesh back = ReadMesh(Join(dir, "cube.off"));
  ExpectSameGeometry(cube, back, 0.0);
  EXPECT_TRUE(back.C == cube.C);

  WriteRaw(Join(dir, "quad.off"),
           "# comment\nCOFF 5 2 0\n0 0 0 1.0 0 0 1\n1 0 0 0 1.0 0 1\n1 1 0 0 0 1.0 1\n"
           "0 1 0 0.5 0.5 0.5 1\n2 2 0 1 1 1 1\n4 0 1 2 3\n3 1 4 2 255 0 0\n");
  const Mesh q = ReadMesh(Join(dir, "quad.off"));
  EXPECT_EQ(q.num_vertices(), 5);
  EXPECT_EQ(q.num_faces(), 3);
  EXPECT_EQ(q.C(3, 0), 128);
  EXPECT_EQ(q.C(1, 1), 255);
}

// --- malformed input -------------------------------------------------------------------

const char* kPlyHead =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";

TEST(MeshIo, MalformedPlyThrowsNamingFileAndLine) {
  const std::string dir = TestDir();
  const std::string head = kPlyHead;  // data starts on line 10
  ExpectMalformed(dir, "index_five.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n", ":13");
  ExpectMalformed(dir, "no_magic.ply", "plx\nformat ascii 1.0\nend_header\n", ":1");
  ExpectMalformed(dir, "no_end_header.ply",
                  "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n");
  ExpectMalformed(dir, "bad_type.ply",
                  "ply\nformat ascii 1.0\nelement vertex 1\nproperty float80 x\nend_header\n",
                  ":4");
  ExpectMalformed(dir, "bad_format.ply", "ply\nformat utf8 1.0\nend_header\n", ":2");
  ExpectMalformed(dir, "no_format.ply", "ply\nelement vertex 0\nend_header\n");
  ExpectMalformed(dir, "garbage_header.ply", "ply\nformat ascii 1.0\nhello world\nend_header\n",
                  ":3");
  ExpectMalformed(dir, "truncated.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n");
  ExpectMalformed(dir, "count_mismatch.ply", head + "0 0 0\n1 0 0\n");
  ExpectMalformed(dir, "count_too_small.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n",
                  ":14");
  ExpectMalformed(dir, "nan.ply", head + "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", ":11");
  ExpectMalformed(dir, "inf.ply", head + "0 0 0\n1 0 0\n0 1 -inf\n3 0 1 2\n", ":12");
  ExpectMalformed(dir, "not_number.ply", head + "0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n", ":11");
  ExpectMalformed(dir, "index_range.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", ":13");
  ExpectMalformed(dir, "index_negative.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", ":13");
  ExpectMalformed(dir, "index_fraction.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n");
  ExpectMalformed(dir, "two_corners.ply", head + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n", ":13");
  ExpectMalformed(dir, "zero_vertices.ply",
                  "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                  "property float z\nend_header\n",
                  "no vertices");
  ExpectMalformed(dir, "no_vertex.ply", "ply\nformat ascii 1.0\nend_header\n");
  ExpectMalformed(dir, "no_xyz.ply",
                  "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n");
  ExpectMalformed(dir, "huge_count.ply",
                  "ply\nformat binary_little_endian 1.0\nelement vertex 999999999999\n"
                  "property float x\nproperty float y\nproperty float z\nend_header\nabc",
                  ":3");
  ExpectMalformed(dir, "negative_count.ply",
                  "ply\nformat ascii 1.0\nelement vertex -3\nproperty float x\nend_header\n");
}

TEST(MeshIo, MalformedPlyBinaryThrowsWithByteOffset) {
  const std::string dir = TestDir();
  const std::string head =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  Bytes ok;
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) ok.put(v);
  Bytes face = ok;
  face.put<std::uint8_t>(3).put<std::int32_t>(0).put<std::int32_t>(1).put<std::int32_t>(2);
  WriteRaw(Join(dir, "ok.ply"), head + face.s);
  EXPECT_EQ(ReadMesh(Join(dir, "ok.ply")).num_faces(), 1);

  // Truncated at every length: always InvalidInput, never a crash.
  const std::string full = head + face.s;
  for (std::size_t n = head.size(); n < full.size(); ++n) {
    const std::string path = Join(dir, "cut.ply");
    WriteRaw(path, full.substr(0, n));
    SCOPED_TRACE(n);
    ExpectThrowNaming<InvalidInput>([&] { ReadMesh(path); }, path);
  }
  Bytes extra = face;
  extra.put<std::int32_t>(77);
  ExpectMalformed(dir, "extra.ply", head + extra.s,
                  "at byte " + std::to_string(head.size() + face.s.size()));
  WriteRaw(Join(dir, "newline_after.ply"), head + face.s + "\n");
  EXPECT_EQ(ReadMesh(Join(dir, "newline_after.ply")).num_faces(), 1);
  Bytes neg = ok;
  neg.put<std::uint8_t>(3).put<std::int32_t>(0).put<std::int32_t>(-1).put<std::int32_t>(2);
  ExpectMalformed(dir, "neg.ply", head + neg.s, "at byte " + std::to_string(head.size() + 41));
  Bytes big_list = ok;
  big_list.put<std::uint8_t>(200).put<std::int32_t>(0);
  ExpectMalformed(dir, "big_list.ply", head + big_list.s, "impossible length");
  Bytes nan = ok;
  std::memcpy(&nan.s[16], "\x00\x00\xc0\x7f", 4);  // y of vertex 1 = NaN
  nan.put<std::uint8_t>(3).put<std::int32_t>(0).put<std::int32_t>(1).put<std::int32_t>(2);
  ExpectMalformed(dir, "nan_bin.ply", head + nan.s, "non-finite");
}

TEST(MeshIo, MalformedObjThrowsNamingFileAndLine) {
  const std::string dir = TestDir();
  const std::string v = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  ExpectMalformed(dir, "range.obj", v + "f 1 2 4\n", ":4");
  ExpectMalformed(dir, "zero.obj", v + "f 0 1 2\n", ":4");
  ExpectMalformed(dir, "negative.obj", v + "f -1 -2 -4\n", ":4");
  ExpectMalformed(dir, "vt_range.obj", v + "vt 0 0\nf 1/1 2/2 3/1\n", ":5");
  ExpectMalformed(dir, "mixed_corners.obj", v + "vt 0 0\nf 1/1 2 3/1\n", ":5");
  ExpectMalformed(dir, "two.obj", v + "f 1 2\n", ":4");
  ExpectMalformed(dir, "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", ":2");
  ExpectMalformed(dir, "inf.obj", "v 0 0 0\nv 1 0 0\nv 0 1 inf\nf 1 2 3\n", ":3");
  ExpectMalformed(dir, "short_v.obj", "v 0 0\n", ":1");
  ExpectMalformed(dir, "bad_number.obj", "v 0 0 abc\n", ":1");
  ExpectMalformed(dir, "bad_corner.obj", v + "f 1 2 x\n", ":4");
  ExpectMalformed(dir, "empty.obj", "", "no vertices");
  ExpectMalformed(dir, "only_comments.obj", "# nothing\n\ng group\n", "no vertices");
}

TEST(MeshIo, MalformedStlAndOffThrow) {
  const std::string dir = TestDir();
  ExpectMalformed(dir, "short.stl", std::string(50, '\0'), "84-byte header");
  std::string bin(84 + 50 * 2, '\0');
  const std::uint32_t n = 3;  // declares 3 triangles, holds 2
  std::memcpy(&bin[80], &n, 4);
  ExpectMalformed(dir, "count.stl", bin, "declares 3 triangles");
  std::string nan(84 + 50, '\0');
  const std::uint32_t one = 1;
  std::memcpy(&nan[80], &one, 4);
  const float bad = std::numeric_limits<float>::infinity();
  std::memcpy(&nan[84 + 12 + 4], &bad, 4);
  ExpectMalformed(dir, "inf.stl", nan, "non-finite");
  std::string zero(84, '\0');
  ExpectMalformed(dir, "zero.stl", zero, "no triangles");
  ExpectMalformed(dir, "ascii_trunc.stl",
                  "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n");
  ExpectMalformed(dir, "ascii_word.stl", "solid t\nfacet normal 0 0 1\nbanana\nendsolid\n", ":3");
  ExpectMalformed(dir, "ascii_nan.stl",
                  "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 nan\nvertex 1 0 0\n"
                  "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n",
                  ":4");

  ExpectMalformed(dir, "header.off", "OFX\n3 1 0\n", ":1");
  ExpectMalformed(dir, "empty.off", "");
  ExpectMalformed(dir, "nocounts.off", "OFF\n");
  ExpectMalformed(dir, "huge.off", "OFF\n99999999 1 0\n0 0 0\n", ":2");
  ExpectMalformed(dir, "trunc.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n", "ends after 2 of 3");
  ExpectMalformed(dir, "range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", ":6");
  ExpectMalformed(dir, "negative.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", ":6");
  ExpectMalformed(dir, "two.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", ":6");
  ExpectMalformed(dir, "nan.off", "OFF\n3 1 0\n0 0 0\n1 NaN 0\n0 1 0\n3 0 1 2\n", ":4");
  ExpectMalformed(dir, "zero.off", "OFF\n0 0 0\n", "no vertices");
  ExpectMalformed(dir, "face_short.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n", ":6");
}

TEST(MeshIo, UnknownFormatMissingFileFolderAndSizeLimit) {
  const std::string dir = TestDir();
  const std::string xyz = Join(dir, "points.xyz");
  WriteRaw(xyz, "0 0 0\n");
  ExpectThrowNaming<InvalidInput>([&] { ReadMesh(xyz); }, xyz, ".ply, .obj, .stl, .off");
  ExpectThrowNaming<InvalidInput>([&] { WriteMesh(Join(dir, "out.xyz"), MakeCube()); },
                                  Join(dir, "out.xyz"), "supported formats");
  EXPECT_FALSE(fs::exists(Join(dir, "out.xyz")));
  const std::string missing = Join(dir, "missing.ply");
  ExpectThrowNaming<IoError>([&] { ReadMesh(missing); }, missing);
  const std::string folder = Join(dir, "folder.obj");
  fs::create_directories(folder);
  ExpectThrowNaming<IoError>([&] { ReadMesh(folder); }, folder);

  WriteMesh(Join(dir, "cube.ply"), MakeCube());
  ReadMeshOptions small;
  small.max_bytes = 100;
  const std::string size = std::to_string(fs::file_size(Join(dir, "cube.ply")));
  ExpectThrowNaming<InvalidInput>([&] { ReadMesh(Join(dir, "cube.ply"), small); },
                                  Join(dir, "cube.ply"),
                                  "file is " + size + " bytes, over the limit");
  // Explicit format overrides the extension.
  const std::string odd = Join(dir, "cube.data");
  fs::copy_file(Join(dir, "cube.ply"), odd);
  EXPECT_EQ(ReadMesh(odd, {}, MeshFormat::kPly).num_vertices(), 8);
}

// Random corruptions of valid files of every format: each read either succeeds with a
// valid mesh or throws a facerig::Error; nothing else (no crash, no other exception).
TEST(MeshIo, CorruptedFilesNeverCrash) {
  const std::string dir = TestDir();
  Mesh cube = MakeCube();
  std::vector<std::string> seeds;
  WriteMeshOptions ascii;
  ascii.binary = false;
  WriteMesh(Join(dir, "s.ply"), cube);
  WriteMesh(Join(dir, "s_ascii.ply"), cube, ascii);
  WriteMesh(Join(dir, "s.obj"), cube);
  WriteMesh(Join(dir, "s.stl"), cube);
  WriteMesh(Join(dir, "s.off"), cube);
  std::mt19937 rng(12345);
  int ok = 0, errors = 0;
  for (const char* name : {"s.ply", "s_ascii.ply", "s.obj", "s.stl", "s.off"}) {
    const std::string original = ReadRaw(Join(dir, name));
    const std::string ext = fs::path(name).extension().string();
    for (int trial = 0; trial < 300; ++trial) {
      std::string bytes = original;
      const int edits = 1 + static_cast<int>(rng() % 8);
      for (int e = 0; e < edits; ++e) {
        const std::size_t at = rng() % bytes.size();
        switch (rng() % 4) {
          case 0:
            bytes[at] = static_cast<char>(rng());
            break;
          case 1:
            bytes.erase(at, 1 + rng() % 16);
            break;
          case 2:
            bytes.insert(at, 1, "0123456789 -.\n/e#"[rng() % 17]);
            break;
          default:
            bytes.resize(at);
            break;
        }
        if (bytes.empty()) break;
      }
      const std::string path = Join(dir, "fuzz" + ext);
      WriteRaw(path, bytes);
      try {
        const Mesh m = ReadMesh(path);
        EXPECT_GT(m.num_vertices(), 0);
        EXPECT_LT(m.F.size() ? m.F.maxCoeff() : 0, m.num_vertices());
        ++ok;
      } catch (const Error&) {
        ++errors;
      }
    }
  }
  EXPECT_GT(errors, 100);  // most corruptions are detected
  EXPECT_EQ(ok + errors, 1500);
}

// --- atomic output -----------------------------------------------------------------------

TEST(AtomicFile, WriteIntoMissingFolderThrowsAndLeavesNothing) {
  const std::string dir = TestDir();
  const std::string path = Join(dir, "no/such/folder/cube.ply");
  ExpectThrowNaming<IoError>([&] { WriteMesh(path, MakeCube()); }, path);
  EXPECT_FALSE(fs::exists(Join(dir, "no")));
  ExpectThrowNaming<IoError>([&] { WriteTextFileAtomically(path, "x"); }, path);
}

TEST(AtomicFile, FailedWriteLeavesNoFileAndKeepsOldContent) {
  const std::string dir = TestDir();
  const std::string path = Join(dir, "a.txt");
  WriteTextFileAtomically(path, "old");
  EXPECT_THROW(WriteFileAtomically(path,
                                   [](std::ostream& out) {
                                     out << "partial";
                                     throw InvalidInput("stop");
                                   }),
               InvalidInput);
  EXPECT_EQ(ReadFileToString(path), "old");
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1);  // no temporary left behind
  WriteTextFileAtomically(path, "new");
  EXPECT_EQ(ReadFileToString(path), "new");
  ExpectThrowNaming<IoError>([&] { WriteTextFileAtomically(dir, "x"); }, dir);
}

TEST(AtomicFile, ReadFileAndImagesAndFolders) {
  const std::string dir = TestDir();
  const std::string nested = Join(dir, "a/b/c");
  MakeDirectories(nested);
  EXPECT_TRUE(fs::is_directory(nested));
  WriteTextFileAtomically(Join(nested, "f.txt"), std::string("a\0b", 3));
  EXPECT_EQ(ReadFileToString(Join(nested, "f.txt")).size(), 3u);
  ExpectThrowNaming<InvalidInput>([&] { ReadFileToString(Join(nested, "f.txt"), 2); },
                                  Join(nested, "f.txt"), "over the limit");
  ExpectThrowNaming<IoError>([&] { ReadFileToString(Join(dir, "none")); }, Join(dir, "none"));
  WriteRaw(Join(dir, "file"), "x");
  EXPECT_THROW(MakeDirectories(Join(dir, "file")), IoError);
  WriteImageAtomically(Join(dir, "t.png"), MakeTexture());
  EXPECT_GT(fs::file_size(Join(dir, "t.png")), 50u);
  EXPECT_THROW(WriteImageAtomically(Join(dir, "e.png"), cv::Mat()), InvalidInput);
  EXPECT_THROW(WriteImageAtomically(Join(dir, "t.nope"), MakeTexture()), InvalidInput);
  EXPECT_FALSE(fs::exists(Join(dir, "t.nope")));
}

// --- real data -------------------------------------------------------------------------

std::string SharedData(const std::string& rel) {
  return (fs::path(FACERIG_SHARED_DATA) / rel).string();
}

// Independent count of an OBJ: v lines, vt lines and fan triangles of f lines.
void CountObj(const std::string& path, long* v, long* vt, long* tris) {
  std::ifstream in(path);
  std::string line;
  *v = *vt = *tris = 0;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    if (key == "v") ++*v;
    if (key == "vt") ++*vt;
    if (key == "f") {
      int n = 0;
      std::string c;
      while (ss >> c) ++n;
      *tris += n - 2;
    }
  }
}

TEST(MeshIoRealData, IctFaceKitNeutral) {
  const std::string path = SharedData("ict-facekit/generic_neutral_mesh.obj");
  if (!fs::exists(path)) GTEST_SKIP() << "ICT-FaceKit data absent: " << path;
  long v, vt, tris;
  CountObj(path, &v, &vt, &tris);
  const Mesh m = ReadMesh(path);
  EXPECT_EQ(m.num_vertices(), 26719);
  EXPECT_EQ(v, 26719);
  EXPECT_EQ(m.num_faces(), tris);
  EXPECT_GT(m.num_faces(), 26384);  // quads were split
  EXPECT_EQ(m.UV.rows(), vt);
  EXPECT_TRUE(m.has_uvs());
  // Vertex order kept: the first v line of the file.
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line) && line.rfind("v ", 0) != 0) {
  }
  std::istringstream ss(line.substr(2));
  double x, y, z;
  ss >> x >> y >> z;
  EXPECT_DOUBLE_EQ(m.V(0, 0), x);
  EXPECT_DOUBLE_EQ(m.V(0, 1), y);
  EXPECT_DOUBLE_EQ(m.V(0, 2), z);
  // cm -> mm with the scale option.
  ReadMeshOptions mm;
  mm.scale = 10.0;
  EXPECT_NEAR(ReadMesh(path, mm).V(0, 0), 10.0 * x, 1e-9);
}

TEST(MeshIoRealData, MediapipeCanonicalFace) {
  const std::string path = SharedData("mediapipe-canonical/canonical_face_model.obj");
  if (!fs::exists(path)) GTEST_SKIP() << "MediaPipe canonical face absent: " << path;
  const Mesh m = ReadMesh(path);
  EXPECT_EQ(m.num_vertices(), 468);
  EXPECT_EQ(m.num_faces(), 898);
  EXPECT_TRUE(m.has_uvs());
  EXPECT_EQ(m.UV.rows(), 468);
  EXPECT_TRUE(m.has_texture());  // map_Kd canonical_face_model_uv_visualization.png
}

TEST(MeshIoRealData, LeePerrySmithWithTexture) {
  const std::string path = SharedData("lee-perry-smith/leeperry_j3d.obj");
  if (!fs::exists(path)) GTEST_SKIP() << "Lee Perry-Smith scan absent: " << path;
  const Mesh m = ReadMesh(path);
  EXPECT_EQ(m.num_vertices(), 6670);
  EXPECT_EQ(m.num_faces(), 11302);
  ASSERT_TRUE(m.has_texture());
  EXPECT_EQ(m.texture.cols, 512);
  EXPECT_EQ(m.texture.rows, 512);
  EXPECT_EQ(fs::path(m.texture_path).filename().string(), "map_col.png");
  // Round trip through every writer keeps count and order.
  const std::string dir = TestDir();
  for (const char* name : {"lps.ply", "lps.obj", "lps.off"}) {
    WriteMesh(Join(dir, name), m);
    const Mesh back = ReadMesh(Join(dir, name));
    SCOPED_TRACE(name);
    ExpectSameGeometry(m, back, 1e-5);
  }
  EXPECT_TRUE(ReadMesh(Join(dir, "lps.obj")).has_texture());
  EXPECT_TRUE(ReadMesh(Join(dir, "lps.ply")).has_texture());
}

}  // namespace
}  // namespace facerig
