// The bad-input catalogue: one row per bad input and command. Every row must give exit code
// 1, exactly one stderr line "facerig <command>: error: ..." that names the problem, and
// leave no output file (nor a temporary one) behind.
//
// The valid files the rows start from (a small synthetic face, its features, segmentation
// and rig) are made once by the first test process and shared by the others (ctest runs
// each row as its own process, in parallel): built in a private folder, then renamed, and
// rebuilt when the test or the facerig binary is newer than it.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/mesh.h"
#include "core/mesh_io.h"
#include "landmarks/features_io.h"

namespace fs = std::filesystem;

namespace {

struct Result {
  int exit_code = -1;
  std::string err;
};

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void Write(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

Result RunFacerig(const std::string& args, const fs::path& io) {
  const std::string cmd = std::string(FACERIG_BINARY) + " " + args + " >/dev/null 2>" +
                          io.string() + " </dev/null";
  const int status = std::system(cmd.c_str());
  Result r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = Slurp(io);
  return r;
}

void RunOk(const std::string& args, const fs::path& dir) {
  const Result r = RunFacerig(args, dir / "setup.err");
  if (r.exit_code != 0) throw std::runtime_error("setup failed: facerig " + args + ": " + r.err);
}

// A flat 20 x 20 grid (10 mm spacing) as OBJ; its first row of vertices is collinear.
std::string PlaneObj() {
  std::string s;
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 20; ++x) s += "v " + std::to_string(10 * x) + " " + std::to_string(10 * y) + " 0\n";
  for (int y = 0; y + 1 < 20; ++y)
    for (int x = 0; x + 1 < 20; ++x) {
      const int a = 1 + y * 20 + x, b = a + 1, c = a + 20, d = c + 1;
      s += "f " + std::to_string(a) + " " + std::to_string(b) + " " + std::to_string(d) + "\n";
      s += "f " + std::to_string(a) + " " + std::to_string(d) + " " + std::to_string(c) + "\n";
    }
  return s;
}

// A one-triangle glTF: its JSON and binary buffer (3 float positions, 3 ushort indices).
nlohmann::json TriangleGltf(std::string* bin) {
  const float v[9] = {0, 0, 0, 0.1f, 0, 0, 0, 0.1f, 0};
  const uint16_t i[4] = {0, 1, 2, 0};
  bin->assign(reinterpret_cast<const char*>(v), sizeof v);
  bin->append(reinterpret_cast<const char*>(i), sizeof i);
  return {{"asset", {{"version", "2.0"}}},
          {"scene", 0},
          {"scenes", {{{"nodes", {0}}}}},
          {"nodes", {{{"name", "tri"}, {"mesh", 0}}}},
          {"meshes", {{{"name", "tri"}, {"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}}}}}},
          {"buffers", {{{"byteLength", bin->size()}}}},
          {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 36}},
                           {{"buffer", 0}, {"byteOffset", 36}, {"byteLength", 6}}}},
          {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"},
                          {"min", {0, 0, 0}}, {"max", {0.1, 0.1, 0}}},
                         {{"bufferView", 1}, {"componentType", 5123}, {"count", 3}, {"type", "SCALAR"}}}}};
}

// GLB container: header, JSON chunk, BIN chunk.
std::string Glb(const nlohmann::json& j, std::string bin) {
  std::string js = j.dump();
  while (js.size() % 4) js.push_back(' ');
  while (bin.size() % 4) bin.push_back('\0');
  auto u32 = [](uint32_t x) { return std::string(reinterpret_cast<const char*>(&x), 4); };
  return "glTF" + u32(2) + u32(12 + 8 + js.size() + 8 + bin.size()) + u32(js.size()) + "JSON" + js +
         u32(bin.size()) + std::string("BIN\0", 4) + bin;
}

// Stereo capture folder with images of the given sizes and, optionally, no K2 matrix.
void WriteStereoFolder(const fs::path& dir, cv::Size left, cv::Size right, bool with_k2) {
  fs::create_directories(dir);
  cv::imwrite((dir / "left.png").string(), cv::Mat(left, CV_8UC3, cv::Scalar(90, 120, 160)));
  cv::imwrite((dir / "right.png").string(), cv::Mat(right, CV_8UC3, cv::Scalar(90, 120, 160)));
  facerig::PinholeCamera a = facerig::PinholeCamera::FromFocal(left.width, left.height, 80.0);
  facerig::PinholeCamera b = a;
  b.cam_from_world.translation() = Eigen::Vector3d(-110, 0, 0);
  const std::string yml = (dir / "calibration.yml").string();
  facerig::WriteStereoCalibrationYaml(yml, facerig::MakeStereoCalibration(a, b));
  if (!with_k2) {
    std::string s = Slurp(yml);
    const size_t k = s.find("K2:"), d = s.find("D2:");
    s.erase(k, d - k);
    Write(yml, s);
  }
}

// Frame names that must never become paths (kind -> name). Escapes would land beside the
// case folder ("../../"), in a subfolder, or in /tmp: EscapedFiles() looks for them there.
const std::vector<std::pair<std::string, std::string>>& BadFrameNames() {
  static const std::vector<std::pair<std::string, std::string>> names = {
      {"absolute", "/tmp/facerig_escape_absolute"},
      {"dotdot", "../../facerig_escape_up"},
      {"separator", "sub/facerig_escape_sub"},
      {"nul", std::string("facerig_escape\0nul", 18)},
      {"empty", ""}};
  return names;
}

// Files an escaping frame name would have made: anything named facerig_escape* in the case
// folder's parents or in /tmp.
std::vector<fs::path> EscapedFiles(const fs::path& case_dir) {
  std::vector<fs::path> found;
  std::vector<fs::path> places = {"/tmp"};
  for (fs::path p = case_dir; places.size() < 4 && p.has_parent_path(); p = p.parent_path())
    places.push_back(p.parent_path());
  for (const auto& place : places) {
    std::error_code ec;
    for (fs::directory_iterator it(place, ec), end; !ec && it != end; it.increment(ec))
      if (it->path().filename().string().rfind("facerig_escape", 0) == 0) found.push_back(it->path());
  }
  return found;
}

// The shared valid inputs (built once, see the file comment). Returns their folder.
const fs::path& Fixture() {
  static const fs::path dir = [] {
    const fs::path root = fs::path(FACERIG_TEST_TMP) / "bad_inputs";
    const fs::path ready = root / "fixture";
    fs::create_directories(root);
    const int lock = ::open((root / "lock").c_str(), O_CREAT | O_RDWR, 0644);
    ::flock(lock, LOCK_EX);
    // The stamp names what made the fixture: this file's compilation and the facerig binary's
    // modification time. A build folder from before a change to either rebuilds it, so new
    // rows do not meet a stale fixture that lacks their files.
    const std::string stamp =
        std::string(__DATE__ " " __TIME__ " ") +
        std::to_string(fs::last_write_time(FACERIG_BINARY).time_since_epoch().count());
    if (!fs::exists(ready / "complete") || Slurp(ready / "complete") != stamp) {
      const fs::path tmp = root / ("building-" + std::to_string(::getpid()));
      fs::remove_all(tmp);
      fs::create_directories(tmp);
      const std::string t = tmp.string();
      RunOk("synth --out " + t + "/synth --no-captures --no-obj --resolution 3000 "
            "--texture-size 128 --expressions jaw_open",
            tmp);
      fs::copy_file(tmp / "synth" / "neutral.ply", tmp / "face.ply");
      RunOk("sample --in " + t + "/face.ply --landmarks " + t + "/synth/landmarks_gt.json --out " +
                t + "/features.json --count 60",
            tmp);
      RunOk("segment --in " + t + "/face.ply --features " + t + "/features.json --out " + t +
                "/segments.json",
            tmp);
      RunOk("fit --in " + t + "/face.ply --features " + t + "/features.json --segments " + t +
                "/segments.json --out " + t + "/face.rig",
            tmp);
      // Correspond targets: the face mirrored (x -> -x, faces re-wound), ten times smaller,
      // each with its ground-truth landmarks moved along; landmarks no target shares.
      {
        const facerig::Mesh face = facerig::ReadMesh((tmp / "face.ply").string());
        const nlohmann::json lm = nlohmann::json::parse(Slurp(tmp / "synth" / "landmarks_gt.json"));
        auto derived = [&](const std::string& name, const Eigen::Vector3d& scale, bool rewind) {
          facerig::Mesh m = face;
          m.V = m.V * scale.asDiagonal();
          if (rewind) m.F.col(1).swap(m.F.col(2));
          m.N.resize(0, 3);
          facerig::WriteMesh((tmp / (name + ".ply")).string(), m);
          nlohmann::json l = lm;
          l.erase("mesh");
          for (auto& x : l["landmarks"])
            if (x["vertex"].get<int>() >= 0)
              for (int k = 0; k < 3; ++k) x["position"][k] = x["position"][k].get<double>() * scale[k];
          Write(tmp / (name + "_lm.json"), l.dump());
        };
        derived("mirrored", Eigen::Vector3d(-1, 1, 1), true);
        derived("small", Eigen::Vector3d(0.1, 0.1, 0.1), false);
        nlohmann::json other = lm;
        for (auto& x : other["landmarks"]) x["name"] = "other_" + x["name"].get<std::string>();
        Write(tmp / "lm_other_names.json", other.dump());
      }
      // Bad files derived from the good ones.
      const std::string ply = Slurp(tmp / "face.ply");
      Write(tmp / "truncated.ply", ply.substr(0, ply.size() / 2));
      Write(tmp / "json_as.ply", Slurp(tmp / "features.json"));
      const std::string rig = Slurp(tmp / "face.rig");
      Write(tmp / "truncated.rig", rig.substr(0, rig.size() * 2 / 3));
      nlohmann::json f = nlohmann::json::parse(Slurp(tmp / "features.json"));
      auto variant = [&](const std::string& name, auto&& change) {
        nlohmann::json g = f;
        change(g);
        Write(tmp / name, g.dump());
      };
      variant("features_v2.json", [](nlohmann::json& g) { g["version"] = 2; });
      variant("features_wrong_format.json", [](nlohmann::json& g) { g["format"] = "facerig.landmarks"; });
      variant("features_past_mesh.json", [](nlohmann::json& g) { g["features"][5]["vertex"] = 999999; });
      variant("features_duplicate.json", [](nlohmann::json& g) {
        g["features"][5]["vertex"] = g["features"][6]["vertex"];
        g["features"][5]["position"] = g["features"][6]["position"];
      });
      variant("features_duplicate_id.json", [](nlohmann::json& g) { g["features"][5]["id"] = 6; });
      variant("features_nan.json", [](nlohmann::json& g) { g["features"][3]["position"][1] = "nan"; });
      // Not an int: 1.6e88 (nlohmann's get<int> would be undefined behaviour, found by the
      // fuzzer), and 2^32 + a valid vertex, which a plain cast would wrap to that vertex.
      variant("features_vertex_huge.json", [](nlohmann::json& g) { g["features"][5]["vertex"] = 1.6e88; });
      variant("features_vertex_wraps.json", [](nlohmann::json& g) {
        g["features"][5]["vertex"] = g["features"][5]["vertex"].get<long long>() + (1LL << 32);
      });
      Write(tmp / "features_malformed.json", f.dump().substr(0, 200));
      Write(tmp / "motion_wrong_count.json",
            R"({"format":"facerig.motion","version":1,"units":"mm","features":3,)"
            R"("frames":[{"name":"f0","positions":[[0,0,0],[1,1,1],[2,2,2]]}]})");
      // Motion files and pipeline files whose frame names would choose a path: each is a
      // valid frame "ok" followed by the bad one, so nothing may be written for either.
      {
        nlohmann::json positions = nlohmann::json::array();
        for (const auto& feature : f["features"]) positions.push_back(feature["position"]);
        for (const auto& [kind, name] : BadFrameNames()) {
          nlohmann::json m = {{"format", "facerig.motion"}, {"version", 1}, {"units", "mm"},
                              {"features", positions.size()}};
          m["frames"] = {{{"name", "ok"}, {"positions", positions}},
                         {{"name", name}, {"positions", positions}}};
          Write(tmp / ("motion_name_" + kind + ".json"), m.dump());
          const nlohmann::json actor = {{"mesh", "synth/neutral.ply"}, {"landmarks", "synth/landmarks_gt.json"}};
          nlohmann::json run = {{"format", "facerig.pipeline"}, {"version", 1}, {"actor", actor}};
          run["actor"]["motion"] = "motion_name_" + kind + ".json";
          Write(tmp / ("run_motion_name_" + kind + ".json"), run.dump());
          run["actor"]["motion"] = {{"shapes", "synth/expressions"},
                                    {"frames", {{{"name", "ok"}, {"weights", {{"jaw_open", 0.5}}}},
                                                {{"name", name}, {"weights", {{"jaw_open", 1.0}}}}}}};
          Write(tmp / ("run_blend_name_" + kind + ".json"), run.dump());
        }
      }
      {  // "onto" needs a glTF character
        const nlohmann::json actor = {{"mesh", "synth/neutral.ply"}, {"landmarks", "synth/landmarks_gt.json"}};
        const nlohmann::json onto = {{"format", "facerig.pipeline"}, {"version", 1}, {"actor", actor},
                                     {"target", {{"mesh", "face.ply"}, {"onto", true}}}};
        Write(tmp / "run_onto_ply.json", onto.dump());
        nlohmann::json mode = onto;
        mode["target"] = {{"mesh", "tri.glb"}, {"onto", "blend"}};
        Write(tmp / "run_onto_mode.json", mode.dump());
      }
      fs::create_directories(tmp / "frames_other_topology");
      Write(tmp / "frames_other_topology" / "f0.obj", "v 0 0 0\nv 10 0 0\nv 0 10 0\nf 1 2 3\n");
      Write(tmp / "nan.obj", "v 0 0 nan\nv 10 0 0\nv 0 10 0\nf 1 2 3\n");
      Write(tmp / "inf.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n10 0 inf\n0 10 0\n3 0 1 2\n");
      Write(tmp / "index_out_of_range.obj", "v 0 0 0\nv 10 0 0\nv 0 10 0\nf 1 2 9\n");
      {  // glTF: a valid triangle, then one fault each
        std::string bin;
        nlohmann::json g = TriangleGltf(&bin);
        Write(tmp / "tri.glb", Glb(g, bin));
        const std::string glb = Glb(g, bin);
        Write(tmp / "gltf_truncated.glb", glb.substr(0, glb.size() - 12));
        nlohmann::json bad = g;
        bad["accessors"][0]["count"] = 30;
        Write(tmp / "gltf_bad_accessor.glb", Glb(bad, bin));
        std::string bad_bin = bin;
        bad_bin[36 + 4] = 7;  // index 2 -> 7
        Write(tmp / "gltf_index_out_of_range.glb", Glb(g, bad_bin));
        fs::create_directories(tmp / "gltf_escape");
        Write(tmp / "escape.bin", bin);
        bad = g;
        bad["buffers"][0]["uri"] = "../escape.bin";
        Write(tmp / "gltf_escape" / "character.gltf", bad.dump());
        bad["buffers"][0]["uri"] = "missing.bin";
        Write(tmp / "gltf_escape" / "missing_buffer.gltf", bad.dump());
      }
      Write(tmp / "empty.ply", "ply\nformat ascii 1.0\nelement vertex 0\nend_header\n");
      Write(tmp / "no_faces.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n0 0 0\n10 0 0\n0 10 0\n");
      // Six triangles on one edge: every edge of the mesh is a non-manifold fin.
      Write(tmp / "fins.obj",
            "v 0 0 0\nv 100 0 0\nv 50 50 0\nv 50 -50 0\nv 50 0 50\nv 50 0 -50\nv 50 30 30\n"
            "v 50 -30 -30\nf 1 2 3\nf 1 2 4\nf 1 2 5\nf 1 2 6\nf 1 2 7\nf 1 2 8\n");
      {  // the face 1 km wide: millimetre coordinates times 1e6
        facerig::Mesh m = facerig::ReadMesh((tmp / "face.ply").string());
        m.V *= 1e6;
        facerig::WriteMesh((tmp / "km_wide.ply").string(), m);
      }
      Write(tmp / "plane.obj", PlaneObj());
      {
        const facerig::Mesh plane = facerig::ReadMesh((tmp / "plane.obj").string());
        facerig::WriteFeatures((tmp / "features_collinear.json").string(),
                               facerig::MakeFeatures(plane, {0, 3, 7, 11, 15, 19}));
      }
      WriteStereoFolder(tmp / "stereo_mismatch", {64, 48}, {64, 40}, true);
      WriteStereoFolder(tmp / "stereo_no_k2", {64, 48}, {64, 48}, false);
      // Takes for `facerig track`.
      fs::create_directories(tmp / "take_empty");
      Write(tmp / "take_empty" / "notes.txt", "no frames here");
      fs::create_directories(tmp / "take_mixed");
      fs::copy_file(tmp / "face.ply", tmp / "take_mixed" / "f0000.ply");
      fs::copy(tmp / "stereo_mismatch", tmp / "take_mixed" / "f0001", fs::copy_options::recursive);
      fs::create_directories(tmp / "take_truncated");
      fs::copy_file(tmp / "face.ply", tmp / "take_truncated" / "f0000.ply");
      fs::copy_file(tmp / "truncated.ply", tmp / "take_truncated" / "f0001.ply");
      fs::create_directories(tmp / "take_km");
      fs::copy_file(tmp / "km_wide.ply", tmp / "take_km" / "f0000.ply");
      fs::create_directories(tmp / "take_plane");
      fs::copy_file(tmp / "plane.obj", tmp / "take_plane" / "f0000.obj");
      // Training shapes for `fit --train` / `eval --train`.
      {
        auto folder = [&](const std::string& name, const std::vector<fs::path>& files) {
          fs::create_directories(tmp / name);
          for (size_t i = 0; i < files.size(); ++i)
            fs::copy_file(files[i], tmp / name / ("s" + std::to_string(i) + files[i].extension().string()));
        };
        const fs::path jaw = tmp / "synth" / "expressions" / "jaw_open.ply";
        facerig::Mesh m = facerig::ReadMesh(jaw.string());
        {  // the writers refuse NaN: an OBJ by hand, vertex 5 with a NaN coordinate
          std::ofstream obj(tmp / "jaw_nan.obj");
          for (int v = 0; v < m.num_vertices(); ++v)
            obj << "v " << m.V(v, 0) << " " << (v == 5 ? "nan" : std::to_string(m.V(v, 1))) << " "
                << m.V(v, 2) << "\n";
          for (int f = 0; f < m.num_faces(); ++f)
            obj << "f " << m.F(f, 0) + 1 << " " << m.F(f, 1) + 1 << " " << m.F(f, 2) + 1 << "\n";
        }
        m.V *= 10.0;  // centimetre shapes read as millimetres would be ten times too large
        facerig::WriteMesh((tmp / "jaw_x10.ply").string(), m);
        folder("train_one", {jaw});
        folder("train_other_topology", {jaw, tmp / "frames_other_topology" / "f0.obj"});
        folder("train_nan", {jaw, tmp / "jaw_nan.obj"});
        folder("train_other_units", {jaw, tmp / "jaw_x10.ply"});
        folder("train_ok", {jaw, tmp / "face.ply"});
        fs::remove(tmp / "jaw_nan.obj");
        fs::remove(tmp / "jaw_x10.ply");
        const nlohmann::json run = {
            {"format", "facerig.pipeline"},
            {"version", 1},
            {"actor", {{"mesh", "synth/neutral.ply"}, {"landmarks", "synth/landmarks_gt.json"}}},
            {"stages", {{"fit", {{"train", "no_such_rom"}}}}}};
        Write(tmp / "run_train_missing.json", run.dump());
      }
      // Chunk motions for `facerig motion-join`.
      const std::string frame0 =
          R"({"name":"f0","positions":[[0,0,0]]})";
      Write(tmp / "motion_a.json", R"({"format":"facerig.motion","version":1,"units":"mm",)"
                                   R"("features":1,"ids":[3],"frames":[)" + frame0 + "]}");
      Write(tmp / "motion_other_ids.json",
            R"({"format":"facerig.motion","version":1,"units":"mm","features":1,"ids":[4],)"
            R"("frames":[{"name":"f1","positions":[[0,0,0]]}]})");
      // Batch manifests: one fault each, paths relative to the fixture folder.
      const auto manifest = [&](const std::string& name, const std::string& actor,
                                const std::string& rest) {
        Write(tmp / name, R"({"format":"facerig.batch","version":1,"actors":[)" + actor + "]" +
                              rest + "}");
      };
      const std::string take = R"("takes":[{"name":"t1","frames":"take_truncated"}])";
      manifest("batch_name_path.json", R"({"name":"../x","neutral":"face.ply",)" + take + "}", "");
      manifest("batch_twice.json",
               R"({"name":"a","neutral":"face.ply",)" + take + R"(},{"name":"a","neutral":"face.ply",)" + take + "}", "");
      manifest("batch_no_neutral.json", R"({"name":"a","neutral":"no_such.ply",)" + take + "}", "");
      manifest("batch_neutral_and_capture.json",
               R"({"name":"a","neutral":"face.ply","capture":{"stereo":"stereo_no_k2"},)" + take + "}", "");
      manifest("batch_unknown_key.json", R"({"name":"a","neutral":"face.ply","take":[],)" + take + "}", "");
      manifest("batch_not_a_flag.json", R"({"name":"a","neutral":"face.ply",)" + take + "}",
               R"(,"options":{"sample":{"cuont":40}})");
      manifest("batch_reserved_flag.json", R"({"name":"a","neutral":"face.ply",)" + take + "}",
               R"(,"options":{"track":{"out":"x.json"}})");
      manifest("batch_chunk_zero.json", R"({"name":"a","neutral":"face.ply",)" + take + "}",
               R"(,"options":{"track":{"chunk_frames":0}})");
      manifest("batch_empty_take.json",
               R"({"name":"a","neutral":"face.ply","takes":[{"name":"t","frames":"take_empty"}]})", "");
      Write(tmp / "batch_other_format.json", R"({"format":"facerig.pipeline","version":1})");
      fs::create_directories(tmp / "folder.ply");
      Write(tmp / "complete", stamp);
      fs::remove_all(ready);
      fs::rename(tmp, ready);
    }
    ::flock(lock, LOCK_UN);
    ::close(lock);
    return ready;
  }();
  return dir;
}

struct Case {
  std::string name;
  std::string command;  // the facerig command (first word of the error line)
  std::string args;     // {F}: the fixture folder, {O}: the output (inside the case folder), {C}: the case folder
  std::string output;   // the output's file name (or folder name)
  std::string expect;   // a phrase the error line must contain (case-sensitive)
};

std::ostream& operator<<(std::ostream& os, const Case& c) { return os << c.name; }

std::string Expand(std::string s, const std::string& key, const std::string& value) {
  for (size_t at; (at = s.find(key)) != std::string::npos;) s.replace(at, key.size(), value);
  return s;
}

const std::vector<Case>& Catalogue() {
  static const std::vector<Case> cases = {
      // Files that are not there, not files, or not what the option expects.
      {"MissingMesh", "clean", "--in {F}/no_such.ply --out {O}", "out.ply", "no_such.ply"},
      {"MissingFeatures", "fit", "--in {F}/face.ply --features {F}/no_such.json --out {O}", "out.rig", "no_such.json"},
      {"MissingRig", "reconstruct", "--rig {F}/no_such.rig --motion {F}/synth/expressions --out {O}", "out", "no_such.rig"},
      {"MissingCaptureFolder", "capture", "--stereo {F}/no_such --out {O}", "out.ply", "no_such"},
      {"FolderAsMesh", "clean", "--in {F}/folder.ply --out {O}", "out.ply", "folder.ply"},
      {"JsonAsMeshExtension", "clean", "--in {F}/features.json --out {O}", "out.ply", "unknown format"},
      {"JsonInsidePly", "landmarks", "--in {F}/json_as.ply --out {O}", "out.json", "json_as.ply"},
      {"MeshAsFeatures", "segment", "--in {F}/face.ply --features {F}/face.ply --out {O}", "out.json", "face.ply"},
      {"FeaturesAsRig", "reconstruct", "--rig {F}/features.json --motion {F}/synth/expressions --out {O}", "out", "features.json"},
      // Broken meshes.
      {"TruncatedBinaryPly", "clean", "--in {F}/truncated.ply --out {O}", "out.ply", "truncated.ply"},
      {"NanVertex", "clean", "--in {F}/nan.obj --out {O}", "out.ply", "non-finite"},
      {"InfVertex", "landmarks", "--in {F}/inf.ply --out {O}", "out.json", "non-finite"},
      {"FaceIndexOutOfRange", "clean", "--in {F}/index_out_of_range.obj --out {O}", "out.ply", "index_out_of_range.obj:4"},
      {"GltfTruncatedGlb", "clean", "--in {F}/gltf_truncated.glb --out {O}", "out.ply", "gltf_truncated.glb"},
      {"GltfAccessorPastItsView", "clean", "--in {F}/gltf_bad_accessor.glb --out {O}", "out.ply", "reads past the end"},
      {"GltfIndexOutOfRange", "landmarks", "--in {F}/gltf_index_out_of_range.glb --out {O}", "out.json", "index 7 is out of range"},
      {"GltfBufferEscapesFolder", "clean", "--in {F}/gltf_escape/character.gltf --out {O}", "out.ply", "outside the glTF's folder"},
      {"GltfMissingBuffer", "clean", "--in {F}/gltf_escape/missing_buffer.gltf --out {O}", "out.ply", "File not found : missing.bin"},
      {"GltfNoSuchMesh", "fit", "--in {F}/tri.glb --mesh head --features {F}/features.json --out {O}", "out.rig", "no node or mesh is named 'head'"},
      {"GltfWriteAsMesh", "clean", "--in {F}/face.ply --out {O}", "out.glb", "cannot write mesh"},
      {"OntoNeedsGltfRun", "run", "--config {F}/run_onto_ply.json --out {O}", "out", "needs a .glb or .gltf"},
      {"OntoUnknownMode", "run", "--config {F}/run_onto_mode.json --out {O}", "out", "target.onto"},
      {"OntoRigNotFittedOnCharacter", "retarget", "--source-rig {F}/face.rig --target-rig {F}/face.rig --motion {F}/synth/expressions --onto {F}/tri.glb --out {O}", "out.glb", "the target rig has"},
      {"EmptyMesh", "clean", "--in {F}/empty.ply --out {O}", "out.ply", "empty.ply"},
      {"AllNonManifoldFins", "clean", "--in {F}/fins.obj --out {O}", "out.ply", "non-manifold"},
      {"NoFacesClean", "clean", "--in {F}/no_faces.ply --out {O}", "out.ply", "no faces"},
      {"NoFacesLandmarks", "landmarks", "--in {F}/no_faces.ply --out {O}", "out.json", "no faces"},
      {"FaceOneKilometreWide", "clean", "--in {F}/km_wide.ply --out {O}", "out.ply", "mm across"},
      {"WrongUnitsForLandmarks", "landmarks", "--in {F}/face.ply --units m --out {O}", "out.json", "mm across"},
      // Broken or mismatched JSON.
      {"WrongJsonFormat", "segment", "--in {F}/face.ply --features {F}/features_wrong_format.json --out {O}", "out.json", "facerig.features"},
      {"WrongJsonVersion", "segment", "--in {F}/face.ply --features {F}/features_v2.json --out {O}", "out.json", "version"},
      {"MalformedJson", "segment", "--in {F}/face.ply --features {F}/features_malformed.json --out {O}", "out.json", "features_malformed.json"},
      {"NonNumericFeaturePosition", "fit", "--in {F}/face.ply --features {F}/features_nan.json --out {O}", "out.rig", "features_nan.json"},
      {"FeatureVertexNotAnInt", "segment", "--in {F}/face.ply --features {F}/features_vertex_huge.json --out {O}", "out.json", "expected an integer"},
      {"FeatureVertexWrapsAround", "fit", "--in {F}/face.ply --features {F}/features_vertex_wraps.json --out {O}", "out.rig", "expected an integer"},
      {"FeaturePastTheMesh", "segment", "--in {F}/face.ply --features {F}/features_past_mesh.json --out {O}", "out.json", "out of range"},
      {"DuplicateFeatureVertex", "fit", "--in {F}/face.ply --features {F}/features_duplicate.json --out {O}", "out.rig", "twice"},
      {"DuplicateFeatureId", "segment", "--in {F}/face.ply --features {F}/features_duplicate_id.json --out {O}", "out.json", "repeated"},
      {"CollinearFeatures", "fit", "--in {F}/plane.obj --features {F}/features_collinear.json --out {O}", "out.rig", "segmentation"},
      {"FeaturesOfAnotherMesh", "fit", "--in {F}/synth/expressions/jaw_open.ply --features {F}/features.json --out {O}", "out.rig", "checksum"},
      {"SegmentsWithOtherFeatures", "fit", "--in {F}/plane.obj --features {F}/features_collinear.json --segments {F}/segments.json --out {O}", "out.rig", "segments.json"},
      // Rigs and motion.
      {"TruncatedRig", "reconstruct", "--rig {F}/truncated.rig --motion {F}/synth/expressions --out {O}", "out", "truncated.rig"},
      {"MotionFramesOfAnotherTopology", "reconstruct", "--rig {F}/face.rig --motion {F}/frames_other_topology --out {O}", "out", "vertices"},
      {"MotionWithWrongFeatureCount", "reconstruct", "--rig {F}/face.rig --motion {F}/motion_wrong_count.json --out {O}", "out", "features"},
      {"TrainOnOneShape", "fit", "--in {F}/face.ply --features {F}/features.json --train {F}/train_one --out {O}", "out.rig", "at least 2"},
      {"TrainShapesOfAnotherTopology", "fit", "--in {F}/face.ply --features {F}/features.json --train {F}/train_other_topology --out {O}", "out.rig", "vertices"},
      {"TrainShapeWithNan", "fit", "--in {F}/face.ply --features {F}/features.json --train {F}/train_nan --out {O}", "out.rig", "non-finite"},
      {"TrainShapesInOtherUnits", "fit", "--in {F}/face.ply --features {F}/features.json --train {F}/train_other_units --out {O}", "out.rig", "size of the rig's mesh"},
      {"TrainDenseMethod", "fit", "--in {F}/face.ply --features {F}/features.json --method biharmonic --train {F}/train_ok --out {O}", "out.rig", "at most 8"},
      {"TrainFolderMissing", "fit", "--in {F}/face.ply --features {F}/features.json --train {F}/no_such_folder --out {O}", "out.rig", "no_such_folder"},
      {"RunTrainFolderMissing", "run", "--config {F}/run_train_missing.json --out {O}", "out", "stages.fit.train"},
      {"EvalTrainOnOneShape", "eval", "--rig {F}/face.rig --train {F}/train_one --heatmap {O}", "heat.png", "at least 2"},
      {"EvalTrainOtherTopology", "eval", "--rig {F}/face.rig --train {F}/train_other_topology --heatmap {O}", "heat.png", "vertices"},
      {"EvalTruthOfAnotherTopology", "eval", "--rig {F}/face.rig --truth {F}/frames_other_topology --heatmap {O}", "heat.png", "vertices"},
      // Names inside files that would choose a path (absolute, "..", separator, NUL, empty).
      {"MotionFrameAbsoluteReconstruct", "reconstruct", "--rig {F}/face.rig --motion {F}/motion_name_absolute.json --out {O}", "out", "holds a path separator"},
      {"MotionFrameDotDotReconstruct", "reconstruct", "--rig {F}/face.rig --motion {F}/motion_name_dotdot.json --out {O}", "out", "holds a path separator"},
      {"MotionFrameSeparatorReconstruct", "reconstruct", "--rig {F}/face.rig --motion {F}/motion_name_separator.json --out {O}", "out", "holds a path separator"},
      {"MotionFrameNulReconstruct", "reconstruct", "--rig {F}/face.rig --motion {F}/motion_name_nul.json --out {O}", "out", "control character 0x00"},
      {"MotionFrameEmptyReconstruct", "reconstruct", "--rig {F}/face.rig --motion {F}/motion_name_empty.json --out {O}", "out", "empty name"},
      {"MotionFrameAbsoluteRetargetToFolder", "retarget", "--source-rig {F}/face.rig --target-rig {F}/face.rig --motion {F}/motion_name_absolute.json --out {O}/", "out", "holds a path separator"},
      {"MotionFrameDotDotRetargetToFolder", "retarget", "--source-rig {F}/face.rig --target-rig {F}/face.rig --motion {F}/motion_name_dotdot.json --out {O}/", "out", "holds a path separator"},
      {"MotionFrameSeparatorRetargetToFolder", "retarget", "--source-rig {F}/face.rig --target-rig {F}/face.rig --motion {F}/motion_name_separator.json --out {O}/", "out", "holds a path separator"},
      {"MotionFrameNulRetargetToFolder", "retarget", "--source-rig {F}/face.rig --target-rig {F}/face.rig --motion {F}/motion_name_nul.json --out {O}/", "out", "control character 0x00"},
      {"MotionFrameEmptyRetargetToFolder", "retarget", "--source-rig {F}/face.rig --target-rig {F}/face.rig --motion {F}/motion_name_empty.json --out {O}/", "out", "empty name"},
      {"MotionFrameAbsoluteRun", "run", "--config {F}/run_motion_name_absolute.json --out {O}", "out", "holds a path separator"},
      {"MotionFrameDotDotRun", "run", "--config {F}/run_motion_name_dotdot.json --out {O}", "out", "holds a path separator"},
      {"MotionFrameSeparatorRun", "run", "--config {F}/run_motion_name_separator.json --out {O}", "out", "holds a path separator"},
      {"MotionFrameNulRun", "run", "--config {F}/run_motion_name_nul.json --out {O}", "out", "control character 0x00"},
      {"MotionFrameEmptyRun", "run", "--config {F}/run_motion_name_empty.json --out {O}", "out", "empty name"},
      {"BlendFrameAbsoluteRun", "run", "--config {F}/run_blend_name_absolute.json --out {O}", "out", "holds a path separator"},
      {"BlendFrameDotDotRun", "run", "--config {F}/run_blend_name_dotdot.json --out {O}", "out", "holds a path separator"},
      {"BlendFrameSeparatorRun", "run", "--config {F}/run_blend_name_separator.json --out {O}", "out", "holds a path separator"},
      {"BlendFrameNulRun", "run", "--config {F}/run_blend_name_nul.json --out {O}", "out", "control character 0x00"},
      {"BlendFrameEmptyRun", "run", "--config {F}/run_blend_name_empty.json --out {O}", "out", "must be a non-empty string"},
      // Takes.
      {"TrackTakeMissing", "track", "--rig {F}/face.rig --take {F}/no_such_take --out {O}", "motion.json", "take folder not found"},
      {"TrackTakeWithoutFrames", "track", "--rig {F}/face.rig --take {F}/take_empty --out {O}", "motion.json", "take has no frames"},
      {"TrackTakeOfMixedFrames", "track", "--rig {F}/face.rig --take {F}/take_mixed --out {O}", "motion.json", "take mixes"},
      {"TrackTruncatedFrame", "track", "--rig {F}/face.rig --take {F}/take_truncated --out {O} --meshes {O}.meshes --quiet", "motion.json", "frame 'f0001'"},
      {"TrackFrameInAnotherUnit", "track", "--rig {F}/face.rig --take {F}/take_km --out {O}", "motion.json", "mm across"},
      {"TrackFramesNotARange", "track", "--rig {F}/face.rig --take {F}/take_truncated --frames 1-2 --out {O}", "motion.json", "is not FIRST:COUNT"},
      {"TrackFramesPastTheEnd", "track", "--rig {F}/face.rig --take {F}/take_truncated --frames 1:5 --out {O}", "motion.json", "ends after the take's 2 frames"},
      // Chunks for `facerig motion-join`.
      {"MotionJoinOverlappingChunks", "motion-join", "--in {F}/motion_a.json {F}/motion_a.json --out {O}", "motion.json", "frame 'f0' is in two chunks"},
      {"MotionJoinOtherRig", "motion-join", "--in {F}/motion_a.json {F}/motion_other_ids.json --out {O}", "motion.json", "features differ"},
      // Batch manifests (`facerig batch`).
      {"BatchManifestMissing", "batch", "--manifest {F}/no_such_day.json --out {O}", "batch", "does not exist"},
      {"BatchManifestOtherFormat", "batch", "--manifest {F}/batch_other_format.json --out {O}", "batch", "must be \"facerig.batch\""},
      {"BatchActorNameIsAPath", "batch", "--manifest {F}/batch_name_path.json --out {O}", "batch", "actor name \"../x\" holds a path separator"},
      {"BatchActorTwice", "batch", "--manifest {F}/batch_twice.json --out {O}", "batch", "has the name \"a\" twice"},
      {"BatchNeutralMissing", "batch", "--manifest {F}/batch_no_neutral.json --out {O}", "batch", "(\"actors[0].neutral\") does not exist"},
      {"BatchNeutralAndCapture", "batch", "--manifest {F}/batch_neutral_and_capture.json --out {O}", "batch", "needs one of \"neutral\""},
      {"BatchUnknownKey", "batch", "--manifest {F}/batch_unknown_key.json --out {O}", "batch", "\"actors[0].take\" is an unknown key"},
      {"BatchOptionNotAFlag", "batch", "--manifest {F}/batch_not_a_flag.json --out {O}", "batch", "\"options.sample.cuont\" is not a flag of facerig sample"},
      {"BatchOptionSetByTheWorkflow", "batch", "--manifest {F}/batch_reserved_flag.json --out {O}", "batch", "is set by the workflow itself"},
      {"BatchChunkOfNoFrames", "batch", "--manifest {F}/batch_chunk_zero.json --out {O}", "batch", "\"options.track.chunk_frames\" must be an integer"},
      {"BatchTakeWithoutFrames", "batch", "--manifest {F}/batch_empty_take.json --out {O}", "batch", "take has no frames"},
      {"TrackFrameWithoutAFace", "track", "--rig {F}/face.rig --take {F}/take_plane --out {O}", "motion.json", "frame 'f0000'"},
      // Captures.
      {"StereoImagesOfMismatchedSizes", "capture", "--stereo {F}/stereo_mismatch --out {O}", "out.ply", "size"},
      {"CalibrationMissingAMatrix", "capture", "--stereo {F}/stereo_no_k2 --out {O}", "out.ply", "K2"},
      {"PointCloudTooSmall", "capture", "--points {F}/no_faces.ply --out {O}", "out.ply", "points"},
      // Outputs that cannot be written.
      {"CorrespondTargetNotAFace", "correspond", "--source {F}/face.ply --source-features {F}/features.json --source-landmarks {F}/synth/landmarks_gt.json --target {F}/plane.obj --out {O}", "out.json", "face"},
      {"CorrespondTargetMirrored", "correspond", "--source {F}/face.ply --source-features {F}/features.json --source-landmarks {F}/synth/landmarks_gt.json --target {F}/mirrored.ply --target-landmarks {F}/mirrored_lm.json --out {O}", "out.json", "handedness"},
      {"CorrespondTargetTenTimesSmaller", "correspond", "--source {F}/face.ply --source-features {F}/features.json --source-landmarks {F}/synth/landmarks_gt.json --target {F}/small.ply --target-landmarks {F}/small_lm.json --out {O}", "out.json", "--units"},
      {"CorrespondNoLandmarksShared", "correspond", "--source {F}/face.ply --source-features {F}/features.json --source-landmarks {F}/synth/landmarks_gt.json --target {F}/face.ply --target-landmarks {F}/lm_other_names.json --out {O}", "out.json", "landmarks are shared"},
      // Synthetic takes.
      {"SynthTakeNameWithFolder", "synth", "--out {O} --take ../escape", "out", "take name"},
      {"SynthTakeTooFewFrames", "synth", "--out {O} --take t --frames 3", "out", "frame count"},
      {"SynthTakeUnknownCapture", "synth", "--out {O} --take t --captures lidar", "out", "unknown capture"},
      {"SynthTakeCameraScale", "synth", "--out {O} --take t --camera-scale 5", "out", "camera scale"},
      {"SynthTakeSupersample", "synth", "--out {O} --take t --supersample 2", "out", "supersample"},
      {"SynthTakePeakWeight", "synth", "--out {O} --take t --weight 2", "out", "peak weight"},
      {"SynthTakeUnknownExpression", "synth", "--out {O} --take t --expressions wink", "out", "wink"},
      {"OutputFolderMissing", "clean", "--in {F}/face.ply --out {O}", "no/such/folder/out.ply", "does not exist"},
      {"OutputNotWritable", "clean", "--in {F}/face.ply --out /proc/facerig_out.ply", "", "not writable"},
      {"OutputIsAFolder", "fit", "--in {F}/face.ply --features {F}/features.json --out {F}/folder.ply", "", "is a folder"},
      {"PreviewIsTheTexture", "clean", "--in {F}/face.ply --out {O} --preview {C}/out.png", "out.obj", "where the mesh's texture goes"},
      {"ReportFolderMissing", "clean", "--in {F}/face.ply --out {O} --report {F}/no/such/report.json", "out.ply", "does not exist"},
  };
  return cases;
}

class BadInput : public ::testing::TestWithParam<Case> {};

TEST_P(BadInput, OneErrorLineNoOutput) {
  const Case& c = GetParam();
  const fs::path fixture = Fixture();
  const fs::path dir = fs::path(FACERIG_TEST_TMP) / "bad_inputs" / "cases" / c.name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path output = dir / c.output;
  std::string args = Expand(c.args, "{F}", fixture.string());
  args = Expand(args, "{O}", output.string());
  args = Expand(args, "{C}", dir.string());
  const Result r = RunFacerig(c.command + " " + args, dir / "stderr.txt");
  EXPECT_EQ(r.exit_code, 1) << "facerig " << c.command << " " << args << "\n" << r.err;
  int lines = 0;
  for (char ch : r.err) lines += ch == '\n';
  EXPECT_EQ(lines, 1) << r.err;
  const std::string prefix = "facerig " + c.command + ": error: ";
  EXPECT_EQ(r.err.rfind(prefix, 0), 0u) << r.err;
  EXPECT_NE(r.err.find(c.expect), std::string::npos)
      << "the error should name '" << c.expect << "': " << r.err;
  // Nothing written: not the output, no temporary beside it, nothing else in the case folder.
  if (!c.output.empty()) {
    EXPECT_FALSE(fs::exists(output)) << output;
  }
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.path().filename() == "stderr.txt") continue;
    ADD_FAILURE() << "left behind: " << e.path();
  }
  EXPECT_FALSE(fs::exists("/proc/facerig_out.ply"));
  // Nothing outside the case folder either (names in files that would choose a path).
  for (const auto& p : EscapedFiles(dir)) ADD_FAILURE() << "written outside the output folder: " << p;
}

INSTANTIATE_TEST_SUITE_P(Catalogue, BadInput, ::testing::ValuesIn(Catalogue()),
                         [](const ::testing::TestParamInfo<Case>& info) { return info.param.name; });

// The same stages twice on the same input give byte-identical files (determinism). Each run
// writes into its own folder under the same file names (reports name their outputs).
TEST(Determinism, StagesGiveIdenticalBytes) {
  const fs::path fixture = Fixture();
  const fs::path root = fs::path(FACERIG_TEST_TMP) / "bad_inputs" / "determinism";
  fs::remove_all(root);
  const std::string f = fixture.string();
  const std::string first = (root / "run").string(), second = (root / "run_again").string();
  for (const std::string& d : {first, second}) {
    fs::create_directories(d);
    const fs::path io = fs::path(d) / "stderr.txt";
    const std::vector<std::string> stages = {
          "clean --in " + f + "/face.ply --out {D}/clean.ply --report {D}/clean.json",
          "landmarks --in {D}/clean.ply --out {D}/lm.json",
          "sample --in {D}/clean.ply --landmarks {D}/lm.json --out {D}/features.json --count 120",
          "segment --in {D}/clean.ply --features {D}/features.json --out {D}/segments.json",
          "fit --in {D}/clean.ply --features {D}/features.json --segments {D}/segments.json "
          "--out {D}/face.rig",
          "reconstruct --rig {D}/face.rig --motion " + f + "/synth/expressions --out {D}/rec"};
    for (const std::string& args : stages) {
      const std::string expanded = Expand(args, "{D}", d);
      ASSERT_EQ(RunFacerig(expanded, io).exit_code, 0) << expanded << "\n" << Slurp(io);
    }
  }
  for (const std::string name : {"clean.ply", "clean.json", "lm.json", "features.json",
                                 "segments.json", "face.rig", "rec/jaw_open.ply"}) {
    std::string a = Slurp(fs::path(first) / name), b = Slurp(fs::path(second) / name);
    EXPECT_FALSE(a.empty()) << name;
    if (name == "clean.json") b = Expand(b, second, first);  // the report names its output
    EXPECT_TRUE(a == b) << name << " differs between two runs";
  }
}

}  // namespace
