// A glTF character assembled with tinygltf for the write-back tests: a head of two textured
// primitives (the synthetic face split at x = 0, metres, 1.6 m up; or one, unsplit) skinned to a neck/head
// skeleton, one morph target and an animation of its own, two eye meshes under the head joint,
// and optionally a torso mesh with more vertices than the head below it.
#pragma once

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "retarget_test_util.h"

namespace facerig {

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
  int whole_vertices = 0;  // the synthetic face before the split
};

inline tinygltf::Node MakeNode(const std::string& name, std::vector<double> t) {
  tinygltf::Node n;
  n.name = name;
  n.translation = std::move(t);
  return n;
}

// Head: the synthetic face split at x = 0 into two primitives (metres, 1.6 m up), skinned to
// joint "Head"; eyes: an octahedron mesh used by two nodes under "Head".
inline Character BuildCharacter(const std::string& path, int resolution = 2000, bool torso = false,
                                bool split = true) {
  Character c;
  c.path = path;
  const SynthFace synth = GenerateSynthFace(BuiltinIdentity(0), {}, testing::SynthOptions(resolution, 0));
  c.whole_vertices = synth.mesh.num_vertices();
  ModelBuilder b;
  tinygltf::Mesh head;
  head.name = "HeadMesh";
  head.weights = {0.25};
  tinygltf::Value::Object extras;
  extras["targetNames"] = tinygltf::Value(tinygltf::Value::Array{tinygltf::Value(std::string("own_smile"))});
  head.extras = tinygltf::Value(extras);
  const Eigen::RowVector3d lo = synth.mesh.V.colwise().minCoeff(), hi = synth.mesh.V.colwise().maxCoeff();
  for (int side = 0; side < (split ? 2 : 1); ++side) {
    std::vector<bool> keep(synth.mesh.num_faces());
    for (int f = 0; f < synth.mesh.num_faces(); ++f) {
      double x = 0;
      for (int k = 0; k < 3; ++k) x += synth.mesh.V(synth.mesh.F(f, k), 0);
      keep[f] = !split || (x < 0) == (side == 0);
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
  if (torso) {  // a cylinder of 60 x 80 vertices, radius 0.15 m, from 1.1 to 1.45 m
    std::vector<float> pos;
    std::vector<uint32_t> idx;
    const int nu = 60, nv = 80;
    for (int j = 0; j < nv; ++j)
      for (int i = 0; i < nu; ++i) {
        const double a = 2 * M_PI * i / nu;
        pos.push_back(static_cast<float>(0.15 * std::sin(a)));
        pos.push_back(static_cast<float>(1.1 + 0.35 * j / (nv - 1)));
        pos.push_back(static_cast<float>(0.15 * std::cos(a)));
      }
    for (int j = 0; j + 1 < nv; ++j)
      for (int i = 0; i < nu; ++i) {
        const uint32_t a = j * nu + i, b = j * nu + (i + 1) % nu;
        for (uint32_t v : {a, b, a + nu, b, b + nu, a + nu}) idx.push_back(v);
      }
    tinygltf::Mesh body;
    body.name = "Torso";
    tinygltf::Primitive bp;
    bp.mode = TINYGLTF_MODE_TRIANGLES;
    bp.attributes["POSITION"] = b.Acc(pos, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, 3, true);
    bp.indices = b.Acc(idx, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, 1);
    body.primitives.push_back(bp);
    b.m.meshes.push_back(body);
    b.m.nodes.push_back(MakeNode("Body", {}));
    b.m.nodes.back().mesh = static_cast<int>(b.m.meshes.size()) - 1;
    scene.nodes.push_back(static_cast<int>(b.m.nodes.size()) - 1);
  }
  b.m.scenes.push_back(scene);
  b.m.defaultScene = 0;
  b.m.buffers[0].data.resize((b.m.buffers[0].data.size() + 3) / 4 * 4, 0);
  tinygltf::TinyGLTF writer;
  EXPECT_TRUE(writer.WriteGltfSceneToFile(&b.m, path, true, true, false, true));
  return c;
}

}  // namespace facerig
