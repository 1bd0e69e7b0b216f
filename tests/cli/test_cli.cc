// End-to-end tests of the `facerig` command: exit codes, the one-line error of docs/pipeline.md,
// and that a failed command leaves no output file.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/test_dir.h"
#include "rig/rig.h"
#include "rig/weight_matrix.h"

namespace fs = std::filesystem;

namespace {

struct Result {
  int exit_code = -1;
  std::string out;
  std::string err;
};

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

fs::path TempDir(const std::string& name) { return FreshTestDir(fs::path("cli") / name); }

Result RunFacerig(const std::string& args) {
  // ctest runs tests in parallel processes: every call gets its own capture files.
  static int calls = 0;
  const fs::path dir = fs::path(FACERIG_TEST_TMP) / "cli" / "io";
  fs::create_directories(dir);
  const std::string stem =
      std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
      std::to_string(++calls);
  const std::string out = (dir / (stem + ".out")).string(), err = (dir / (stem + ".err")).string();
  const std::string cmd =
      std::string(FACERIG_BINARY) + " " + args + " >" + out + " 2>" + err + " </dev/null";
  const int status = std::system(cmd.c_str());
  Result r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = Slurp(out);
  r.err = Slurp(err);
  return r;
}

int Lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

void Write(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

TEST(Cli, HelpAndVersion) {
  Result r = RunFacerig("--help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("info"), std::string::npos);
  r = RunFacerig("--version");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out, std::string("facerig ") + FACERIG_VERSION + "\n");
  r = RunFacerig("info --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("file"), std::string::npos);
}

TEST(Cli, BadUsageExitsTwo) {
  EXPECT_EQ(RunFacerig("").exit_code, 2);
  EXPECT_EQ(RunFacerig("no-such-command").exit_code, 2);
  const Result r = RunFacerig("info");  // missing the required file
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(Lines(r.err), 1);
  EXPECT_EQ(r.err.rfind("facerig info: error: ", 0), 0u) << r.err;
}

TEST(Cli, InfoOnAGoodMesh) {
  const fs::path dir = TempDir("info_good");
  Write(dir / "tri.obj", "v 0 0 0\nv 10 0 0\nv 0 10 0\nv 10 10 0\nf 1 2 4 3\n");
  const Result r = RunFacerig("info " + (dir / "tri.obj").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["topology"]["vertices"], 4);
  EXPECT_EQ(j["topology"]["faces"], 2);
  EXPECT_EQ(j["topology"]["components"], 1);
  EXPECT_EQ(j["topology"]["boundary_loops"], 1);
  EXPECT_EQ(j["has_colors"], false);
  EXPECT_DOUBLE_EQ(j["topology"]["bbox_max_mm"][0].get<double>(), 10.0);
}

// Every malformed input: exit 1 and exactly one line "facerig info: error: ...".
TEST(Cli, MalformedInputsGiveOneErrorLine) {
  const fs::path dir = TempDir("info_bad");
  Write(dir / "nan.obj", "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  Write(dir / "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  Write(dir / "empty.ply", "ply\nformat ascii 1.0\nelement vertex 0\nend_header\n");
  Write(dir / "bad_header.ply", "plx\nformat ascii 1.0\n");
  Write(dir / "truncated.ply",
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
        "property float y\nproperty float z\nend_header\n\x01\x02");
  Write(dir / "mesh.xyz", "0 0 0\n");
  Write(dir / "wrong.json", "{\"format\": 3}");
  for (const std::string name : {"nan.obj", "range.obj", "empty.ply", "bad_header.ply",
                                 "truncated.ply", "mesh.xyz", "missing.ply", "wrong.json"}) {
    const Result r = RunFacerig("info " + (dir / name).string());
    EXPECT_EQ(r.exit_code, 1) << name;
    EXPECT_EQ(Lines(r.err), 1) << name << ": " << r.err;
    EXPECT_EQ(r.err.rfind("facerig info: error: ", 0), 0u) << name << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << name;
  }
}

// The stage commands chained on a small synthetic face, scored against its expressions.
TEST(Cli, StagesChainOnTheSyntheticFace) {
  const fs::path dir = TempDir("chain");
  const std::string d = dir.string();
  Result r = RunFacerig("synth --out " + d + "/synth --no-captures --no-obj --resolution 8000 "
                        "--texture-size 256 --expressions jaw_open,smile_l,brow_raise");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(fs::exists(dir / "synth" / "landmarks_gt.json"));
  r = RunFacerig("clean --in " + d + "/synth/neutral.ply --out " + d + "/clean.ply --report " + d +
                 "/clean.json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto clean = nlohmann::json::parse(Slurp(d + "/clean.json"));
  EXPECT_EQ(clean["format"], "facerig.clean_report");
  r = RunFacerig("landmarks --no-dlib --in " + d + "/clean.ply --out " + d + "/lm.json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lm = nlohmann::json::parse(Slurp(d + "/lm.json"));
  EXPECT_EQ(lm["format"], "facerig.landmarks");
  EXPECT_EQ(lm["landmarks"].size(), 15u);
  r = RunFacerig("sample --in " + d + "/clean.ply --landmarks " + d + "/lm.json --out " + d +
                 "/features.json --count 120 --preview " + d + "/sample.png");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(Slurp(d + "/features.json"))["features"].size(), 120u);
  r = RunFacerig("segment --in " + d + "/clean.ply --features " + d + "/features.json --out " + d +
                 "/segments.json --preview " + d + "/segments.png");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GT(fs::file_size(dir / "sample.png"), 1000u);
  EXPECT_GT(fs::file_size(dir / "segments.png"), 1000u);
  r = RunFacerig("fit --in " + d + "/clean.ply --features " + d + "/features.json --segments " + d +
                 "/segments.json --out " + d + "/face.rig");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunFacerig("info " + d + "/features.json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["format"], "facerig.features");
  r = RunFacerig("eval --rig " + d + "/face.rig --truth " + d + "/synth/expressions --heatmap " + d +
                 "/heat.png");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto ev = nlohmann::json::parse(r.out);
  EXPECT_EQ(ev["frames"].size(), 3u);
  // Every frame is reconstructed from 120 features far better than "no motion" would be.
  EXPECT_LT(ev["summary"]["mean_mm"].get<double>(), 0.5);
  EXPECT_TRUE(fs::exists(dir / "heat.png"));
  r = RunFacerig("reconstruct --rig " + d + "/face.rig --motion " + d + "/synth/expressions --out " +
                 d + "/rec");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "rec" / "jaw_open.ply"));
  // The seam blend: smooth across segment edges, still at most 8 influences (a glTF skin).
  const auto segments = nlohmann::json::parse(Slurp(d + "/segments.json"));
  EXPECT_TRUE(segments["report"].contains("across_opening"));
  EXPECT_TRUE(segments["report"].contains("grown_unrestricted"));
  // The default rig (bezier2) is a glTF skin: at most 8 influences.
  EXPECT_LE(facerig::ComputeInfluenceStats(facerig::ReadRig(d + "/face.rig").weights).max, 8);
  r = RunFacerig("fit --in " + d + "/clean.ply --features " + d + "/features.json --segments " + d +
                 "/segments.json --method bezier2 --out " + d + "/bezier2.rig");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunFacerig("fit --in " + d + "/clean.ply --features " + d + "/features.json --segments " + d +
                 "/segments.json --method bezier2 --seam-blend 1 --out " + d + "/blend.rig");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const facerig::Rig plain = facerig::ReadRig(d + "/bezier2.rig");
  const facerig::Rig blended = facerig::ReadRig(d + "/blend.rig");
  const facerig::InfluenceStats ps = facerig::ComputeInfluenceStats(plain.weights);
  const facerig::InfluenceStats bs = facerig::ComputeInfluenceStats(blended.weights);
  EXPECT_LE(ps.max, 6);
  EXPECT_LE(bs.max, 8);
  EXPECT_GT(bs.mean, ps.mean);  // vertices near shared sides follow both segments
  EXPECT_LT(bs.max_row_sum_error, 1e-9);
  r = RunFacerig("fit --in " + d + "/clean.ply --features " + d + "/features.json --seam-blend 2 "
                 "--out " + d + "/bad_blend.rig");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(fs::exists(dir / "bad_blend.rig"));

  // A rig applied to frames of another topology: exit 1, one line, nothing written.
  Write(dir / "tiny.obj", "v 0 0 0\nv 10 0 0\nv 0 10 0\nf 1 2 3\n");
  fs::create_directories(dir / "bad_frames");
  fs::copy_file(dir / "tiny.obj", dir / "bad_frames" / "f0.obj");
  r = RunFacerig("reconstruct --rig " + d + "/face.rig --motion " + d + "/bad_frames --out " + d +
                 "/rec_bad");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(Lines(r.err), 1) << r.err;
  EXPECT_FALSE(fs::exists(dir / "rec_bad" / "f0.ply"));
  // Features of another mesh: rejected before anything is written.
  r = RunFacerig("fit --in " + d + "/tiny.obj --features " + d + "/features.json --out " + d +
                 "/bad.rig");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(Lines(r.err), 1) << r.err;
  EXPECT_FALSE(fs::exists(dir / "bad.rig"));
  // Output into a folder that does not exist.
  r = RunFacerig("clean --in " + d + "/clean.ply --out " + d + "/no/such/dir/out.ply");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(Lines(r.err), 1) << r.err;
}

// correspond + retarget between two identities of different resolution, into glTF and meshes.
TEST(Cli, RetargetsOntoAnotherIdentity) {
  const fs::path dir = TempDir("retarget");
  const std::string d = dir.string();
  const std::string common = " --no-captures --no-obj --texture-size 256 --expressions jaw_open,smile_l";
  ASSERT_EQ(RunFacerig("synth --out " + d + "/a --resolution 8000" + common).exit_code, 0);
  ASSERT_EQ(RunFacerig("synth --out " + d + "/b --identity-index 3 --resolution 11000" + common)
                .exit_code, 0);
  // The synthetic ground-truth landmarks are a landmarks.json for neutral.ply.
  const std::string alm = d + "/a/landmarks_gt.json", blm = d + "/b/landmarks_gt.json";
  Result r = RunFacerig("sample --in " + d + "/a/neutral.ply --landmarks " + alm + " --out " + d +
                        "/af.json --count 150");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(RunFacerig("fit --in " + d + "/a/neutral.ply --features " + d + "/af.json --out " + d +
                       "/a.rig").exit_code, 0);
  r = RunFacerig("correspond --source " + d + "/a/neutral.ply --source-features " + d +
                 "/af.json --source-landmarks " + alm + " --target " + d +
                 "/b/neutral.ply --target-landmarks " + blm + " --out " + d + "/bf.json --report " +
                 d + "/correspond.json --preview " + d + "/correspond.png");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto bf = nlohmann::json::parse(Slurp(d + "/bf.json"));
  EXPECT_EQ(bf["features"].size(), 150u);
  // The report's registration residual: the registered actor lies on the target.
  const auto cj = nlohmann::json::parse(Slurp(d + "/correspond.json"));
  EXPECT_EQ(cj["placed"], 150);
  EXPECT_LT(cj["residual"]["mean"].get<double>(), 0.15);
  EXPECT_LT(cj["residual"]["p95"].get<double>(), 0.5);
  EXPECT_GT(cj["residual"]["valid_fraction"].get<double>(), 0.95);
  EXPECT_GT(fs::file_size(dir / "correspond.png"), 10000u);
  ASSERT_EQ(RunFacerig("fit --in " + d + "/b/neutral.ply --features " + d + "/bf.json --out " + d +
                       "/b.rig").exit_code, 0);
  const std::string rt = "retarget --source-rig " + d + "/a.rig --target-rig " + d +
                         "/b.rig --source-landmarks " + alm + " --target-landmarks " + blm +
                         " --motion " + d + "/a/expressions --out ";
  r = RunFacerig(rt + d + "/anim.glb");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GT(fs::file_size(dir / "anim.glb"), 10000u);
  // That glTF as a character of its own: B's face read from it (metres -> mm, same vertices as
  // b.rig), the motion written back onto it as two morph targets, its skin kept.
  r = RunFacerig(rt + d + "/onto.glb --onto " + d + "/anim.glb --name take");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunFacerig("info " + d + "/onto.glb");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["gltf"]["morph_targets"], 2);
  r = RunFacerig(rt + d + "/onto_bad.glb --onto " + d + "/anim.glb --mesh nothing");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--mesh names one of: node 'facerig'"), std::string::npos) << r.err;
  r = RunFacerig(rt + d + "/seq/");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(fs::exists(dir / "seq" / "jaw_open.ply"));
  // The retargeted jaw_open on B is far closer to B's own jaw_open than B's neutral is.
  r = RunFacerig("info " + d + "/seq/jaw_open.ply");
  ASSERT_EQ(r.exit_code, 0);
  const auto got = nlohmann::json::parse(r.out)["topology"];
  const auto want =
      nlohmann::json::parse(RunFacerig("info " + d + "/b/expressions/jaw_open.ply").out)["topology"];
  const auto rest = nlohmann::json::parse(RunFacerig("info " + d + "/b/neutral.ply").out)["topology"];
  const double got_min = got["bbox_min_mm"][1], want_min = want["bbox_min_mm"][1],
               rest_min = rest["bbox_min_mm"][1];
  EXPECT_LT(want_min, rest_min - 5.0);  // the chin drops
  EXPECT_LT(std::abs(got_min - want_min), 0.25 * std::abs(rest_min - want_min));
  // The other local frames run and land near the same jaw; an unknown one is a usage error.
  for (const char* frame : {"neighbour", "warp"}) {
    const std::string sub = std::string("seq_") + frame + "/";
    r = RunFacerig(rt + d + "/" + sub + " --local-frame " + frame);
    ASSERT_EQ(r.exit_code, 0) << frame << ": " << r.err;
    const auto g = nlohmann::json::parse(RunFacerig("info " + d + "/" + sub + "jaw_open.ply").out);
    const double gmin = g["topology"]["bbox_min_mm"][1];
    EXPECT_LT(std::abs(gmin - want_min), 0.35 * std::abs(rest_min - want_min)) << frame;
  }
  r = RunFacerig(rt + d + "/seq_bad/ --local-frame sideways");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(fs::exists(dir / "seq_bad" / "jaw_open.ply"));
  // Motion with the wrong vertex count: exit 1, no output.
  fs::create_directories(dir / "bad");
  Write(dir / "bad" / "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  r = RunFacerig("retarget --source-rig " + d + "/a.rig --target-rig " + d + "/b.rig --motion " +
                 d + "/bad --out " + d + "/bad.glb");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(Lines(r.err), 1) << r.err;
  EXPECT_FALSE(fs::exists(dir / "bad.glb"));
}


// Inputs over a reader's size limit are refused before they are read, and the message names
// the way to raise the limit (FACERIG_MAX_INPUT_MB), which then works. The file is sparse:
// 1.5 GiB of zeros that take no disk space.
TEST(Cli, InputSizeLimitAndHowToRaiseIt) {
  const fs::path dir = TempDir("size_limit");
  const fs::path huge = dir / "huge.ply";
  {
    std::ofstream(huge).close();
    fs::resize_file(huge, 3LL << 29);
  }
  Result r = RunFacerig("info " + huge.string());
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(Lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("over the limit of 1073741824 bytes"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("FACERIG_MAX_INPUT_MB"), std::string::npos) << r.err;
  // Raised: the file is read, and refused for what it is (zeros, not a PLY header).
  ::setenv("FACERIG_MAX_INPUT_MB", "2048", 1);
  r = RunFacerig("info " + huge.string());
  ::unsetenv("FACERIG_MAX_INPUT_MB");
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(Lines(r.err), 1) << r.err;
  EXPECT_EQ(r.err.find("over the limit"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("huge.ply"), std::string::npos) << r.err;
  fs::remove(huge);
}

}  // namespace
