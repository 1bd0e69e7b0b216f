#include <gtest/gtest.h>

// The implementation and its configuration macros come from facerig::retarget.
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "core/mesh_io.h"
#include "retarget/export_gltf.h"
#include "retarget/head_motion.h"
#include "gltf_test_util.h"
#include "retarget_test_util.h"
#include "rig/fit_rig.h"
#include "rig/weight_matrix.h"

namespace facerig {
namespace {

const std::string kTmp = std::string(FACERIG_TEST_TMP) + "/retarget_export";

// A hand-made rig: inverse-distance weights to the nearest features, 6 influences for most
// vertices and 10 for every 7th (which the skin must truncate to 8).
struct TestRig {
  Rig rig;
  std::vector<RowMatrixX3d> disp;
  std::vector<std::string> names;
  int expected_truncated = 0;
};

const TestRig& GetTestRig() {
  static const TestRig t = [] {
    TestRig t;
    const SynthFace face =
        GenerateSynthFace(BuiltinIdentity(0), {}, testing::SynthOptions(2000, 64));
    const Features f = testing::SynthFeatures(face, 30);
    Rig& r = t.rig;
    r.method = "test-idw";
    r.rest = face.mesh;
    r.rest_sha256 = MeshChecksum(r.rest);
    for (const Feature& x : f.items) {
      r.feature_ids.push_back(x.id);
      r.feature_vertices.push_back(x.vertex);
    }
    std::vector<WeightTriplet> tri;
    std::vector<bool> is_feature(r.rest.num_vertices(), false);
    for (int v : r.feature_vertices) is_feature[v] = true;
    for (int v = 0; v < r.rest.num_vertices(); ++v) {
      std::vector<std::pair<double, int>> d;
      for (int k = 0; k < f.size(); ++k)
        d.emplace_back((r.rest.V.row(v) - r.rest.V.row(r.feature_vertices[k])).norm(), k);
      const int n = v % 7 == 0 ? 10 : 6;
      std::partial_sort(d.begin(), d.begin() + n, d.end());
      for (int i = 0; i < n; ++i) tri.emplace_back(v, d[i].second, 1.0 / (d[i].first + 1.0));
      if (v % 7 == 0 && !is_feature[v]) ++t.expected_truncated;
    }
    r.weights = PinFeatures(
        PruneAndNormalize(WeightsFromTriplets(r.rest.num_vertices(), f.size(), tri), 0.0),
        r.feature_vertices);
    for (int fr = 0; fr < 4; ++fr) {
      RowMatrixX3d d(f.size(), 3);
      for (int k = 0; k < f.size(); ++k)
        d.row(k) << std::sin(0.3 * k + fr), 0.5 * std::cos(0.2 * k * fr), fr == 0 ? 0.0 : 0.25 * fr;
      if (fr == 0) d.setZero();  // a neutral frame: an all-zero morph target
      t.disp.push_back(d);
      t.names.push_back("frame_" + std::to_string(fr));
    }
    return t;
  }();
  return t;
}

TEST(ExportGltf, SkinGlbParsesBackAndReproducesEquation6) {
  const TestRig& t = GetTestRig();
  std::filesystem::create_directories(kTmp);
  const std::string path = kTmp + "/skin.glb";
  const GltfExportStats st = ExportAnimationGltf(path, t.rig, t.disp, t.names);
  EXPECT_EQ(st.joints, t.rig.num_features() + 1);
  EXPECT_EQ(st.truncated_vertices, t.expected_truncated);
  EXPECT_GT(t.expected_truncated, 100);
  EXPECT_EQ(st.frames, 4);
  const tinygltf::Model m = Load(path);
  ASSERT_EQ(m.meshes.size(), 1u);
  const tinygltf::Primitive& p = m.meshes[0].primitives.at(0);
  const int nv = t.rig.num_vertices();
  EXPECT_EQ(m.accessors[p.attributes.at("POSITION")].count, static_cast<size_t>(nv));
  EXPECT_EQ(m.accessors[p.indices].count, static_cast<size_t>(3 * t.rig.rest.num_faces()));
  ASSERT_TRUE(p.attributes.count("JOINTS_1") && p.attributes.count("WEIGHTS_1"));
  EXPECT_TRUE(p.attributes.count("TEXCOORD_0") && p.attributes.count("COLOR_0"));
  EXPECT_EQ(m.images.size(), 1u);
  ASSERT_EQ(m.skins.size(), 1u);
  const tinygltf::Skin& skin = m.skins[0];
  EXPECT_EQ(skin.joints.size(), static_cast<size_t>(t.rig.num_features() + 1));
  EXPECT_EQ(m.accessors[skin.inverseBindMatrices].count, skin.joints.size());
  ASSERT_EQ(m.animations.size(), 1u);
  EXPECT_EQ(m.animations[0].channels.size(), static_cast<size_t>(t.rig.num_features()));
  for (const auto& s : m.animations[0].samplers) {
    EXPECT_EQ(m.accessors[s.input].count, 4u);
    EXPECT_EQ(m.accessors[s.output].count, 4u);
  }
  // Linear blend skinning from the file's data at frame 2 vs eq. (6) on untruncated vertices.
  const auto pos = Read<float>(m, p.attributes.at("POSITION"), 3);
  const auto j0 = Read<uint16_t>(m, p.attributes.at("JOINTS_0"), 4);
  const auto j1 = Read<uint16_t>(m, p.attributes.at("JOINTS_1"), 4);
  const auto w0 = Read<float>(m, p.attributes.at("WEIGHTS_0"), 4);
  const auto w1 = Read<float>(m, p.attributes.at("WEIGHTS_1"), 4);
  const auto ibm = Read<float>(m, skin.inverseBindMatrices, 16);
  const int frame = 2;
  std::vector<Eigen::Vector3d> joint_t(skin.joints.size(), Eigen::Vector3d::Zero());
  for (const auto& ch : m.animations[0].channels) {
    const auto out = Read<float>(m, m.animations[0].samplers[ch.sampler].output, 3);
    const int j = static_cast<int>(
        std::find(skin.joints.begin(), skin.joints.end(), ch.target_node) - skin.joints.begin());
    joint_t[j] = Eigen::Vector3d(out[3 * frame], out[3 * frame + 1], out[3 * frame + 2]);
  }
  const RowMatrixX3d truth = t.rig.Apply(t.disp[frame]);
  double worst = 0;
  int checked = 0;
  for (int v = 0; v < nv; ++v) {
    if (v % 7 == 0) continue;
    Eigen::Vector3d x(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2]), y = Eigen::Vector3d::Zero();
    double wsum = 0;
    for (int i = 0; i < 8; ++i) {
      const int j = i < 4 ? j0[4 * v + i] : j1[4 * v + i - 4];
      const double w = i < 4 ? w0[4 * v + i] : w1[4 * v + i - 4];
      const Eigen::Vector3d bind(ibm[16 * j + 12], ibm[16 * j + 13], ibm[16 * j + 14]);
      y += w * (x + joint_t[j] + bind);
      wsum += w;
    }
    EXPECT_NEAR(wsum, 1.0, 1e-6);
    worst = std::max(worst, (y / 0.001 - truth.row(v).transpose()).norm());
    ++checked;
  }
  EXPECT_GT(checked, nv / 2);
  EXPECT_LT(worst, 1e-3);  // mm, float precision
}

TEST(ExportGltf, MorphGltfWithSparseTargetsAndWeightsAnimation) {
  const TestRig& t = GetTestRig();
  std::filesystem::create_directories(kTmp);
  const std::string path = kTmp + "/morphs.gltf";
  GltfExportOptions o;
  o.mode = GltfAnimation::kMorphs;
  const GltfExportStats st = ExportAnimationGltf(path, t.rig, t.disp, t.names, o);
  EXPECT_EQ(st.morph_targets, 4);
  const tinygltf::Model m = Load(path);
  ASSERT_EQ(m.meshes.size(), 1u);
  const auto& p = m.meshes[0].primitives[0];
  ASSERT_EQ(p.targets.size(), 4u);
  EXPECT_EQ(m.skins.size(), 0u);
  ASSERT_EQ(m.animations.size(), 1u);
  ASSERT_EQ(m.animations[0].samplers.size(), 1u);
  EXPECT_EQ(m.accessors[m.animations[0].samplers[0].input].count, 4u);
  EXPECT_EQ(m.accessors[m.animations[0].samplers[0].output].count, 16u);
  EXPECT_EQ(m.animations[0].channels[0].target_path, "weights");
  const int a3 = p.targets[3].at("POSITION");
  EXPECT_TRUE(m.accessors[a3].sparse.isSparse);
  EXPECT_EQ(m.accessors[p.targets[0].at("POSITION")].sparse.count, 1);  // neutral frame
  const auto d3 = Read<float>(m, a3, 3);
  const RowMatrixX3d truth = t.rig.Apply(t.disp[3]) - t.rig.rest.V;
  double worst = 0;
  for (int v = 0; v < t.rig.num_vertices(); ++v)
    for (int c = 0; c < 3; ++c)
      worst = std::max(worst, std::abs(d3[3 * v + c] / 0.001 - truth(v, c)));
  EXPECT_LT(worst, 1e-3);
  ASSERT_TRUE(m.meshes[0].extras.Has("targetNames"));
  EXPECT_EQ(m.meshes[0].extras.Get("targetNames").Get(2).Get<std::string>(), "frame_2");
}

// A tracked motion's head pose: relative to frame 0, carried about each mesh's own pivot
// (retarget/head_motion.h), played by the skin's root joint and, in morph mode, the mesh node.
TEST(ExportGltf, HeadMotionMovesTheRootJointOrTheMeshNode) {
  const TestRig& t = GetTestRig();
  std::vector<MotionHeadPose> poses;
  for (int f = 0; f < 4; ++f) {
    MotionHeadPose p;
    p.rotation = Eigen::AngleAxisd(0.05 * f + 0.1, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
    p.translation = Eigen::Vector3d(3.0 * f, -2.0 * f + 40, 600 + f);
    poses.push_back(p);
  }
  const Eigen::Vector3d a(1, 2, 3), b = BoundingBoxCentre(t.rig.rest.V);
  const std::vector<MotionHeadPose> motion = TransferHeadMotion(poses, a, b);
  ASSERT_EQ(motion.size(), 4u);
  EXPECT_LT((motion[0].rotation - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT(motion[0].translation.norm(), 1e-9);
  for (int f = 0; f < 4; ++f) {  // the pivots move alike; the rotation is the actor's relative one
    const Eigen::Vector3d actor_step = poses[0].rotation.transpose() *
                                       (poses[f].rotation * a + poses[f].translation - poses[0].rotation * a -
                                        poses[0].translation);
    EXPECT_LT((motion[f].rotation * b + motion[f].translation - b - actor_step).norm(), 1e-9);
    EXPECT_LT((motion[f].rotation - poses[0].rotation.transpose() * poses[f].rotation).norm(), 1e-12);
  }
  std::filesystem::create_directories(kTmp);
  const std::string path = kTmp + "/skin_head.glb";
  ExportAnimationGltf(path, t.rig, t.disp, t.names, {}, motion);
  const tinygltf::Model m = Load(path);
  const tinygltf::Skin& skin = m.skins.at(0);
  const tinygltf::Primitive& p = m.meshes[0].primitives.at(0);
  const auto pos = Read<float>(m, p.attributes.at("POSITION"), 3);
  const auto j0 = Read<uint16_t>(m, p.attributes.at("JOINTS_0"), 4);
  const auto j1 = Read<uint16_t>(m, p.attributes.at("JOINTS_1"), 4);
  const auto w0 = Read<float>(m, p.attributes.at("WEIGHTS_0"), 4);
  const auto w1 = Read<float>(m, p.attributes.at("WEIGHTS_1"), 4);
  const auto ibm = Read<float>(m, skin.inverseBindMatrices, 16);
  const int frame = 3, root = skin.joints[0];
  // The animated local transforms at `frame`, then world = root * joint (features are its children).
  std::vector<Eigen::Affine3d> local(m.nodes.size(), Eigen::Affine3d::Identity());
  for (size_t n = 0; n < m.nodes.size(); ++n)
    if (m.nodes[n].translation.size() == 3)
      local[n].translation() << m.nodes[n].translation[0], m.nodes[n].translation[1], m.nodes[n].translation[2];
  Eigen::Vector3d root_t = Eigen::Vector3d::Zero();
  Eigen::Quaterniond root_q = Eigen::Quaterniond::Identity();
  int root_channels = 0;
  for (const auto& ch : m.animations[0].channels) {
    const auto& s = m.animations[0].samplers[ch.sampler];
    if (ch.target_path == "rotation") {
      ASSERT_EQ(ch.target_node, root);
      const auto q = Read<float>(m, s.output, 4);
      root_q = Eigen::Quaterniond(q[4 * frame + 3], q[4 * frame], q[4 * frame + 1], q[4 * frame + 2]);
      ++root_channels;
      continue;
    }
    const auto out = Read<float>(m, s.output, 3);
    const Eigen::Vector3d v(out[3 * frame], out[3 * frame + 1], out[3 * frame + 2]);
    if (ch.target_node == root) {
      root_t = v;
      ++root_channels;
    } else {
      local[ch.target_node] = Eigen::Translation3d(v) * Eigen::Affine3d::Identity();
    }
  }
  EXPECT_EQ(root_channels, 2);
  const Eigen::Affine3d root_world = Eigen::Translation3d(root_t) * root_q;
  const RowMatrixX3d truth = t.rig.Apply(t.disp[frame]);
  double worst = 0;
  for (int v = 0; v < t.rig.num_vertices(); ++v) {
    if (v % 7 == 0) continue;  // truncated rows
    const Eigen::Vector3d x(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2]);
    Eigen::Vector3d y = Eigen::Vector3d::Zero();
    for (int i = 0; i < 8; ++i) {
      const int j = i < 4 ? j0[4 * v + i] : j1[4 * v + i - 4];
      const double w = i < 4 ? w0[4 * v + i] : w1[4 * v + i - 4];
      const Eigen::Vector3d bind(ibm[16 * j + 12], ibm[16 * j + 13], ibm[16 * j + 14]);
      const Eigen::Affine3d world = j == 0 ? root_world : root_world * local[skin.joints[j]];
      y += w * (world * (x + bind));
    }
    const Eigen::Vector3d want = motion[frame].rotation * truth.row(v).transpose() + motion[frame].translation;
    worst = std::max(worst, (y / 0.001 - want).norm());
  }
  EXPECT_LT(worst, 2e-3);  // mm, float precision
  // Morph mode: the mesh node carries the same rotation and translation.
  GltfExportOptions o;
  o.mode = GltfAnimation::kMorphs;
  ExportAnimationGltf(kTmp + "/morph_head.glb", t.rig, t.disp, t.names, o, motion);
  const tinygltf::Model mm = Load(kTmp + "/morph_head.glb");
  int node_channels = 0;
  for (const auto& ch : mm.animations[0].channels) {
    if (ch.target_path == "weights") continue;
    ++node_channels;
    EXPECT_EQ(mm.nodes[ch.target_node].mesh, 0);
    if (ch.target_path == "translation") {
      const auto out = Read<float>(mm, mm.animations[0].samplers[ch.sampler].output, 3);
      EXPECT_NEAR(out[3 * frame + 2] / 0.001, motion[frame].translation.z(), 1e-3);
    }
  }
  EXPECT_EQ(node_channels, 2);
  EXPECT_THROW(ExportAnimationGltf(kTmp + "/bad.glb", t.rig, t.disp, t.names, {}, {motion[0]}), InvalidInput);
  for (const std::string f : {"/skin_head.glb", "/morph_head.glb"}) {
    int rc = -1;
    std::string why;
    if (!Validate(kTmp + f, &rc, &why)) GTEST_SKIP() << "glTF-Validator unavailable: " << why;
    EXPECT_EQ(rc, 0) << f << " has validator errors (see " << kTmp + f << ".validator.txt)";
  }
}

TEST(ExportGltf, NamedBlendshapesAndValidator) {
  const TestRig& t = GetTestRig();
  std::filesystem::create_directories(kTmp);
  const std::string path = kTmp + "/blendshapes.glb";
  std::vector<RowMatrixX3d> shapes;
  const std::vector<std::string> names = {"jawOpen", "mouthSmileLeft", "browInnerUp"};
  for (int i = 1; i <= 3; ++i) shapes.push_back(t.rig.Apply(t.disp[i]));
  const GltfExportStats st = ExportBlendshapesGltf(path, t.rig.rest, shapes, names);
  EXPECT_EQ(st.morph_targets, 3);
  const tinygltf::Model m = Load(path);
  ASSERT_EQ(m.meshes.size(), 1u);
  EXPECT_EQ(m.meshes[0].primitives[0].targets.size(), 3u);
  EXPECT_EQ(m.meshes[0].weights.size(), 3u);
  const auto& tn = m.meshes[0].extras.Get("targetNames");
  ASSERT_EQ(tn.ArrayLen(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(tn.Get(i).Get<std::string>(), names[i]);
  EXPECT_EQ(m.animations.size(), 0u);
  EXPECT_THROW(ExportBlendshapesGltf(kTmp + "/x.fbx", t.rig.rest, shapes, names), InvalidInput);
  EXPECT_THROW(ExportBlendshapesGltf(kTmp + "/x.glb", t.rig.rest, shapes, {"a"}), InvalidInput);

  // Every file this suite writes, through the Khronos validator.
  ExportAnimationGltf(kTmp + "/v_skin.glb", t.rig, t.disp, t.names);
  GltfExportOptions o;
  o.mode = GltfAnimation::kMorphs;
  ExportAnimationGltf(kTmp + "/v_morphs.gltf", t.rig, t.disp, t.names, o);
  o.max_influences = 4;
  o.mode = GltfAnimation::kSkin;
  ExportAnimationGltf(kTmp + "/v_skin4.gltf", t.rig, t.disp, t.names, o);
  for (const std::string f :
       {"/v_skin.glb", "/v_morphs.gltf", "/v_skin4.gltf", "/blendshapes.glb"}) {
    int rc = -1;
    std::string why;
    if (!Validate(kTmp + f, &rc, &why)) GTEST_SKIP() << "glTF-Validator unavailable: " << why;
    EXPECT_EQ(rc, 0) << f << " has validator errors (see " << kTmp + f << ".validator.txt)";
  }
}

TEST(ExportGltf, MeshSequenceKeepsFrameNames) {
  const TestRig& t = GetTestRig();
  const std::string dir = kTmp + "/seq";
  std::filesystem::remove_all(dir);
  const auto paths = ExportMeshSequence(dir, t.rig, t.disp, t.names, "ply");
  ASSERT_EQ(paths.size(), 4u);
  for (int f = 0; f < 4; ++f) {
    EXPECT_EQ(std::filesystem::path(paths[f]).filename().string(), t.names[f] + ".ply");
    const Mesh back = ReadMesh(paths[f]);
    ASSERT_EQ(back.num_vertices(), t.rig.num_vertices());
    EXPECT_LT((back.V - t.rig.Apply(t.disp[f])).cwiseAbs().maxCoeff(), 1e-4);
    EXPECT_EQ(back.F, t.rig.rest.F);
  }
  const auto obj = ExportMeshSequence(dir + "_obj", t.rig, t.disp, t.names, "obj");
  EXPECT_TRUE(std::filesystem::exists(obj[3]));
  EXPECT_EQ(ReadMesh(obj[3]).num_vertices(), t.rig.num_vertices());
  EXPECT_THROW(ExportMeshSequence(dir, t.rig, t.disp, t.names, "fbx"), InvalidInput);
  EXPECT_THROW(ExportMeshSequence(dir, t.rig, t.disp, {"a/b", "c", "d", "e"}, "ply"), InvalidInput);
}

// The exports and `facerig retarget` evaluate eq. (6) through RigEvaluator (PackWeights once,
// ApplyPackedWeights per frame): the same positions as the CSR product (Rig::Apply) within
// 1e-9 mm, on the hand-made rig (rows wider than the packed slots: the overflow CSR) and on a
// fitted rig of the default method.
TEST(ExportGltf, PackedProductMatchesTheCsrProduct) {
  const TestRig& t = GetTestRig();
  const RigEvaluator hand(t.rig);
  EXPECT_FALSE(hand.packed().overflow_rows.empty());
  for (const RowMatrixX3d& d : t.disp)
    EXPECT_LT((hand.Apply(d) - t.rig.Apply(d)).cwiseAbs().maxCoeff(), 1e-9);
  const SynthFace face = GenerateSynthFace(BuiltinIdentity(2), {}, testing::SynthOptions(8000));
  const Rig fitted = FitRig(face.mesh, testing::SynthFeatures(face, 120), nullptr, FitOptions{});
  const RigEvaluator eval(fitted);
  std::srand(11);
  for (int f = 0; f < 3; ++f) {
    const RowMatrixX3d d = 10.0 * RowMatrixX3d::Random(fitted.num_features(), 3);
    const RowMatrixX3d got = eval.Apply(d), want = fitted.Apply(d);
    EXPECT_LT((got - want).cwiseAbs().maxCoeff(), 1e-9) << PackedWeightsKernel();
    EXPECT_GT((got - fitted.rest.V).cwiseAbs().maxCoeff(), 1.0);  // it moved
  }
  EXPECT_THROW(eval.Apply(RowMatrixX3d::Zero(fitted.num_features() + 1, 3)), InvalidInput);
  RowMatrixX3d bad = RowMatrixX3d::Zero(fitted.num_features(), 3);
  bad(0, 1) = std::nan("");
  EXPECT_THROW(eval.Apply(bad), InvalidInput);
  // The morph export's targets are eq. (6) - rest (float): the CSR positions to float rounding.
  std::filesystem::create_directories(kTmp);
  GltfExportOptions o;
  o.mode = GltfAnimation::kMorphs;
  o.sparse_epsilon = 0;
  ExportAnimationGltf(kTmp + "/packed_morphs.glb", t.rig, t.disp, t.names, o);
  const tinygltf::Model m = Load(kTmp + "/packed_morphs.glb");
  const auto d2 = Read<float>(m, m.meshes[0].primitives[0].targets[2].at("POSITION"), 3);
  const RowMatrixX3d want = t.rig.Apply(t.disp[2]) - t.rig.rest.V;
  double worst = 0;
  for (int v = 0; v < t.rig.num_vertices(); ++v)
    for (int c = 0; c < 3; ++c)
      worst = std::max(worst, std::abs(d2[3 * v + c] / o.scale - want(v, c)));
  EXPECT_LT(worst, 1e-4);
}

}  // namespace
}  // namespace facerig

namespace facerig {
namespace {

// A take's scans as one glTF: a node per frame, each at scale 1 only at its own frame (STEP),
// positions in metres, colours kept, frame names in the animation's extras; bad input refused.
TEST(ExportGltf, FrameMeshesShowOneNodePerFrame) {
  const TestRig& t = GetTestRig();
  std::vector<Mesh> frames(3, t.rig.rest);
  frames[1].V.array() += 5.0;
  frames[2].F.conservativeResize(frames[2].num_faces() / 2, 3);  // frames need not share topology
  if (frames[2].FUV.rows() > 0) frames[2].FUV.conservativeResize(frames[2].F.rows(), 3);
  const std::vector<std::string> names = {"f0", "f1", "f2"};
  std::filesystem::create_directories(kTmp);
  const std::string path = kTmp + "/take.glb";
  const GltfExportStats st = ExportFrameMeshesGltf(path, frames, names);
  EXPECT_EQ(st.frames, 3);
  const tinygltf::Model m = Load(path);
  ASSERT_EQ(m.scenes.at(0).nodes.size(), 3u);
  ASSERT_EQ(m.animations.size(), 1u);
  const tinygltf::Animation& a = m.animations[0];
  ASSERT_EQ(a.channels.size(), 3u);
  for (int f = 0; f < 3; ++f) {
    const tinygltf::Node& node = m.nodes.at(m.scenes[0].nodes[f]);
    EXPECT_EQ(node.name, names[f]);
    const tinygltf::Primitive& p = m.meshes.at(node.mesh).primitives.at(0);
    const auto pos = Read<float>(m, p.attributes.at("POSITION"), 3);
    ASSERT_EQ(pos.size(), 3u * frames[f].num_vertices());
    EXPECT_NEAR(pos[0], 0.001 * frames[f].V(0, 0), 1e-6);
    EXPECT_EQ(m.accessors.at(p.indices).count, 3u * frames[f].num_faces());
    const tinygltf::AnimationChannel& ch = a.channels[f];
    EXPECT_EQ(ch.target_node, m.scenes[0].nodes[f]);
    EXPECT_EQ(ch.target_path, "scale");
    EXPECT_EQ(a.samplers.at(ch.sampler).interpolation, "STEP");
    const auto scale = Read<float>(m, a.samplers[ch.sampler].output, 3);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(scale.at(3 * k), k == f ? 1.f : 0.f) << f << " " << k;
  }
  EXPECT_EQ(a.extras.Get("frameNames").Get(2).Get<std::string>(), "f2");
  EXPECT_THROW(ExportFrameMeshesGltf(kTmp + "/none.glb", {}, {}), InvalidInput);
  EXPECT_THROW(ExportFrameMeshesGltf(kTmp + "/two.glb", frames, {"a", "b"}), InvalidInput);
  std::vector<Mesh> empty = {Mesh()};
  EXPECT_THROW(ExportFrameMeshesGltf(kTmp + "/empty.glb", empty, {"e"}), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(kTmp + "/two.glb"));
}

}  // namespace
}  // namespace facerig
