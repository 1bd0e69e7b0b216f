// facerig_fuzz_seeds OUT_DIR: writes the seed corpora of the fuzz targets (fuzz/fuzz_*.cc)
// from the synthetic fixtures: OUT_DIR/<target>/<seed>. Small on purpose (a 2,000-vertex
// face, 64 features) so each fuzz execution stays around a millisecond.
#include <cstdio>
#include <filesystem>
#include <string>

#include "capture/colmap_io.h"
#include "core/atomic_file.h"
#include "core/camera.h"
#include "core/errors.h"
#include "core/mesh_io.h"
#include "fixtures/capture_rigs.h"
#include "fixtures/synthface.h"
#include "fuzz/fuzz_common.h"
#include "landmarks/features_io.h"
#include "landmarks/landmarks_io.h"
#include "landmarks/sample_features.h"
#include "retarget/export_gltf.h"
#include "retarget/motion_io.h"
#include "rig/fit_rig.h"
#include "rig/rig.h"
#include "rig/segment.h"
#include "rig/segments_io.h"

namespace fs = std::filesystem;
using namespace facerig;

namespace {

std::string g_out;
std::string g_scratch;

std::string Read(const std::string& path) { return ReadFileToString(path); }

void Seed(const std::string& target, const std::string& name, const std::string& bytes) {
  const fs::path dir = fs::path(g_out) / target;
  fs::create_directories(dir);
  WriteTextFileAtomically((dir / name).string(), bytes);
}

std::string Scratch(const std::string& name) { return (fs::path(g_scratch) / name).string(); }

std::string Join(std::initializer_list<std::string> parts) {
  std::string all;
  bool first = true;
  for (const auto& p : parts) {
    if (!first) all += facerig::fuzz::kPartSeparator;
    all += p;
    first = false;
  }
  return all;
}

std::string Selector(int which) { return std::string(1, static_cast<char>(which)); }

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: facerig_fuzz_seeds OUT_DIR\n");
    return 2;
  }
  try {
    g_out = argv[1];
    g_scratch = (fs::path(g_out) / ".scratch").string();
    fs::create_directories(g_scratch);

    SynthFaceOptions face_options;
    face_options.resolution = 2000;
    face_options.texture_size = 64;
    const SynthFace synth = GenerateSynthFace(BuiltinIdentity(0), {}, face_options);
    Mesh mesh = synth.mesh;
    mesh.texture = cv::Mat();

    // Meshes, every format and encoding the writers produce.
    WriteMeshOptions binary, ascii;
    ascii.binary = false;
    WriteMesh(Scratch("a.ply"), mesh, binary);
    Seed("ply", "face_binary.ply", Read(Scratch("a.ply")));
    WriteMesh(Scratch("b.ply"), mesh, ascii);
    Seed("ply", "face_ascii.ply", Read(Scratch("b.ply")));
    Seed("ply", "quad_ascii.ply",
         "ply\nformat ascii 1.0\ncomment a unit quad with colour\nelement vertex 4\n"
         "property float x\nproperty float y\nproperty float z\nproperty uchar red\n"
         "property uchar green\nproperty uchar blue\nelement face 1\n"
         "property list uchar int vertex_indices\nend_header\n0 0 0 255 0 0\n1 0 0 0 255 0\n"
         "1 1 0 0 0 255\n0 1 0 9 9 9\n4 0 1 2 3\n");
    Seed("ply", "points_be.ply",
         std::string("ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty double x\n"
                     "property double y\nproperty double z\nend_header\n") +
             std::string(24, '\0'));
    WriteMesh(Scratch("a.stl"), mesh);
    Seed("stl", "face_binary.stl", Read(Scratch("a.stl")));
    Seed("stl", "tri_ascii.stl",
         "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
         "endloop\nendfacet\nendsolid t\n");
    WriteMesh(Scratch("a.off"), mesh);
    Seed("off", "face.off", Read(Scratch("a.off")));
    {  // glTF as facerig writes it: a patch of the face (64 triangles) with one morph target
      std::vector<bool> keep(mesh.num_faces(), false);
      for (int f = 0; f < 64 && f < mesh.num_faces(); ++f) keep[f] = true;
      const Mesh patch = SubMesh(mesh, keep);
      GltfExportOptions gltf;
      gltf.texture = false;
      gltf.colors = false;
      ExportBlendshapesGltf(Scratch("a.glb"), patch, {patch.V}, {"rest"}, gltf);
      Seed("gltf", "patch.glb", Read(Scratch("a.glb")));
      Seed("gltf", "triangle.gltf",
           R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],)"
           R"("nodes":[{"name":"n","mesh":0,"translation":[0,1,0],"children":[1]},{"name":"c"}],)"
           R"("meshes":[{"name":"m","primitives":[{"attributes":{"POSITION":0},"indices":1}]}],)"
           R"("buffers":[{"byteLength":44,"uri":"data:application/octet-stream;base64,)"
           R"(AAAAAAAAAAAAAAAAzczMPQAAAAAAAAAAAAAAAM3MzD0AAAAAAAABAAIAAAA="}],)"
           R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},)"
           R"({"buffer":0,"byteOffset":36,"byteLength":6}],)"
           R"("accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",)"
           R"("min":[0,0,0],"max":[0.1,0.1,0]},)"
           R"({"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}]})");
    }
    Seed("off", "quad.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
    {
      Mesh plain = mesh;
      plain.C.resize(0, 3);
      WriteMesh(Scratch("a.obj"), plain);
      const std::string mtl = "newmtl skin\nKd 0.8 0.6 0.5\nNs 10\n";
      Seed("obj", "face.obj",
           Join({"mtllib input.mtl\nusemtl skin\n" + Read(Scratch("a.obj")), mtl}));
      Seed("obj", "quad.obj",
           Join({"mtllib input.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n"
                 "vt 0 1\nvn 0 0 1\nusemtl skin\nf 1/1/1 2/2/1 3/3/1 4/4/1\nf -4 -2 -1\n",
                 mtl}));
    }

    // JSON files of one small pipeline run on that face.
    std::vector<Landmark> lms;
    std::vector<int> seeds;
    std::vector<std::string> seed_names;
    for (const auto& gt : synth.landmarks) {
      Landmark l;
      l.name = gt.name;
      l.vertex = gt.vertex;
      l.position = gt.position;
      l.confidence = 1.0;
      l.cue = "curvature";
      lms.push_back(l);
      seeds.push_back(gt.vertex);
      seed_names.push_back(gt.name);
    }
    lms.back().vertex = -1;  // one missing landmark, as the detector reports it
    lms.back().cue = "missing";
    lms.back().confidence = 0.0;
    WriteLandmarks(Scratch("landmarks.json"), MakeLandmarkSet(mesh, lms));
    Seed("json", "landmarks.json", Selector(0) + Read(Scratch("landmarks.json")));

    SampleFeaturesOptions sample;
    sample.count = 64;
    const Features features = SampleFeatures(mesh, seeds, seed_names, {}, sample);
    WriteFeatures(Scratch("features.json"), features);
    const std::string features_text = Read(Scratch("features.json"));
    Seed("json", "features.json", Selector(1) + features_text);

    const Segmentation seg = SegmentMesh(mesh, features);
    WriteSegmentation(Scratch("segments.json"), seg, features);
    Seed("json", "segments.json",
         Selector(2) + Join({features_text, Read(Scratch("segments.json"))}));

    FeatureMotion motion;
    for (const std::string expr : {"jaw_open", "smile_l"}) {
      const Mesh moved = MakeFace(BuiltinIdentity(0), {{expr, 1.0}}, face_options);
      RowMatrixX3d frame(features.size(), 3);
      for (int k = 0; k < features.size(); ++k)
        frame.row(k) = moved.V.row(features.items[k].vertex);
      motion.frames.push_back(frame);
      motion.frame_names.push_back(expr);
    }
    WriteMotion(Scratch("motion.json"), motion);
    Seed("json", "motion.json", Selector(3) + Read(Scratch("motion.json")));
    motion.ids.clear();
    for (const auto& f : features.items) motion.ids.push_back(f.id);
    WriteMotion(Scratch("motion_ids.json"), motion);
    Seed("json", "motion_ids.json", Selector(3) + Read(Scratch("motion_ids.json")));
    Seed("json", "take.json", Selector(4) + R"({"format":"facerig.take","version":1,"units":"mm",
 "neutral":{"vertices":3},"frames":[{"name":"f0000","truth":"truth/f0000.ply",
 "head_pose":{"rotation":[[1,0,0],[0,1,0],[0,0,1]],"translation":[0,0,0]},"weights":{"smile":0.5}},
 {"name":"f0001","truth":"truth/f0001.ply","head_pose":{"rotation":[[0,-1,0],[1,0,0],[0,0,1]],
 "translation":[1,2,3]}}]})");

    for (const std::string method : {"bezier2", "nearest"}) {
      FitOptions fit;
      fit.method = method;
      WriteRig(Scratch("face.rig"), FitRig(mesh, features, &seg, fit));
      Seed("rig", method + ".rig", Read(Scratch("face.rig")));
    }

    // Calibration files as the capture rigs write them.
    StereoRigOptions stereo_options;
    stereo_options.imaging.distortion << -0.05, 0.01, 0.001, -0.001, 0.0;
    const StereoRig stereo = MakeStereoRig(mesh, stereo_options);
    const StereoCalibration calib = MakeStereoCalibration(stereo.left, stereo.right);
    WriteCameraYaml(Scratch("camera.yaml"), stereo.left);
    Seed("calibration", "camera.yaml", Selector(0) + Read(Scratch("camera.yaml")));
    WriteStereoCalibrationYaml(Scratch("stereo.yaml"), calib);
    Seed("calibration", "stereo.yaml", Selector(1) + Read(Scratch("stereo.yaml")));
    const StructuredLightRig sl = MakeStructuredLightRig(mesh);
    WriteStructuredLightCalibrationYaml(Scratch("sl.yaml"), {sl.cam0, sl.cam1, sl.projector});
    Seed("calibration", "structured_light.yaml", Selector(2) + Read(Scratch("sl.yaml")));
    MultiviewRigOptions mv_options;
    mv_options.yaw_deg = {-30, 0, 30};
    mv_options.pitch_deg = {0};
    const std::vector<NamedCamera> ring = MakeMultiviewRig(mesh, mv_options);
    WriteMultiviewCalibrationYaml(Scratch("mv.yaml"), ring);
    Seed("calibration", "multiview.yaml", Selector(3) + Read(Scratch("mv.yaml")));

    // COLMAP models of that ring, text and binary, with a few points and a visibility file.
    ColmapModel model;
    for (size_t i = 0; i < ring.size(); ++i) {
      model.cameras[static_cast<int>(10 + 3 * i)] = ring[i].camera;
      ColmapImage image;
      image.image_id = static_cast<int>(5 + 2 * i);
      image.camera_id = static_cast<int>(10 + 3 * i);
      image.name = ring[i].name;
      image.cam_from_world = ring[i].camera.cam_from_world;
      model.images.push_back(image);
    }
    for (int p = 0; p < 3; ++p) {
      ColmapPoint3D point;
      point.id = 100 + p;
      point.xyz = mesh.V.row(p * 500).transpose();
      point.rgb = {200, 150, 120};
      point.error = 0.5;
      for (const auto& image : model.images) point.image_ids.push_back(image.image_id);
      model.points.push_back(point);
    }
    const std::string text_dir = Scratch("text"), bin_dir = Scratch("bin");
    fs::create_directories(text_dir);
    fs::create_directories(bin_dir);
    WriteColmapModelTextFiles(text_dir, model);
    Seed("colmap_text", "ring.txt",
         Join({Read(text_dir + "/cameras.txt"), Read(text_dir + "/images.txt"),
               Read(text_dir + "/points3D.txt")}));
    WriteColmapModelText(text_dir, ring);
    Seed("colmap_text", "ring_minimal.txt",
         Join({Read(text_dir + "/cameras.txt"), Read(text_dir + "/images.txt"),
               Read(text_dir + "/points3D.txt")}));
    WriteColmapModelBinary(bin_dir, model);
    WriteColmapVisibility(bin_dir + "/fused.ply.vis", {{0, 1}, {2}, {0, 1, 2}});
    Seed("colmap_binary", "ring.bin",
         Join({Read(bin_dir + "/cameras.bin"), Read(bin_dir + "/images.bin"),
               Read(bin_dir + "/points3D.bin"), Read(bin_dir + "/fused.ply.vis")}));


    // Pipeline files (fuzz_pipeline.cc resolves their paths in its own small tree).
    Seed("pipeline", "mesh_blendshapes.json",
         R"({"format":"facerig.pipeline","version":1,"out":"out",
  "actor":{"mesh":"actor.ply","units":"mm","landmarks":"landmarks.json","landmarks_truth":"landmarks.json",
    "motion":{"shapes":"shapes","frames":[{"name":"a","weights":{"smile_l":0.5,"jaw_open":0.25}},{"name":"b"}]}},
  "target":{"mesh":"target.ply","units":"cm","landmarks":"landmarks.json","truth":{"shapes":"target_shapes"}},
  "stages":{"clean":{"target_vertices":0,"max_hole_diameter_mm":12,"fill_holes":true},
    "landmarks":{"dlib":false,"colour":true},"sample":{"count":300,"spacing_mm":2.5,"whole_mesh":false,"margin_mm":80},
    "segment":{"method":"combined"},"fit":{"method":"bezier2"},
    "retarget":{"transfer":"local","as":"skin","fps":30},"viewer":true}})");
    Seed("pipeline", "capture_json_motion.json",
         R"({"format":"facerig.pipeline","version":1,"actor":{"capture":{"structured_light":"captures"},
  "surface_truth":"actor.ply","motion":"motion.json"},"target":{"mesh":"target.ply","truth":"frames"}})");
    Seed("pipeline", "frames_list.json",
         R"({"format":"facerig.pipeline","version":1,"out":"/tmp/x","actor":{"mesh":"actor.ply",
  "motion":["frames","frames/f0.ply"]},"target":{"mesh":"target.ply","truth":"frames"},"stages":{"viewer":false}})");

    fs::remove_all(g_scratch);
    std::printf("facerig_fuzz_seeds: wrote seed corpora to %s\n", g_out.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "facerig_fuzz_seeds: error: %s\n", e.what());
    return 1;
  }
}
