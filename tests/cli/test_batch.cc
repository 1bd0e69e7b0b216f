// `facerig batch` locally: the tiny day of tests/batch/make_day.sh (2 actors x 2 takes of 3 and
// 2 frames in chunks of 2, 2 targets) through Snakemake, its report, the joined motion's head
// pose against the take tracked whole, byte-identical reruns of a job, resume, and a corrupt
// frame that fails its chunk and not the day. Skipped when snakemake is not installed.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli/batch_manifest.h"
#include "cli/batch_report.h"
#include "cli/batch_workflow.h"
#include "retarget/motion_io.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

int Sh(const std::string& cmd, const fs::path& log) {
  const int status = std::system((cmd + " >" + log.string() + " 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

const std::string kFacerig = FACERIG_BINARY;
const fs::path kRoot = fs::path(FACERIG_TEST_TMP) / "batch";
const fs::path kDay = kRoot / "day";  // shared with tests/batch/slurm_day.sh

std::string Batch(const std::string& manifest, const fs::path& out) {
  return kFacerig + " batch --manifest " + (kDay / manifest).string() + " --out " + out.string() +
         " --cores 2";
}

void Write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

// The manifest into the workflow config, and the report read from a folder's files alone
// (in-process, no Snakemake: what the sanitizer run covers of `facerig batch`).
TEST(Batch, ConfigAndReportFromFiles) {
  const fs::path dir = kRoot / "report_only";
  fs::remove_all(dir);
  for (const char* f : {"f0000.ply", "f0001.ply", "f0002.ply"}) Write(dir / "take" / f, "ply\n");
  Write(dir / "neutral.ply", "ply\n");
  Write(dir / "day.json", R"({"format":"facerig.batch","version":1,
    "actors":[{"name":"ana","neutral":"neutral.ply","takes":[{"name":"t1","frames":"take"}]}],
    "targets":[{"name":"elf","mesh":"neutral.ply"}],
    "options":{"sample":{"count":40,"preview":false},"track":{"chunk_frames":2,"iterations":3}},
    "resources":{"track":{"mem_mb":500}}})");
  const facerig::BatchManifest m = facerig::ReadBatchManifest((dir / "day.json").string());
  EXPECT_EQ(m.chunk_frames, 2);
  EXPECT_EQ(m.args.at("sample"), (std::vector<std::string>{"--count", "40"}));
  EXPECT_EQ(m.args.at("track"), (std::vector<std::string>{"--iterations", "3"}));
  const json config = facerig::BatchConfig(m, "/bin/facerig");
  const json& take = config["actors"]["ana"]["takes"]["t1"];
  EXPECT_EQ(take["frames"].size(), 3u);
  EXPECT_EQ(take["chunks"]["c000"], json::array({0, 2}));
  EXPECT_EQ(take["chunks"]["c001"], json::array({2, 1}));
  EXPECT_EQ(config["resources"]["track"]["mem_mb"], 500);
  const std::vector<std::string> cmd =
      facerig::SnakemakeCommand("/o", {1, true, 4, "", false, false, 2});
  EXPECT_NE(std::find(cmd.begin(), cmd.end(), "--slurm"), cmd.end());
  EXPECT_NE(std::find(cmd.begin(), cmd.end(), "--max-status-checks-per-second"), cmd.end());

  // A done clean (output and benchmark), a failed chunk (its log), the rest not run.
  const fs::path out = dir / "out";
  Write(out / "config.json", config.dump());
  Write(out / "actors/ana/clean.ply", "ply\n");
  Write(out / "benchmarks/clean/ana.tsv", "s\th:m:s\n1.25\t0:00:01\n");
  Write(out / "logs/track/ana.t1.c001.log",
        "progress\nfacerig track: error: frame 'f0002' could not be read (x), y; z\n");
  const json r = facerig::BatchReport(out.string());
  EXPECT_EQ(r["jobs"]["done"], 1);
  EXPECT_EQ(r["jobs"]["failed"], 1);
  EXPECT_EQ(r["jobs"]["not_run"], 4 + 3 + 2 + 2);  // actor, take, pair, target
  EXPECT_EQ(r["actors"]["ana"]["jobs"][0]["seconds"], 1.25);
  ASSERT_EQ(r["failures"].size(), 1u);
  EXPECT_EQ(r["failures"][0]["chunk"], "ana.t1.c001");
  EXPECT_EQ(r["failures"][0]["error"], "facerig track: error: frame 'f0002' could not be read (x), y; z");
  const std::string md = facerig::BatchReportMarkdown(r);
  EXPECT_NE(md.find("1 done, 1 failed"), std::string::npos) << md;
}

const char* kActors[] = {"ana", "ben"};
const char* kTakes[] = {"t1", "t2"};
const char* kTargets[] = {"ogre", "elf"};

TEST(Batch, LocalTinyDay) {
  if (std::system("snakemake --version >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "snakemake not installed (scripts/install-deps installs it)";
  fs::create_directories(kRoot);
  const fs::path log = kRoot / "log.txt", out = kRoot / "local";
  ASSERT_EQ(Sh(std::string(FACERIG_SOURCE_DIR) + "/tests/batch/make_day.sh " + kDay.string() +
                   " " + kFacerig,
               log),
            0)
      << Slurp(log);
  fs::remove_all(out);
  ASSERT_EQ(Sh(Batch("day.json", out), log), 0) << Slurp(log);

  // Every job done: per actor 5, per take its chunks (2 and 1) + join + 2 retargets, per actor
  // and target correspond + fit, per target clean + landmarks.
  const json r = json::parse(Slurp(out / "batch_report.json"));
  EXPECT_EQ(r["jobs"]["done"], 2 * 5 + 2 * (5 + 4) + 4 * 2 + 2 * 2) << r["jobs"];
  EXPECT_EQ(r["jobs"]["failed"], 0);
  EXPECT_TRUE(r["failures"].empty());
  for (const char* a : kActors)
    for (const char* t : kTakes) {
      const json& take = r["actors"][a]["takes"][t];
      EXPECT_EQ(take["frames_tracked"], t == std::string("t1") ? 3 : 2) << a << " " << t;
      EXPECT_LT(take["residual_median_mm"].get<double>(), 0.5) << a << " " << t;
      EXPECT_EQ(take["border_steps_flagged"], 0) << a << " " << t;
      for (const json& j : take["jobs"]) EXPECT_GE(j["seconds"].get<double>(), 0) << j;
      for (const char* g : kTargets)
        EXPECT_TRUE(fs::exists(out / "actors" / a / "takes" / t / "retarget" / (std::string(g) + ".glb")));
    }
  EXPECT_NE(Slurp(out / "batch_report.md").find("| ana | t1 | 3 / 3 |"), std::string::npos);

  // The joined motion's head pose against the take tracked in one piece.
  const fs::path take = kDay / "in/ana/takes/t1/meshes", whole = kRoot / "whole.json";
  ASSERT_EQ(Sh(kFacerig + " track --rig " + (out / "actors/ana/face.rig").string() + " --take " +
                   take.string() + " --iterations 3 --out " + whole.string(),
               log),
            0)
      << Slurp(log);
  const facerig::FeatureMotion joined = facerig::ReadMotion((out / "actors/ana/takes/t1/motion.json").string());
  const facerig::FeatureMotion one = facerig::ReadMotion(whole.string());
  ASSERT_EQ(joined.num_frames(), 3);
  ASSERT_EQ(one.num_frames(), 3);
  double max_deg = 0, max_mm = 0;
  for (int f = 0; f < 3; ++f) {
    EXPECT_EQ(joined.frame_names[f], one.frame_names[f]);
    const auto& p = joined.head_poses[f];
    const auto& q = one.head_poses[f];
    max_deg = std::max(max_deg, Eigen::AngleAxisd(p.rotation * q.rotation.transpose()).angle() * 180 / M_PI);
    max_mm = std::max(max_mm, (p.translation - q.translation).norm());
  }
  std::printf("joined vs whole take: head pose within %.4f deg, %.4f mm\n", max_deg, max_mm);
  EXPECT_LT(max_deg, 0.1);
  EXPECT_LT(max_mm, 0.2);

  // A job run again gives the same bytes (track chunk and retarget).
  const fs::path again = kRoot / "again";
  fs::remove_all(again);
  fs::create_directories(again);
  ASSERT_EQ(Sh(kFacerig + " track --rig " + (out / "actors/ana/face.rig").string() + " --take " +
                   take.string() + " --frames 2:1 --iterations 3 --out " + (again / "c001.json").string(),
               log),
            0)
      << Slurp(log);
  EXPECT_EQ(Slurp(again / "c001.json"), Slurp(out / "actors/ana/takes/t1/chunks/c001.json"));
  ASSERT_EQ(Sh(kFacerig + " retarget --source-rig " + (out / "actors/ana/face.rig").string() +
                   " --target-rig " + (out / "actors/ana/targets/elf/face.rig").string() +
                   " --motion " + (out / "actors/ana/takes/t1/motion.json").string() + " --out " +
                   (again / "elf.glb").string(),
               log),
            0)
      << Slurp(log);
  EXPECT_EQ(Slurp(again / "elf.glb"), Slurp(out / "actors/ana/takes/t1/retarget/elf.glb"));

  // Resume: only the missing file is made again.
  const fs::path lost = out / "actors/ben/takes/t2/retarget/elf.glb";
  const fs::path kept = out / "actors/ben/takes/t2/retarget/ogre.glb";
  const auto kept_time = fs::last_write_time(kept);
  fs::remove(lost);
  ASSERT_EQ(Sh(Batch("day.json", out), log), 0) << Slurp(log);
  EXPECT_TRUE(fs::exists(lost));
  EXPECT_EQ(fs::last_write_time(kept), kept_time);
  EXPECT_NE(Slurp(log).find("2 of 2 steps (100%) done"), std::string::npos) << Slurp(log);  // retarget, all

  // A truncated frame fails its chunk with facerig's error line; the rest of the day is done.
  EXPECT_EQ(Sh(Batch("day_bad.json", out), log), 1) << Slurp(log);
  EXPECT_NE(Slurp(log).find("facerig batch: error: 1 jobs failed"), std::string::npos) << Slurp(log);
  const json bad = json::parse(Slurp(out / "batch_report.json"));
  ASSERT_EQ(bad["failures"].size(), 1u) << bad["failures"];
  EXPECT_EQ(bad["failures"][0]["chunk"], "ana.bad.c000");
  EXPECT_NE(bad["failures"][0]["error"].get<std::string>().find("facerig track: error: frame 'f0001'"),
            std::string::npos)
      << bad["failures"][0];
  EXPECT_EQ(bad["jobs"]["done"], r["jobs"]["done"].get<int>() + 1);  // the bad take's c001
  EXPECT_NE(Slurp(out / "batch_report.md").find("facerig track: error: frame 'f0001'"), std::string::npos);
}

}  // namespace
