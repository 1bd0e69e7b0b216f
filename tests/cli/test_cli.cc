// End-to-end tests of the `facerig` command: exit codes, the one-line error of PIPELINE.md,
// and that a failed command leaves no output file.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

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

fs::path TempDir(const std::string& name) {
  fs::path dir = fs::path(FACERIG_TEST_TMP) / "cli" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

Result RunFacerig(const std::string& args) {
  const fs::path dir = fs::path(FACERIG_TEST_TMP) / "cli";
  fs::create_directories(dir);
  const std::string out = (dir / "stdout.txt").string(), err = (dir / "stderr.txt").string();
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

}  // namespace
