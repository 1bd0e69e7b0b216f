// `facerig fit --train` end to end: a short synthetic take tracked with `--dense` (the rest
// mesh registered onto each frame, rig topology), that folder as training shapes, then
// `info` and `eval --train` on the result.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "cli/pipeline.h"
#include "rig/rig.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

int Facerig(const std::string& args, const fs::path& out) {
  const std::string cmd = std::string(FACERIG_BINARY) + " " + args + " >" + out.string() +
                          " 2>" + out.string() + ".err";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(TrainCli, DenseTrackedTakeTrainsTheRig) {
  const fs::path dir = fs::path(FACERIG_TEST_TMP) / "cli" / "train";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string d = dir.string();
  const fs::path log = dir / "log.txt";
  auto run = [&](const std::string& args) {
    const int rc = Facerig(args, log);
    EXPECT_EQ(rc, 0) << args << "\n" << Slurp(log) << Slurp(log.string() + ".err");
    return rc == 0;
  };
  const std::string take = d + "/takes/t";
  ASSERT_TRUE(run("synth --out " + d + " --take t --frames 6 --resolution 2500 --texture-size 64 "
                  "--captures none --no-obj"));
  ASSERT_TRUE(run("landmarks --in " + take + "/neutral.ply --out " + d + "/lm.json --no-dlib"));
  ASSERT_TRUE(run("sample --in " + take + "/neutral.ply --landmarks " + d + "/lm.json --out " + d +
                  "/features.json --count 60"));
  ASSERT_TRUE(run("fit --in " + take + "/neutral.ply --features " + d + "/features.json --out " +
                  d + "/face.rig"));
  ASSERT_TRUE(run("track --rig " + d + "/face.rig --take " + take + "/meshes --out " + d +
                  "/motion.json --dense " + d + "/dense/"));  // a folder named with its slash
  ASSERT_TRUE(run("fit --in " + take + "/neutral.ply --features " + d + "/features.json --out " +
                  d + "/trained.rig --train " + d + "/dense"));
  const facerig::Rig base = facerig::ReadRig(d + "/face.rig");
  const facerig::Rig trained = facerig::ReadRig(d + "/trained.rig");
  EXPECT_EQ(trained.method, base.method);
  EXPECT_EQ(trained.num_vertices(), base.num_vertices());
  const json info = json::parse(facerig::InfoJson(d + "/trained.rig"));
  ASSERT_TRUE(info.contains("train")) << info.dump();
  EXPECT_EQ(info["train"]["shapes"], 6);
  EXPECT_GT(info["train"]["strength"].get<double>(), 0.0);
  EXPECT_GE(info["train"]["cv_mean_mm"].get<double>(), 0.0);
  EXPECT_FALSE(json::parse(facerig::InfoJson(d + "/face.rig")).contains("train"));
  ASSERT_TRUE(run("eval --rig " + d + "/face.rig --train " + d + "/dense"));
  const json cv = json::parse(Slurp(log));
  EXPECT_EQ(cv["shapes"], 6);
  EXPECT_GE(cv["folds"].size(), 2u);
  EXPECT_DOUBLE_EQ(cv["summary"]["trained"]["mean_mm"].get<double>(),
                   info["train"]["cv_mean_mm"].get<double>());
  EXPECT_GT(cv["summary"]["untrained"]["p95_mm"].get<double>(), 0.0);
  // The pipeline file's key: "stages": {"fit": {"train": DIR}}, relative to the file.
  const json pipeline = {
      {"format", "facerig.pipeline"},
      {"version", 1},
      {"actor", {{"mesh", "takes/t/neutral.ply"}, {"landmarks", "lm.json"}}},
      {"stages", {{"fit", {{"method", "sparse-biharmonic"}, {"train", "dense"}}}}}};
  const facerig::PipelineConfig config = facerig::ParsePipelineConfig(pipeline.dump(), "p.json", d);
  EXPECT_EQ(fs::path(config.stages.fit_train), fs::path(d) / "dense");
}

}  // namespace
