// glTF characters: the reader (core/gltf_io.h) and the write-back (retarget/gltf_onto.h) on a
// character assembled here with tinygltf (a head of two textured primitives skinned to a
// neck/head skeleton, one morph target and an animation of its own, two eye meshes under the
// head joint), and on the Lee Perry-Smith scan converted by the npm obj2gltf tool.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <array>
#include <set>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/errors.h"
#include "core/gltf_io.h"
#include "core/mesh_io.h"
#include "gltf_character.h"
#include "gltf_test_util.h"
#include "landmarks/gltf_face.h"
#include "retarget/gltf_onto.h"
#include "retarget_test_util.h"
#include "rig/fit_rig.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;
const std::string kTmp = std::string(FACERIG_TEST_TMP) + "/gltf_onto";

const Character& GetCharacter() {
  static const Character c = [] {
    fs::create_directories(kTmp);
    return BuildCharacter(kTmp + "/character.glb");
  }();
  return c;
}

std::string Slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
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
  ReadMeshOptions unwelded;
  unwelded.gltf_weld = false;
  const GltfScene j = ReadGltfScene(c.path, unwelded);
  EXPECT_EQ(j.face.node_name, "HeadMesh");
  EXPECT_EQ(j.face.existing_targets, 1);
  ASSERT_EQ(j.face.primitives.size(), 2u);
  EXPECT_EQ(j.face.primitives[1].first_vertex, c.prim_vertices[0]);
  ASSERT_EQ(j.mesh.num_vertices(), c.face.num_vertices());
  EXPECT_LT((j.mesh.V - c.face.V).cwiseAbs().maxCoeff(), 1e-3);  // float metres -> mm
  EXPECT_TRUE((j.mesh.F.array() == c.face.F.array()).all());
  // Welded (the default): the two halves are one surface again, the seam's copies merged.
  const GltfScene s = ReadGltfScene(c.path);
  EXPECT_EQ(s.face.joined_vertices, c.face.num_vertices());
  EXPECT_EQ(s.mesh.num_vertices(), c.whole_vertices);
  ASSERT_EQ(s.face.vertex_of.size(), static_cast<size_t>(c.face.num_vertices()));
  for (int u = 0; u < c.face.num_vertices(); ++u)
    ASSERT_LT((s.mesh.V.row(s.face.VertexRow(u)) - c.face.V.row(u)).cwiseAbs().maxCoeff(), 1e-3) << u;
  for (int f = 0; f < c.face.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) ASSERT_EQ(s.mesh.F(f, k), s.face.VertexRow(c.face.F(f, k)));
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

// A rig with non-negative weights (`barycentric`, so a skin plays it exactly) on `count` FPS features.
Rig NonNegativeRig(const Mesh& mesh, int count) {
  SampleFeaturesOptions so;
  so.count = count;
  FitOptions fo;
  fo.method = "barycentric";
  return FitRig(mesh, SampleFeatures(mesh, {}, {}, {}, so), nullptr, fo);
}

// Each frame's displacement of the rig's features from its rest mesh.
std::vector<RowMatrixX3d> FeatureDisplacements(const Rig& rig, const std::vector<RowMatrixX3d>& frames) {
  std::vector<RowMatrixX3d> out;
  const RowMatrixX3d rest = rig.FeatureRestPositions();
  for (const auto& f : frames) {
    RowMatrixX3d d(rig.num_features(), 3);
    for (int k = 0; k < rig.num_features(); ++k) d.row(k) = f.row(rig.feature_vertices[k]) - rest.row(k);
    out.push_back(d);
  }
  return out;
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
          worst = std::max(worst, std::abs(s.mesh.V(s.face.VertexRow(r.first_vertex + v), a) +
                                           1000.0 * d[3 * v + a] -
                                           t.frames[k](s.face.VertexRow(r.first_vertex + v), a)));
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


// The face among a character's meshes: a torso with more vertices than the head is the
// largest mesh, the detected face is on the head.
TEST(GltfRead, FaceIsTheMeshThatHoldsTheDetectedFace) {
  fs::create_directories(kTmp);
  const std::string path = kTmp + "/character_torso.glb";
  BuildCharacter(path, 2000, true);
  EXPECT_EQ(ReadGltfScene(path).face.node_name, "Body");  // no picker: the largest
  const GltfFacePick pick = PickGltfFace(path, {});
  EXPECT_TRUE(pick.detected);
  EXPECT_EQ(pick.node_name, "HeadMesh");
  EXPECT_EQ(pick.instances, 4);
  EXPECT_NEAR(pick.nose_tip_mm.y(), 1600.0, 40.0);
  ReadMeshOptions ro;
  ro.gltf_face_picker = &PickGltfFaceNode;
  EXPECT_EQ(ReadGltfScene(path, ro).face.node_name, "HeadMesh");
  ro.gltf_mesh = "Torso";  // a name wins over the picker
  EXPECT_EQ(ReadGltfScene(path, ro).face.node_name, "Body");
}

// Linear blend skinning of the face mesh at key `k` of animation `anim` (metres, world): node
// transforms from the scene roots with the animation's translation/rotation keys applied.
std::vector<Eigen::Vector3d> SkinnedFace(const tinygltf::Model& m, int face_node, int anim, int k) {
  std::vector<Eigen::Matrix4d> local(m.nodes.size());
  for (size_t n = 0; n < m.nodes.size(); ++n) {
    Eigen::Affine3d T = Eigen::Affine3d::Identity();
    const auto& nd = m.nodes[n];
    if (nd.translation.size() == 3) T.translate(Eigen::Vector3d(nd.translation.data()));
    if (nd.rotation.size() == 4) T.rotate(Eigen::Quaterniond(nd.rotation[3], nd.rotation[0], nd.rotation[1], nd.rotation[2]));
    local[n] = T.matrix();
  }
  for (const auto& ch : m.animations[anim].channels) {
    const auto& smp = m.animations[anim].samplers[ch.sampler];
    Eigen::Affine3d T = Eigen::Affine3d::Identity();
    const auto& nd = m.nodes[ch.target_node];
    Eigen::Vector3d t = nd.translation.size() == 3 ? Eigen::Vector3d(nd.translation.data()) : Eigen::Vector3d::Zero();
    Eigen::Quaterniond q = nd.rotation.size() == 4 ? Eigen::Quaterniond(nd.rotation[3], nd.rotation[0], nd.rotation[1], nd.rotation[2])
                                                   : Eigen::Quaterniond::Identity();
    if (ch.target_path == "translation") {
      const auto v = Read<float>(m, smp.output, 3);
      t = Eigen::Vector3d(v[3 * k], v[3 * k + 1], v[3 * k + 2]);
    } else if (ch.target_path == "rotation") {
      const auto v = Read<float>(m, smp.output, 4);
      q = Eigen::Quaterniond(v[4 * k + 3], v[4 * k], v[4 * k + 1], v[4 * k + 2]);
    } else {
      continue;
    }
    T.translate(t);
    T.rotate(q.normalized());
    local[ch.target_node] = T.matrix();
  }
  std::vector<Eigen::Matrix4d> world(m.nodes.size(), Eigen::Matrix4d::Identity());
  std::function<void(int, const Eigen::Matrix4d&)> walk = [&](int n, const Eigen::Matrix4d& parent) {
    world[n] = parent * local[n];
    for (int c : m.nodes[n].children) walk(c, world[n]);
  };
  for (int r : m.scenes[0].nodes) walk(r, Eigen::Matrix4d::Identity());
  const tinygltf::Skin& skin = m.skins[m.nodes[face_node].skin];
  const auto ibm = Read<float>(m, skin.inverseBindMatrices, 16);
  std::vector<Eigen::Vector3d> out;
  for (const auto& prim : m.meshes[m.nodes[face_node].mesh].primitives) {
    const auto pos = Read<float>(m, prim.attributes.at("POSITION"), 3);
    const auto j0 = Read<uint16_t>(m, prim.attributes.at("JOINTS_0"), 4), j1 = Read<uint16_t>(m, prim.attributes.at("JOINTS_1"), 4);
    const auto w0 = Read<float>(m, prim.attributes.at("WEIGHTS_0"), 4), w1 = Read<float>(m, prim.attributes.at("WEIGHTS_1"), 4);
    for (size_t v = 0; v < pos.size() / 3; ++v) {
      Eigen::Vector4d x = Eigen::Vector4d::Zero();
      const Eigen::Vector4d p(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2], 1.0);
      for (int i = 0; i < 8; ++i) {
        const int slot = i < 4 ? j0[4 * v + i] : j1[4 * v + i - 4];
        const double w = i < 4 ? w0[4 * v + i] : w1[4 * v + i - 4];
        Eigen::Matrix4d B;
        for (int e = 0; e < 16; ++e) B(e % 4, e / 4) = ibm[16 * slot + e];
        x += w * world[skin.joints[slot]] * B * p;
      }
      out.push_back(x.head<3>());
    }
  }
  return out;
}

// --as skin: the features become joints under the head joint; skinning the written file gives
// eq. (6) of a non-negative rig at every frame, and everything else is kept.
TEST(GltfOnto, SkinModeAddsFeatureJointsUnderTheHead) {
  const Character& c = GetCharacter();
  const GltfScene s = ReadGltfScene(c.path);
  const Rig rig = NonNegativeRig(s.mesh, 30);
  const Take t = MakeTake(s.mesh);
  const std::vector<RowMatrixX3d> disp = FeatureDisplacements(rig, t.frames);
  const std::string out = kTmp + "/character_skinned.glb";
  GltfOntoOptions o;
  o.name = "retargeted";
  GltfOntoStats st = WriteSkinOnto(c.path, {}, out, rig, disp, t.names, {}, o);
  EXPECT_EQ(st.host_node, "Head");
  EXPECT_EQ(st.joints_added, rig.num_features());
  EXPECT_EQ(st.negative_weights, 0);
  const auto [j0, b0] = SplitGlb(c.path);
  const auto [j1, b1] = SplitGlb(out);
  EXPECT_TRUE(b1.compare(0, b0.size(), b0) == 0);
  for (size_t i = 0; i < j0["accessors"].size(); ++i) EXPECT_EQ(j0["accessors"][i], j1["accessors"][i]);
  for (const char* key : {"materials", "textures", "images", "scenes"}) EXPECT_EQ(j0[key], j1[key]) << key;
  EXPECT_EQ(j0["skins"][0], j1["skins"][0]);  // the old skin stays; the face gets a new one
  EXPECT_EQ(j0["animations"][0], j1["animations"][0]);  // its own animation, untouched
  ASSERT_EQ(j1["skins"].size(), 2u);
  EXPECT_EQ(j1["nodes"][3]["skin"], 1);
  EXPECT_EQ(j1["skins"][1]["joints"].size(), 2u + rig.num_features());
  EXPECT_EQ(j1["nodes"][2]["children"].size(), 2u + rig.num_features());  // eyes + features
  EXPECT_EQ(j0["meshes"][0]["primitives"][0]["targets"], j1["meshes"][0]["primitives"][0]["targets"]);
  const tinygltf::Model m = Load(out);
  ASSERT_EQ(m.animations.size(), 2u);
  EXPECT_EQ(m.animations[1].channels.size(), static_cast<size_t>(rig.num_features()));
  double worst = 0;
  for (int k = 0; k < 3; ++k) {
    const std::vector<Eigen::Vector3d> x = SkinnedFace(m, 3, 1, k);
    const RowMatrixX3d want = rig.Apply(disp[k]);
    ASSERT_EQ(static_cast<int>(x.size()), s.face.joined_vertices);  // per primitive vertex
    for (int u = 0; u < s.face.joined_vertices; ++u)
      worst = std::max(worst, (1000.0 * x[u] - want.row(s.face.VertexRow(u)).transpose()).norm());
  }
  EXPECT_LT(worst, 1e-2);  // mm; float metres
  // With the head pose: on the head joint, as in morph mode; an unskinned face gets a host.
  st = WriteSkinOnto(c.path, {}, out, rig, disp, t.names, t.poses, o);
  EXPECT_EQ(st.head_node, "Head");
  for (const std::string& f : {out}) {
    int rc = -1;
    std::string why;
    if (!Validate(f, &rc, &why)) GTEST_SKIP() << "glTF-Validator unavailable: " << why;
    EXPECT_EQ(rc, 0) << f;
  }
}


// Blender (where installed) imports the write-back as a user would and plays it: the face moves
// as the frames say, in morph and in skin mode; the eyes keep their place on the head (still
// without a head pose, 64 mm apart while the head turns with one).
nlohmann::json BlenderPlay(const std::string& glb, const std::string& animation) {
  const std::string out = glb + ".blender.json", log = glb + ".blender.log";
  const std::string cmd = "timeout 300 blender -b --factory-startup --python-exit-code 1 --python '" +
                          std::string(FACERIG_BLENDER_CHECK_PY) + "' -- '" + glb + "' HeadMesh " + animation +
                          " '" + out + "' > '" + log + "' 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd << "\n" << Slurp(log);
  std::ifstream in(out);
  return nlohmann::json::parse(in, nullptr, false);
}

TEST(GltfOnto, BlenderPlaysTheWriteBack) {
  if (std::system("command -v blender > /dev/null 2>&1") != 0) GTEST_SKIP() << "Blender is not installed";
  const Character& c = GetCharacter();
  const GltfScene s = ReadGltfScene(c.path);
  const Take t = MakeTake(s.mesh);
  const Rig rig = NonNegativeRig(s.mesh, 30);
  const std::vector<RowMatrixX3d> disp = FeatureDisplacements(rig, t.frames);
  std::vector<RowMatrixX3d> frames;
  for (const RowMatrixX3d& d : disp) frames.push_back(rig.Apply(d));
  GltfOntoOptions o;
  o.name = "retargeted";
  const std::string morphs = kTmp + "/blender_morphs.glb", skin = kTmp + "/blender_skin.glb",
                    turning = kTmp + "/blender_turning.glb";
  WriteAnimationOnto(c.path, {}, morphs, s.mesh.V, frames, t.names, {}, o);
  WriteSkinOnto(c.path, {}, skin, rig, disp, t.names, {}, o);
  WriteSkinOnto(c.path, {}, turning, rig, disp, t.names, t.poses, o);
  for (const std::string& glb : {morphs, skin}) {
    const nlohmann::json b = BlenderPlay(glb, "retargeted");
    ASSERT_TRUE(b.is_object() && b["frames"].size() == 3u) << glb << ": " << b.dump();
    for (int k = 0; k < 3; ++k) {
      const double want = (frames[k] - frames[0]).rowwise().norm().maxCoeff() / 1000.0;
      const double got = b["frames"][k]["face_max_m"].get<double>();
      std::printf("Blender %s frame %d: face moves %.3f mm (eq. 6: %.3f mm)\n", fs::path(glb).filename().c_str(), k,
                  1000 * got, 1000 * want);
      EXPECT_NEAR(got, want, 0.01 * want + 2e-6) << glb << " frame " << k;
      for (const char* eye : {"EyeL", "EyeR"})
        for (int a = 0; a < 3; ++a)
          EXPECT_NEAR(b["frames"][k]["others"][eye][a].get<double>(), b["frames"][0]["others"][eye][a].get<double>(), 1e-6);
    }
  }
  const nlohmann::json b = BlenderPlay(turning, "retargeted");
  ASSERT_TRUE(b.is_object() && b["frames"].size() == 3u) << b.dump();
  for (int k = 0; k < 3; ++k) {
    const auto& e = b["frames"][k]["others"];
    double gap = 0;
    for (int a = 0; a < 3; ++a) gap += std::pow(e["EyeL"][a].get<double>() - e["EyeR"][a].get<double>(), 2);
    EXPECT_NEAR(std::sqrt(gap), 0.064, 1e-5) << "frame " << k;
  }
  EXPECT_GT(std::abs(b["frames"][2]["others"]["EyeL"][0].get<double>() - b["frames"][0]["others"]["EyeL"][0].get<double>()), 0.005)
      << "the eyes did not turn with the head";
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
  ASSERT_EQ(s.face.joined_vertices, ref.num_vertices());
  EXPECT_EQ(s.mesh.num_faces(), ref.num_faces());
  // Welded where obj2gltf split a vertex between UV islands; the scan's own coincident
  // vertices (its lips and eyelids, same UV) stay apart.
  std::set<std::array<float, 3>> distinct;
  for (int v = 0; v < ref.num_vertices(); ++v)
    distinct.insert({static_cast<float>(ref.V(v, 0) / 100.0), static_cast<float>(ref.V(v, 1) / 100.0),
                     static_cast<float>(ref.V(v, 2) / 100.0)});
  std::printf("Lee Perry-Smith via obj2gltf: %d joined vertices, %d welded, %zu distinct positions\n",
              s.face.joined_vertices, s.mesh.num_vertices(), distinct.size());
  EXPECT_GT(s.mesh.num_vertices(), static_cast<int>(distinct.size()));
  EXPECT_LE(s.mesh.num_vertices(), s.face.joined_vertices);
  // obj2gltf orders vertices its own way: compare the box and the centroid.
  EXPECT_LT((s.mesh.V.colwise().minCoeff() - ref.V.colwise().minCoeff()).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT((s.mesh.V.colwise().maxCoeff() - ref.V.colwise().maxCoeff()).cwiseAbs().maxCoeff(), 1e-3);
  RowMatrixX3d joined(s.face.joined_vertices, 3);
  for (int u = 0; u < s.face.joined_vertices; ++u) joined.row(u) = s.mesh.V.row(s.face.VertexRow(u));
  EXPECT_LT((joined.colwise().mean() - ref.V.colwise().mean()).cwiseAbs().maxCoeff(), 1e-3);
  ASSERT_TRUE(s.mesh.has_texture());
  EXPECT_EQ(s.mesh.texture.cols, ref.texture.cols);
  const Take t = MakeTake(s.mesh);
  const std::string out = kTmp + "/lee_animated.glb";
  WriteAnimationOnto(glb, dm, out, s.mesh.V, t.frames, t.names, t.poses);
  // As a skin: the unskinned scan gets a skin whose joints hang from a new node under its own;
  // skinning the file gives eq. (6) of a non-negative rig.
  const Rig rig = NonNegativeRig(s.mesh, 40);
  const std::vector<RowMatrixX3d> disp = FeatureDisplacements(rig, t.frames);
  const std::string skinned = kTmp + "/lee_skinned.glb";
  const GltfOntoStats st = WriteSkinOnto(glb, dm, skinned, rig, disp, t.names, {}, {});
  EXPECT_EQ(st.host_node, "facerig_face");
  EXPECT_EQ(st.joints_added, 1 + rig.num_features());
  const tinygltf::Model m = Load(skinned);
  double worst = 0;
  for (int k = 0; k < 3; ++k) {
    const std::vector<Eigen::Vector3d> x = SkinnedFace(m, s.face.node, static_cast<int>(m.animations.size()) - 1, k);
    const RowMatrixX3d want = rig.Apply(disp[k]);
    ASSERT_EQ(static_cast<int>(x.size()), s.face.joined_vertices);
    for (int u = 0; u < s.face.joined_vertices; ++u)
      worst = std::max(worst, (100.0 * x[u] - want.row(s.face.VertexRow(u)).transpose()).norm());
  }
  EXPECT_LT(worst, 1e-2);  // mm
  for (const std::string& f : {out, skinned}) {
    int rc = -1;
    std::string why;
    if (!Validate(f, &rc, &why)) GTEST_SKIP() << "glTF-Validator unavailable: " << why;
    EXPECT_EQ(rc, 0) << f;
  }
}

}  // namespace
}  // namespace facerig
