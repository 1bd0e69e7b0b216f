// glTF characters: the reader (core/gltf_io.h) and the write-back (retarget/gltf_onto.h) on a
// character assembled here with tinygltf (a head of two textured primitives skinned to a
// neck/head skeleton, one morph target and an animation of its own, two eye meshes under the
// head joint), and on the Lee Perry-Smith scan converted by the npm obj2gltf tool.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/errors.h"
#include "core/gltf_io.h"
#include "core/mesh_io.h"
#include "gltf_test_util.h"
#include "retarget/gltf_onto.h"
#include "retarget_test_util.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;
const std::string kTmp = std::string(FACERIG_TEST_TMP) + "/gltf_onto";

class ModelBuilder {
 public:
  tinygltf::Model m;
  ModelBuilder() {
    m.asset.version = "2.0";
    m.buffers.emplace_back();
  }
  int View(const void* p, size_t n) {
    auto& b = m.buffers[0].data;
    while (b.size() % 4) b.push_back(0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = b.size();
    v.byteLength = n;
    b.insert(b.end(), static_cast<const unsigned char*>(p), static_cast<const unsigned char*>(p) + n);
    m.bufferViews.push_back(v);
    return static_cast<int>(m.bufferViews.size()) - 1;
  }
  template <typename T>
  int Acc(const std::vector<T>& d, int ctype, int type, int comps, bool minmax = false) {
    tinygltf::Accessor a;
    a.bufferView = View(d.data(), d.size() * sizeof(T));
    a.componentType = ctype;
    a.type = type;
    a.count = d.size() / comps;
    if (minmax) {
      a.minValues.assign(comps, 1e30);
      a.maxValues.assign(comps, -1e30);
      for (size_t i = 0; i < d.size(); ++i) {
        a.minValues[i % comps] = std::min<double>(a.minValues[i % comps], d[i]);
        a.maxValues[i % comps] = std::max<double>(a.maxValues[i % comps], d[i]);
      }
    }
    m.accessors.push_back(a);
    return static_cast<int>(m.accessors.size()) - 1;
  }
};

struct Character {
  std::string path;
  Mesh face;            // the head as the reader should give it (mm, world)
  int prim_vertices[2] = {0, 0};
};

tinygltf::Node MakeNode(const std::string& name, std::vector<double> t) {
  tinygltf::Node n;
  n.name = name;
  n.translation = std::move(t);
  return n;
}

// Head: the synthetic face split at x = 0 into two primitives (metres, 1.6 m up), skinned to
// joint "Head"; eyes: an octahedron mesh used by two nodes under "Head".
Character BuildCharacter(const std::string& path) {
  Character c;
  c.path = path;
  const SynthFace synth = GenerateSynthFace(BuiltinIdentity(0), {}, testing::SynthOptions(2000, 0));
  ModelBuilder b;
  tinygltf::Mesh head;
  head.name = "HeadMesh";
  head.weights = {0.25};
  tinygltf::Value::Object extras;
  extras["targetNames"] = tinygltf::Value(tinygltf::Value::Array{tinygltf::Value(std::string("own_smile"))});
  head.extras = tinygltf::Value(extras);
  const Eigen::RowVector3d lo = synth.mesh.V.colwise().minCoeff(), hi = synth.mesh.V.colwise().maxCoeff();
  for (int side = 0; side < 2; ++side) {
    std::vector<bool> keep(synth.mesh.num_faces());
    for (int f = 0; f < synth.mesh.num_faces(); ++f) {
      double x = 0;
      for (int k = 0; k < 3; ++k) x += synth.mesh.V(synth.mesh.F(f, k), 0);
      keep[f] = (x < 0) == (side == 0);
    }
    const Mesh part = SubMesh(synth.mesh, keep);
    std::vector<float> pos, uv, own, weights;
    std::vector<uint8_t> joints;
    for (int v = 0; v < part.num_vertices(); ++v) {
      const Eigen::RowVector3d x = part.V.row(v);
      for (int k = 0; k < 3; ++k) pos.push_back(static_cast<float>(x(k) / 1000.0 + (k == 1 ? 1.6 : 0.0)));
      uv.push_back(static_cast<float>((x(0) - lo(0)) / (hi(0) - lo(0))));
      uv.push_back(static_cast<float>(1.0 - (x(1) - lo(1)) / (hi(1) - lo(1))));
      for (float d : {0.0f, x(1) < 0 ? 0.002f : 0.0f, 0.0f}) own.push_back(d);
      for (int k = 0; k < 4; ++k) joints.push_back(k == 0 ? 1 : 0), weights.push_back(k == 0 ? 1.0f : 0.0f);
    }
    std::vector<uint32_t> idx(part.F.data(), part.F.data() + part.F.size());
    tinygltf::Primitive p;
    p.mode = TINYGLTF_MODE_TRIANGLES;
    p.material = 0;
    p.attributes["POSITION"] = b.Acc(pos, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, 3, true);
    p.attributes["TEXCOORD_0"] = b.Acc(uv, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, 2);
    p.attributes["JOINTS_0"] = b.Acc(joints, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, 4);
    p.attributes["WEIGHTS_0"] = b.Acc(weights, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, 4);
    p.indices = b.Acc(idx, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, 1);
    p.targets.push_back({{"POSITION", b.Acc(own, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, 3, true)}});
    head.primitives.push_back(p);
    c.prim_vertices[side] = part.num_vertices();
    Mesh world = part;
    world.V.col(1).array() += 1600.0;
    const int base = c.face.num_vertices();
    c.face.V.conservativeResize(base + world.num_vertices(), 3);
    c.face.V.bottomRows(world.num_vertices()) = world.V;
    const int fb = c.face.num_faces();
    c.face.F.conservativeResize(fb + world.num_faces(), 3);
    c.face.F.bottomRows(world.num_faces()) = world.F.array() + base;
  }
  b.m.meshes.push_back(head);
  // Eyes: one octahedron (radius 12 mm), no texture.
  std::vector<float> eye = {0.012f, 0, 0, -0.012f, 0, 0, 0, 0.012f, 0, 0, -0.012f, 0, 0, 0, 0.012f, 0, 0, -0.012f};
  std::vector<uint16_t> eye_f = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  tinygltf::Mesh eyes;
  eyes.name = "Eye";
  tinygltf::Primitive ep;
  ep.mode = TINYGLTF_MODE_TRIANGLES;
  ep.attributes["POSITION"] = b.Acc(eye, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, 3, true);
  ep.indices = b.Acc(eye_f, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR, 1);
  eyes.primitives.push_back(ep);
  b.m.meshes.push_back(eyes);
  // Material with an embedded 16 x 16 PNG.
  std::vector<unsigned char> png;
  cv::imencode(".png", cv::Mat(16, 16, CV_8UC3, cv::Scalar(60, 110, 200)), png);
  tinygltf::Image image;
  image.mimeType = "image/png";
  image.bufferView = b.View(png.data(), png.size());
  b.m.images.push_back(image);
  tinygltf::Texture tex;
  tex.source = 0;
  b.m.textures.push_back(tex);
  tinygltf::Material mat;
  mat.name = "skin";
  mat.pbrMetallicRoughness.baseColorTexture.index = 0;
  b.m.materials.push_back(mat);
  // Nodes: 0 Armature > 1 Neck > 2 Head > 4 EyeL, 5 EyeR; 3 HeadMesh (skinned, scene root).
  b.m.nodes.push_back(MakeNode("Armature", {}));
  b.m.nodes.push_back(MakeNode("Neck", {0, 1.45, 0}));
  b.m.nodes.push_back(MakeNode("Head", {0, 0.15, 0}));
  b.m.nodes[0].children = {1};
  b.m.nodes[1].children = {2};
  b.m.nodes[2].children = {4, 5};
  tinygltf::Node hm;
  hm.name = "HeadMesh";
  hm.mesh = 0;
  hm.skin = 0;
  b.m.nodes.push_back(hm);
  for (double x : {0.032, -0.032}) {
    b.m.nodes.push_back(MakeNode(x > 0 ? "EyeL" : "EyeR", {x, 0.03, 0.07}));
    b.m.nodes.back().mesh = 1;
  }
  tinygltf::Skin skin;
  skin.joints = {1, 2};
  skin.skeleton = 0;
  std::vector<float> ibm;
  for (double y : {1.45, 1.6})
    for (int k = 0; k < 16; ++k) ibm.push_back(k % 5 == 0 ? 1.0f : k == 13 ? static_cast<float>(-y) : 0.0f);
  skin.inverseBindMatrices = b.Acc(ibm, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 16);
  b.m.skins.push_back(skin);
  // Its own animation: the neck nods.
  tinygltf::Animation idle;
  idle.name = "idle";
  tinygltf::AnimationSampler s;
  s.input = b.Acc(std::vector<float>{0, 1}, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, 1, true);
  s.output = b.Acc(std::vector<float>{0, 0, 0, 1, 0.0871557f, 0, 0, 0.9961947f},
                   TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, 4);
  idle.samplers.push_back(s);
  tinygltf::AnimationChannel ch;
  ch.sampler = 0;
  ch.target_node = 1;
  ch.target_path = "rotation";
  idle.channels.push_back(ch);
  s.output = b.Acc(std::vector<float>{0, 1}, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, 1);
  idle.samplers.push_back(s);  // and smiles with its own morph target
  ch.sampler = 1;
  ch.target_node = 3;
  ch.target_path = "weights";
  idle.channels.push_back(ch);
  b.m.animations.push_back(idle);
  tinygltf::Scene scene;
  scene.nodes = {0, 3};
  b.m.scenes.push_back(scene);
  b.m.defaultScene = 0;
  b.m.buffers[0].data.resize((b.m.buffers[0].data.size() + 3) / 4 * 4, 0);
  tinygltf::TinyGLTF writer;
  EXPECT_TRUE(writer.WriteGltfSceneToFile(&b.m, path, true, true, false, true));
  return c;
}

const Character& GetCharacter() {
  static const Character c = [] {
    fs::create_directories(kTmp);
    return BuildCharacter(kTmp + "/character.glb");
  }();
  return c;
}

// The JSON chunk and BIN chunk of a GLB.
std::pair<nlohmann::json, std::string> SplitGlb(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string d((std::istreambuf_iterator<char>(in)), {});
  uint32_t jl, bl;
  std::memcpy(&jl, d.data() + 12, 4);
  std::memcpy(&bl, d.data() + 20 + jl, 4);
  return {nlohmann::json::parse(d.substr(20, jl)), d.substr(28 + jl, bl)};
}

TEST(GltfRead, CharacterFaceIsTheLargestMeshJoinedInPrimitiveOrder) {
  const Character& c = GetCharacter();
  const GltfScene s = ReadGltfScene(c.path);
  EXPECT_EQ(s.face.node_name, "HeadMesh");
  EXPECT_EQ(s.face.existing_targets, 1);
  ASSERT_EQ(s.face.primitives.size(), 2u);
  EXPECT_EQ(s.face.primitives[1].first_vertex, c.prim_vertices[0]);
  ASSERT_EQ(s.mesh.num_vertices(), c.face.num_vertices());
  EXPECT_LT((s.mesh.V - c.face.V).cwiseAbs().maxCoeff(), 1e-3);  // float metres -> mm
  EXPECT_TRUE((s.mesh.F.array() == c.face.F.array()).all());
  EXPECT_TRUE(s.mesh.has_texture());
  EXPECT_EQ(s.mesh.texture.cols, 16);
  EXPECT_EQ(s.candidates.size(), 3u);
  // --mesh by node name: the left eye, placed by Head (1.6 m) and its own offset.
  ReadMeshOptions eye;
  eye.gltf_mesh = "EyeL";
  const Mesh e = ReadMesh(c.path, eye);
  ASSERT_EQ(e.num_vertices(), 6);
  EXPECT_NEAR(e.V(0, 0), 32.0 + 12.0, 1e-3);
  EXPECT_NEAR(e.V(0, 1), 1630.0, 1e-3);
  EXPECT_NEAR(e.V(0, 2), 70.0, 1e-3);
  eye.gltf_mm_per_unit = 1.0;  // --units given: the file's numbers
  EXPECT_NEAR(ReadMesh(c.path, eye).V(0, 1), 1.63, 1e-6);
}

// Frames: the lower face opens by up to 4 mm; the head turns 0, 5 and 10 degrees about y.
struct Take {
  std::vector<RowMatrixX3d> frames;
  std::vector<std::string> names;
  std::vector<MotionHeadPose> poses;
};

Take MakeTake(const Mesh& rest) {
  Take t;
  const double y0 = rest.V.col(1).mean();
  for (int k = 0; k < 3; ++k) {
    RowMatrixX3d f = rest.V;
    for (int v = 0; v < f.rows(); ++v)
      if (f(v, 1) < y0) f(v, 1) -= 2.0 * k * std::min(1.0, (y0 - f(v, 1)) / 40.0);
    t.frames.push_back(f);
    t.names.push_back("take_" + std::to_string(k));
    MotionHeadPose p;
    p.rotation = Eigen::AngleAxisd(k * 5.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
    p.translation = Eigen::Vector3d(0, 0, 3.0 * k);
    t.poses.push_back(p);
  }
  return t;
}

TEST(GltfOnto, CharacterKeepsEverythingElseAndTheFaceMoves) {
  const Character& c = GetCharacter();
  const GltfScene s = ReadGltfScene(c.path);
  const Take t = MakeTake(s.mesh);
  const std::string out = kTmp + "/character_animated.glb";
  GltfOntoOptions o;
  o.name = "retargeted";
  const GltfOntoStats st = WriteAnimationOnto(c.path, {}, out, s.mesh.V, t.frames, t.names, t.poses, o);
  EXPECT_EQ(st.new_targets, 3);
  EXPECT_EQ(st.head_node, "Head");
  const auto [j0, b0] = SplitGlb(c.path);
  const auto [j1, b1] = SplitGlb(out);
  // Every existing byte, view and accessor; every other object as it was.
  ASSERT_GE(b1.size(), b0.size());
  EXPECT_TRUE(b1.compare(0, b0.size(), b0) == 0);
  for (size_t i = 0; i < j0["bufferViews"].size(); ++i) EXPECT_EQ(j0["bufferViews"][i], j1["bufferViews"][i]);
  for (size_t i = 0; i < j0["accessors"].size(); ++i) EXPECT_EQ(j0["accessors"][i], j1["accessors"][i]);
  for (const char* key : {"materials", "textures", "images", "skins", "scenes"}) EXPECT_EQ(j0[key], j1[key]) << key;
  EXPECT_EQ(j0["meshes"][1], j1["meshes"][1]);  // the eyes
  // Its own animation: the same, but for its weights' output, now one weight per target.
  EXPECT_EQ(j0["animations"][0]["channels"], j1["animations"][0]["channels"]);
  EXPECT_EQ(j0["animations"][0]["samplers"][0], j1["animations"][0]["samplers"][0]);
  const int grown = j1["animations"][0]["samplers"][1]["output"];
  EXPECT_GE(grown, static_cast<int>(j0["accessors"].size()));
  for (int n : {0, 1, 3, 4, 5}) EXPECT_EQ(j0["nodes"][n], j1["nodes"][n]) << n;
  const nlohmann::json& head = j1["meshes"][0];
  EXPECT_EQ(head["weights"], nlohmann::json({0.25, 0.0, 0.0, 0.0}));
  EXPECT_EQ(head["extras"]["targetNames"], nlohmann::json({"own_smile", "take_0", "take_1", "take_2"}));
  for (int p = 0; p < 2; ++p) {
    ASSERT_EQ(head["primitives"][p]["targets"].size(), 4u);
    EXPECT_EQ(head["primitives"][p]["targets"][0], j0["meshes"][0]["primitives"][p]["targets"][0]);
  }
  // The face: rest + each target reproduces the frame (deltas in metres, float).
  const tinygltf::Model m = Load(out);
  double worst = 0;
  for (int k = 0; k < 3; ++k)
    for (const GltfPrimitiveRange& r : s.face.primitives) {
      const auto d = Read<float>(m, m.meshes[0].primitives[r.primitive].targets[1 + k].at("POSITION"), 3);
      for (int v = 0; v < r.num_vertices; ++v)
        for (int a = 0; a < 3; ++a)
          worst = std::max(worst, std::abs(s.mesh.V(r.first_vertex + v, a) + 1000.0 * d[3 * v + a] -
                                           t.frames[k](r.first_vertex + v, a)));
    }
  EXPECT_LT(worst, 1e-3);
  // The head turns about its joint: frame 2's rotation is 10 degrees about y.
  ASSERT_EQ(m.animations.size(), 2u);
  const tinygltf::Animation& a = m.animations[1];
  EXPECT_EQ(a.name, "retargeted");
  ASSERT_EQ(a.channels.size(), 3u);
  for (const auto& ch : a.channels)
    EXPECT_EQ(ch.target_node, ch.target_path == "weights" ? 3 : 2) << ch.target_path;
  const auto q = Read<float>(m, a.samplers[2].output, 4);
  EXPECT_NEAR(2.0 * std::asin(q[8 + 1]) * 180.0 / M_PI, 10.0, 1e-3);
  const auto w = Read<float>(m, a.samplers[0].output, 1);
  EXPECT_EQ(w, std::vector<float>({0.25f, 1, 0, 0, 0.25f, 0, 1, 0, 0.25f, 0, 0, 1}));
  EXPECT_EQ(Read<float>(m, grown, 1), std::vector<float>({0, 0, 0, 0, 1, 0, 0, 0}));
  // The Khronos validator: no errors in the input or the output.
  for (const std::string& f : {c.path, out}) {
    int rc = -1;
    std::string why;
    if (!Validate(f, &rc, &why)) GTEST_SKIP() << "glTF-Validator unavailable: " << why;
    EXPECT_EQ(rc, 0) << f;
  }
}

TEST(GltfOnto, RefusesARigFittedOnAnotherMesh) {
  const Character& c = GetCharacter();
  const GltfScene s = ReadGltfScene(c.path);
  RowMatrixX3d moved = s.mesh.V;
  moved.col(0).array() += 5.0;
  const Take t = MakeTake(s.mesh);
  EXPECT_THROW(WriteAnimationOnto(c.path, {}, kTmp + "/refused.glb", moved, t.frames, t.names, {}),
               InvalidInput);
  EXPECT_THROW(WriteAnimationOnto(c.path, {}, kTmp + "/refused.gltf", s.mesh.V, t.frames, t.names, {}),
               InvalidInput);  // a .glb character comes back as .glb
  EXPECT_FALSE(fs::exists(kTmp + "/refused.glb"));
}

// The Lee Perry-Smith scan as npm obj2gltf writes it: read textured, as the OBJ reads (its
// numbers are decimetres), and animated back.
TEST(GltfRead, LeePerrySmithFromObj2gltf) {
  const std::string obj = std::string(FACERIG_SHARED_DATA) + "/lee-perry-smith/leeperry_j3d.obj";
  const std::string tool = std::string(FACERIG_VIEWER_NODE_MODULES) + "/obj2gltf/bin/obj2gltf.js";
  if (!fs::exists(obj)) GTEST_SKIP() << "no " << obj;
  if (!fs::exists(tool)) GTEST_SKIP() << "obj2gltf not installed (scripts/install-deps)";
  fs::create_directories(kTmp);
  const std::string glb = kTmp + "/lee.glb";
  const std::string cmd = "node '" + tool + "' -i '" + obj + "' -o '" + glb + "' > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  ReadMeshOptions dm;
  dm.gltf_mm_per_unit = 100.0;
  ReadMeshOptions obj_dm;
  obj_dm.scale = 100.0;
  const GltfScene s = ReadGltfScene(glb, dm);
  const Mesh ref = ReadMesh(obj, obj_dm);
  ASSERT_EQ(s.mesh.num_vertices(), ref.num_vertices());
  EXPECT_EQ(s.mesh.num_faces(), ref.num_faces());
  // obj2gltf orders vertices its own way: compare the box and the centroid.
  EXPECT_LT((s.mesh.V.colwise().minCoeff() - ref.V.colwise().minCoeff()).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT((s.mesh.V.colwise().maxCoeff() - ref.V.colwise().maxCoeff()).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT((s.mesh.V.colwise().mean() - ref.V.colwise().mean()).cwiseAbs().maxCoeff(), 1e-3);
  ASSERT_TRUE(s.mesh.has_texture());
  EXPECT_EQ(s.mesh.texture.cols, ref.texture.cols);
  const Take t = MakeTake(s.mesh);
  const std::string out = kTmp + "/lee_animated.glb";
  WriteAnimationOnto(glb, dm, out, s.mesh.V, t.frames, t.names, t.poses);
  int rc = -1;
  std::string why;
  if (!Validate(out, &rc, &why)) GTEST_SKIP() << "glTF-Validator unavailable: " << why;
  EXPECT_EQ(rc, 0);
}

}  // namespace
}  // namespace facerig
