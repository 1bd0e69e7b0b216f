// `facerig run --config pipeline.json` end to end on small synthetic faces, and the pipeline
// file's errors (one line, exit 1, no report.json).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/test_dir.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct Result {
  int exit_code = -1;
  std::string out, err;
};

std::string Slurp(const fs::path& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A folder of its own per test (ctest runs them in parallel processes).
fs::path TempDir() {
  return FreshTestDir(fs::path("cli") /
                      ("run_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name())));
}

Result Facerig(const fs::path& dir, const std::string& args) {
  static int calls = 0;
  const std::string stem = (dir / ("call" + std::to_string(++calls))).string();
  const std::string cmd = std::string(FACERIG_BINARY) + " " + args + " >" + stem + ".out 2>" +
                          stem + ".err </dev/null";
  const int status = std::system(cmd.c_str());
  Result r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = Slurp(stem + ".out");
  r.err = Slurp(stem + ".err");
  return r;
}

int Lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// Actor (identity 0, ~8000 vertices) and target (identity 3, ~9000) with two expressions.
void Synth(const fs::path& dir) {
  const std::string common = " --no-captures --no-obj --texture-size 256 --expressions jaw_open,smile_l";
  ASSERT_EQ(Facerig(dir, "synth --out " + (dir / "a").string() + " --resolution 8000" + common).exit_code, 0);
  ASSERT_EQ(Facerig(dir, "synth --out " + (dir / "b").string() + " --identity-index 3 --resolution 9000" +
                             common).exit_code, 0);
}

json BaseConfig() {
  json frames = json::array();
  for (const char* shape : {"smile_l", "jaw_open"})
    for (double w : {0.5, 1.0})
      frames.push_back({{"name", std::string(shape) + "_" + std::to_string(static_cast<int>(w * 10))},
                        {"weights", {{shape, w}}}});
  frames.push_back({{"name", "mix"}, {"weights", {{"smile_l", 0.5}, {"jaw_open", 0.5}}}});
  return {{"format", "facerig.pipeline"},
          {"version", 1},
          {"out", "out"},
          {"actor",
           {{"mesh", "a/neutral.ply"},
            {"landmarks_truth", "a/landmarks_gt.json"},
            {"motion", {{"shapes", "a/expressions"}, {"frames", frames}}}}},
          {"target",
           {{"mesh", "b/neutral.ply"},
            {"landmarks_truth", "b/landmarks_gt.json"},
            {"truth", {{"shapes", "b/expressions"}}}}},
          {"stages", {{"landmarks", {{"dlib", false}}}, {"sample", {{"count", 150}}}}}};
}

void WriteJson(const fs::path& p, const json& j) { std::ofstream(p) << j.dump(2); }

const json* Stage(const json& report, const std::string& name) {
  for (const auto& s : report["stages"])
    if (s["stage"] == name) return &s;
  return nullptr;
}

TEST(Run, BlendshapeSequenceEndToEnd) {
  const fs::path dir = TempDir();
  Synth(dir);
  if (HasFatalFailure()) return;
  WriteJson(dir / "pipeline.json", BaseConfig());
  // Relative paths are relative to the file's folder, not the working directory.
  const Result r = Facerig(dir, "run --quiet --config " + (dir / "pipeline.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  const fs::path out = dir / "out";
  for (const char* f :
       {"actor/clean.ply", "actor/clean_report.json", "actor/clean_preview.png", "actor/landmarks.json",
        "actor/landmarks.png", "actor/features.json", "actor/segments.json", "actor/actor.rig",
        "actor/eval.json", "actor/heatmap.png", "target/clean.ply", "target/landmarks.json",
        "target/features.json", "target/correspond.json", "target/target.rig", "motion.json",
        "animation.glb", "actor.glb", "report.json", "report.md", "report.html", "retarget.png"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
    if (fs::exists(out / f)) {
      EXPECT_GT(fs::file_size(out / f), 100u) << f;
    }
  }
  EXPECT_FALSE(fs::exists(out / "actor/scan.ply"));  // not a captured actor
  const json report = json::parse(Slurp(out / "report.json"));
  EXPECT_EQ(report["format"], "facerig.report");
  EXPECT_EQ(report["version"], 1);
  for (const auto& s : report["stages"]) EXPECT_GE(s["seconds"].get<double>(), 0.0) << s.dump();
  const json* lm = Stage(report, "actor: landmarks");
  ASSERT_NE(lm, nullptr);
  EXPECT_GE((*lm)["found"].get<int>(), 12);
  EXPECT_LT((*lm)["error_vs_truth"]["mean_mm"].get<double>(), 5.0);
  const json* sample = Stage(report, "actor: sample");
  ASSERT_NE(sample, nullptr);
  EXPECT_EQ((*sample)["features"], 150);
  const json* eval = Stage(report, "actor: eval");
  ASSERT_NE(eval, nullptr);
  EXPECT_EQ((*eval)["frames"], 5);
  EXPECT_LT((*eval)["summary"]["mean_mm"].get<double>(), 0.5);
  const json* corr = Stage(report, "correspond");
  ASSERT_NE(corr, nullptr);
  EXPECT_EQ((*corr)["features_placed"].get<int>(), 150);
  EXPECT_LT((*corr)["residual_mean_mm"].get<double>(), 0.15);
  const json* ret = Stage(report, "retarget + export");
  ASSERT_NE(ret, nullptr);
  EXPECT_EQ((*ret)["frames"], 5);
  const double mean = (*ret)["error_vs_truth_mm"]["mean_mm"], p95 = (*ret)["error_vs_truth_mm"]["p95_mm"];
  std::printf("run: retarget error vs truth mean %.3f mm, p95 %.3f mm; rig eval mean %.3f mm\n", mean,
              p95, (*eval)["summary"]["mean_mm"].get<double>());
  EXPECT_GT(mean, 0.0);
  EXPECT_LT(mean, 0.5);
  EXPECT_LE(mean, p95);
  // motion.json: the actor's feature motion, named frames.
  const json motion = json::parse(Slurp(out / "motion.json"));
  EXPECT_EQ(motion["format"], "facerig.motion");
  // report.md has both tables and the retarget error.
  const std::string md = Slurp(out / "report.md");
  EXPECT_NE(md.find("| retarget + export |"), std::string::npos) << md;
  EXPECT_NE(md.find("error_vs_truth_mm"), std::string::npos) << md;
  EXPECT_TRUE(report.contains("viewer"));

  // --out overrides "out"; the same file, a facerig.motion JSON as motion, no viewer.
  json j = BaseConfig();
  j["actor"]["motion"] = (out / "motion.json").string();
  j["target"].erase("truth");
  j["stages"]["viewer"] = false;
  j["stages"]["retarget"] = {{"transfer", "direct"}, {"as", "morphs"}};
  WriteJson(dir / "json_motion.json", j);
  const Result r2 = Facerig(dir, "run --quiet --config " + (dir / "json_motion.json").string() +
                                     " --out " + (dir / "out2").string());
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_TRUE(fs::exists(dir / "out2" / "animation.glb"));
  EXPECT_FALSE(fs::exists(dir / "out2" / "report.html"));
  EXPECT_FALSE(fs::exists(dir / "out2" / "actor" / "eval.json"));  // no motion meshes: no truth
  const json report2 = json::parse(Slurp(dir / "out2" / "report.json"));
  EXPECT_EQ((*Stage(report2, "retarget + export"))["as"], "morphs");
}

// Motion as a folder of actor meshes, truth as a folder of target meshes named alike.
TEST(Run, MeshFolderMotionWithTruthFolder) {
  const fs::path dir = TempDir();
  Synth(dir);
  if (HasFatalFailure()) return;
  json j = BaseConfig();
  j["actor"]["motion"] = "a/expressions";
  j["target"]["truth"] = "b/expressions";
  j["stages"]["viewer"] = false;
  WriteJson(dir / "pipeline.json", j);
  const Result r = Facerig(dir, "run --quiet --config " + (dir / "pipeline.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json report = json::parse(Slurp(dir / "out" / "report.json"));
  const json* ret = Stage(report, "retarget + export");
  ASSERT_NE(ret, nullptr);
  EXPECT_EQ((*ret)["frames"], 2);
  EXPECT_LT((*ret)["error_vs_truth_mm"]["mean_mm"].get<double>(), 0.5);
  const json eval = json::parse(Slurp(dir / "out" / "actor" / "eval.json"));
  ASSERT_EQ(eval["frames"].size(), 2u);
  EXPECT_EQ(eval["frames"][0]["name"], "jaw_open");
  // The exported target as a glTF character of its own, retargeted onto and given back.
  fs::copy_file(dir / "out" / "animation.glb", dir / "character.glb");
  j["out"] = "onto";
  j["target"] = {{"mesh", "character.glb"}, {"onto", true}};
  WriteJson(dir / "onto.json", j);
  const Result o = Facerig(dir, "run --quiet --config " + (dir / "onto.json").string());
  ASSERT_EQ(o.exit_code, 0) << o.err;
  const json onto_report = json::parse(Slurp(dir / "onto" / "report.json"));
  const json* onto = Stage(onto_report, "retarget onto the character");
  ASSERT_NE(onto, nullptr);
  EXPECT_EQ((*onto)["morph_targets"], 2);
  EXPECT_TRUE(fs::exists(dir / "onto" / "character_animated.glb"));
}

// Motion as a take (`"motion": {"take", "truth"}`): the actor's rig tracks the take's re-meshed
// frames (head moving), scored against take.json; the target's truth takes the take's weights,
// and the glTFs carry the head pose.
TEST(Run, TakeIsTrackedAndScoredAgainstItsTruth) {
  const fs::path dir = TempDir();
  Synth(dir);
  if (HasFatalFailure()) return;
  ASSERT_EQ(Facerig(dir, "synth --out " + dir.string() +
                             " --take t --frames 12 --resolution 8000 --texture-size 256 --captures none "
                             "--expressions jaw_open,smile_l")
                .exit_code,
            0);
  json j = BaseConfig();
  j["actor"] = {{"mesh", "takes/t/neutral.ply"},
                {"motion", {{"take", "takes/t/meshes"}, {"truth", "takes/t/take.json"}}}};
  j["stages"]["viewer"] = false;
  WriteJson(dir / "pipeline.json", j);
  const Result r = Facerig(dir, "run --quiet --config " + (dir / "pipeline.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path out = dir / "out";
  for (const char* f : {"motion.json", "actor/track_report.json", "actor/track.png", "actor/eval.json",
                        "animation.glb", "actor.glb"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const json report = json::parse(Slurp(out / "report.json"));
  const json* track = Stage(report, "actor: track");
  ASSERT_NE(track, nullptr);
  EXPECT_EQ((*track)["frames"], 12);
  EXPECT_EQ((*track)["frame_kind"], "mesh");
  const json& e = (*track)["error_vs_truth_mm"];
  const double mean = e["features_moving"]["mean_mm"], rest = e["features_left_at_rest"]["mean_mm"];
  std::printf("run take: moving features %.3f mm (left at rest %.3f), pose %.3f deg %.3f mm, "
              "surface %.3f mm (exact features %.3f)\n",
              mean, rest, e["head_pose"]["max_deg"].get<double>(), e["head_pose"]["max_mm"].get<double>(),
              e["surface_tracked"]["mean_mm"].get<double>(), e["surface_exact_features"]["mean_mm"].get<double>());
  // Bounds a little above what the tracker measures here (an open jaw is only partly tracked,
  // docs/method/track.md); the head pose meets its target.
  EXPECT_GT(e["features_moving"]["count"].get<int>(), 0);
  EXPECT_LE(mean, 7.6);
  EXPECT_LE(mean, 0.85 * rest);
  EXPECT_LE(e["head_pose"]["max_deg"].get<double>(), 0.3);
  EXPECT_LE(e["head_pose"]["max_mm"].get<double>(), 0.3);
  const json motion = json::parse(Slurp(out / "motion.json"));
  ASSERT_EQ(motion["frames"].size(), 12u);
  EXPECT_TRUE(motion["frames"][3].contains("head_pose"));
  const json* ret = Stage(report, "retarget + export");
  ASSERT_NE(ret, nullptr);
  EXPECT_TRUE((*ret)["head_pose"].get<bool>());
  EXPECT_LT((*ret)["error_vs_truth_mm"]["mean_mm"].get<double>(), 1.2);
  const json* eval = Stage(report, "actor: eval");
  ASSERT_NE(eval, nullptr);
  EXPECT_EQ((*eval)["frames"], 12);

  // A truth of other frames, and a captured actor with a truth: one error line, before any stage.
  ASSERT_EQ(Facerig(dir, "synth --out " + dir.string() +
                             " --take short --frames 8 --resolution 8000 --texture-size 256 --captures none")
                .exit_code,
            0);
  fs::create_directories(dir / "captures");
  std::vector<std::pair<json, std::string>> bad;
  json b = j;
  b["actor"]["motion"]["truth"] = "takes/short/take.json";
  bad.push_back({b, "take frame 'f0008' has no truth"});
  b = j;
  b["actor"].erase("mesh");
  b["actor"]["capture"] = {{"structured_light", "captures"}};
  bad.push_back({b, "\"actor.motion.truth\""});
  b = j;
  b["actor"]["motion"]["take"] = "a";  // the actor's dataset: a folder of other files
  b["actor"]["motion"].erase("truth");
  bad.push_back({b, "take"});
  for (size_t i = 0; i < bad.size(); ++i) {
    bad[i].first["out"] = "bad_" + std::to_string(i);
    WriteJson(dir / "bad.json", bad[i].first);
    const Result e1 = Facerig(dir, "run --config " + (dir / "bad.json").string());
    EXPECT_EQ(e1.exit_code, 1) << i << ": " << e1.err;
    EXPECT_EQ(Lines(e1.err), 1) << i << ": " << e1.err;
    EXPECT_NE(e1.err.find(bad[i].second), std::string::npos) << i << ": " << e1.err;
    EXPECT_FALSE(fs::exists(dir / ("bad_" + std::to_string(i)) / "report.json")) << i;
  }
}

// Bad pipeline files: exit 1, one line naming the problem, no report.json.
TEST(Run, BadConfigsGiveOneErrorLine) {
  const fs::path dir = TempDir();
  Synth(dir);
  if (HasFatalFailure()) return;
  fs::create_directories(dir / "captures");
  struct Case {
    std::string name;
    json config;
    std::string expect;  // in the message
  };
  std::vector<Case> cases;
  json j = BaseConfig();
  j["format"] = "facerig.rig";
  cases.push_back({"wrong_format", j, "\"format\""});
  j = BaseConfig();
  j["version"] = 2;
  cases.push_back({"wrong_version", j, "\"version\" is 2"});
  j = BaseConfig();
  j["stages"]["sample"]["cuont"] = 10;
  cases.push_back({"unknown_key", j, "\"stages.sample.cuont\""});
  j = BaseConfig();
  j["actor"]["mesh"] = "a/no_such.ply";
  cases.push_back({"missing_file", j, "no_such.ply"});
  j = BaseConfig();
  j["actor"]["motion"]["frames"][0]["weights"]["frown"] = 1.0;
  cases.push_back({"missing_shape", j, "frown.ply"});
  j = BaseConfig();
  j["actor"].erase("mesh");
  j["actor"]["capture"] = {{"structured_light", "captures"}};
  cases.push_back({"capture_with_mesh_motion", j, "captured actor"});
  j = BaseConfig();
  j["stages"]["fit"] = {{"method", "bezier9"}};
  cases.push_back({"unknown_fit_method", j, "bezier9"});
  j = BaseConfig();
  j["target"]["truth"] = "a";  // a folder without frames of the motion's names
  cases.push_back({"truth_without_frames", j, "smile_l_5"});
  for (const auto& c : cases) {
    const fs::path cfg = dir / (c.name + ".json");
    json config = c.config;
    config["out"] = "out_" + c.name;
    WriteJson(cfg, config);
    const Result r = Facerig(dir, "run --config " + cfg.string());
    EXPECT_EQ(r.exit_code, 1) << c.name << ": " << r.err;
    EXPECT_EQ(Lines(r.err), 1) << c.name << ": " << r.err;
    EXPECT_EQ(r.err.rfind("facerig run: error: ", 0), 0u) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.name << ": " << r.err;
    EXPECT_FALSE(fs::exists(dir / ("out_" + c.name) / "report.json")) << c.name;
  }
  // Not JSON at all, and a pipeline file that does not exist.
  std::ofstream(dir / "broken.json") << "{\"format\": \"facerig.pipeline\", ";
  Result r = Facerig(dir, "run --config " + (dir / "broken.json").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(Lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("not valid JSON"), std::string::npos) << r.err;
  r = Facerig(dir, "run --config " + (dir / "nothing.json").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(Lines(r.err), 1) << r.err;
  r = Facerig(dir, "run");  // --config is required: bad usage
  EXPECT_EQ(r.exit_code, 2);
}

}  // namespace

// `facerig demo` (about a minute on the 2-core machine): both captures of the actor are
// reconstructed, cleaned and scored, the rig continues from the cleaned structured-light scan.
TEST(Run, DemoScoresStructuredLightAndStereoScans) {
  const fs::path dir = TempDir();
  const Result r = Facerig(dir, "demo --quiet --out " + (dir / "demo").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json report = json::parse(Slurp(dir / "demo" / "report.json"));
  for (const char* name : {"stereo: capture", "stereo: clean", "scan accuracy",
                           "scan: actor: capture (structured_light)", "scan: actor: fit"})
    ASSERT_NE(Stage(report, name), nullptr) << name;
  for (const char* f : {"stereo/scan.ply", "stereo/clean.ply", "stereo/clean_report.json",
                        "stereo/clean_preview.png", "scan/actor/clean.ply", "scan/actor/actor.rig"})
    EXPECT_TRUE(fs::is_regular_file(dir / "demo" / f)) << f;
  EXPECT_EQ((*Stage(report, "stereo: clean"))["vertices"].get<int>(), 60000);
  const json& acc = *Stage(report, "scan accuracy");
  for (const char* method : {"structured_light", "stereo"}) {
    for (const char* step : {"capture", "clean"}) {
      const json& a = acc[method][step];
      const double median = a["distance_to_truth_mm"]["median"], p95 = a["distance_to_truth_mm"]["p95"],
                   coverage = a["coverage"];
      std::printf("[demo] %-16s %-7s median %.3f mm  p95 %.3f mm  coverage %.1f%%\n", method, step,
                  median, p95, 100 * coverage);
      // The capture targets: structured light median <= 0.3, p95 <= 0.8; stereo <= 0.4, <= 1.2.
      const bool sl = std::string(method) == "structured_light";
      EXPECT_LE(median, sl ? 0.3 : 0.4) << method << " " << step;
      EXPECT_LE(p95, sl ? 0.8 : 1.2) << method << " " << step;
      // Coverage >= 90% of the surface both cameras see, also after cleaning (stereo: 90.5%).
      EXPECT_GE(coverage, 0.90) << method << " " << step;
    }
  }
  // The fiducials detected on the cleaned structured-light scan against the actor's truth
  // (docs/method/landmarks.md).
  const json* lm = Stage(report, "scan: actor: landmarks");
  ASSERT_NE(lm, nullptr);
  const json& err = (*lm)["error_vs_truth"];
  std::printf("[demo] scan landmarks: mean %.2f mm, max %.2f mm\n", err["mean_mm"].get<double>(),
              err["max_mm"].get<double>());
  EXPECT_EQ(err["missing"].get<int>(), 0);
  EXPECT_LE(err["mean_mm"].get<double>(), 1.1);  // target 2 mm on scans
  EXPECT_LE(err["max_mm"].get<double>(), 3.6);   // target 5 mm on scans
  // The take tracked with the rig, the rig on its 30 frames, and the tracked motion retargeted
  // onto the target (tracking error included), as the README's table states them.
  const json& track = (*Stage(report, "actor: track"))["error_vs_truth_mm"];
  const json& eval = (*Stage(report, "actor: eval"))["summary"];
  const json& ret = (*Stage(report, "retarget + export"))["error_vs_truth_mm"];
  std::printf("[demo] track: moving features mean %.3f p95 %.3f mm (left at rest %.3f), head pose "
              "%.3f deg %.3f mm; rig mean %.3f p95 %.3f mm; retarget mean %.3f p95 %.3f mm\n",
              track["features_moving"]["mean_mm"].get<double>(),
              track["features_moving"]["p95_mm"].get<double>(),
              track["features_left_at_rest"]["mean_mm"].get<double>(),
              track["head_pose"]["max_deg"].get<double>(), track["head_pose"]["max_mm"].get<double>(),
              eval["mean_mm"].get<double>(), eval["p95_mm"].get<double>(),
              ret["mean_mm"].get<double>(), ret["p95_mm"].get<double>());
  EXPECT_EQ((*Stage(report, "actor: track"))["frames"].get<int>(), 30);
  EXPECT_LE(track["features_moving"]["mean_mm"].get<double>(), 5.4);
  EXPECT_LE(track["features_moving"]["p95_mm"].get<double>(), 17.0);
  EXPECT_LE(track["features_moving"]["mean_mm"].get<double>(),
            0.8 * track["features_left_at_rest"]["mean_mm"].get<double>());
  EXPECT_LE(track["head_pose"]["max_deg"].get<double>(), 1.3);
  EXPECT_LE(track["head_pose"]["max_mm"].get<double>(), 1.45);
  EXPECT_LE(eval["mean_mm"].get<double>(), 0.05);
  EXPECT_LE(eval["p95_mm"].get<double>(), 0.25);
  EXPECT_LE(ret["mean_mm"].get<double>(), 1.25);
  EXPECT_LE(ret["p95_mm"].get<double>(), 5.5);
}
