// The report viewer: the files WriteViewerReport writes, its errors, and the page in a
// real browser: `facerig demo` output served on 127.0.0.1 and opened from disk in headless
// Chromium (tests/viewer/browser_check.mjs), with pixel checks of the screenshots.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "cli/viewer_report.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "fixtures/synthface.h"
#include "landmarks/sample_features.h"
#include "retarget/export_gltf.h"
#include "rig/fit_rig.h"
#include "../retarget/gltf_character.h"

namespace fs = std::filesystem;

namespace facerig {
namespace {

// A unique folder per test process (ctest runs tests in parallel); the folders of earlier
// runs (name_<pid> of a process that is gone) are removed.
fs::path TempDir(const std::string& name) {
  const fs::path base = fs::path(FACERIG_TEST_TMP) / "viewer";
  fs::create_directories(base);
  for (const auto& e : fs::directory_iterator(base)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(name + "_", 0) != 0) continue;
    const std::string pid = n.substr(name.size() + 1);
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    if (pid != std::to_string(::getpid()) && !fs::exists("/proc/" + pid)) fs::remove_all(e.path());
  }
  const fs::path dir = base / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// The JSON object assigned in a `window.NAME = {...};` script.
nlohmann::json ScriptJson(const fs::path& p, const std::string& name) {
  const std::string text = Slurp(p);
  const std::string head = "window." + name + " = ";
  const size_t at = text.find(head);
  EXPECT_NE(at, std::string::npos) << p;
  if (at == std::string::npos) return {};
  const size_t end = text.rfind(';');
  return nlohmann::json::parse(text.substr(at + head.size(), end - at - head.size()));
}

std::string DecodeBase64(const std::string& in) {
  std::string out;
  // Only the low bits still to be emitted are kept (the accumulator would overflow otherwise).
  unsigned val = 0;
  int bits = -8;
  for (char c : in) {
    int d;
    if (c >= 'A' && c <= 'Z') d = c - 'A';
    else if (c >= 'a' && c <= 'z') d = c - 'a' + 26;
    else if (c >= '0' && c <= '9') d = c - '0' + 52;
    else if (c == '+') d = 62;
    else if (c == '/') d = 63;
    else break;
    val = ((val << 6) | static_cast<unsigned>(d)) & 0xffffffu;
    bits += 6;
    if (bits >= 0) {
      out += static_cast<char>((val >> bits) & 0xff);
      bits -= 8;
    }
  }
  return out;
}

// A small animated rig: a 3000-vertex synthetic face, 40 features, 4 frames of jaw_open.
struct Fixture {
  Rig rig;
  std::vector<RowMatrixX3d> disp;
  std::vector<std::string> names;
  std::vector<Eigen::VectorXd> errors;
};

const Fixture& GetFixture() {
  static const Fixture f = [] {
    Fixture f;
    SynthFaceOptions o;
    o.resolution = 3000;
    o.texture_size = 64;
    const SynthFace face = GenerateSynthFace(BuiltinIdentity(0), {}, o);
    std::vector<int> seeds;
    std::vector<std::string> names;
    for (const auto& g : face.landmarks) {
      seeds.push_back(g.vertex);
      names.push_back(g.name);
    }
    SampleFeaturesOptions so;
    so.count = 40;
    const Features features = SampleFeatures(face.mesh, seeds, names, {}, so);
    f.rig = FitRig(face.mesh, features, nullptr, {});
    for (int k = 0; k < 4; ++k) {
      const double w = k / 3.0;
      const SynthFace e = GenerateSynthFace(BuiltinIdentity(0), {{"jaw_open", w}}, o);
      RowMatrixX3d d(f.rig.num_features(), 3);
      for (int i = 0; i < f.rig.num_features(); ++i)
        d.row(i) = e.mesh.V.row(f.rig.feature_vertices[i]) - face.mesh.V.row(f.rig.feature_vertices[i]);
      f.disp.push_back(d);
      f.names.push_back("jaw_" + std::to_string(k));
      f.errors.push_back((f.rig.Apply(d) - e.mesh.V).rowwise().norm());
    }
    return f;
  }();
  return f;
}

ViewerInputs WriteFixtureModel(const fs::path& dir) {
  const Fixture& f = GetFixture();
  ExportAnimationGltf((dir / "anim.glb").string(), f.rig, f.disp, f.names);
  WriteImageAtomically((dir / "shot.png").string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(10, 200, 30)));
  ViewerInputs in;
  in.title = "fixture";
  ViewerModel m{"face", "anim.glb", {}, {}, &f.rig, f.errors, {}};
  m.error_mask.assign(f.rig.num_vertices(), true);
  m.error_mask[0] = false;
  in.models = {m};
  in.previews = {{"shot.png", "a preview"}};
  return in;
}

class EnvGuard {
 public:
  EnvGuard(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old, had_ = true;
    ::setenv(name, value.c_str(), 1);
  }
  ~EnvGuard() {
    if (had_) ::setenv(name_, old_.c_str(), 1);
    else ::unsetenv(name_);
  }

 private:
  const char* name_;
  std::string old_;
  bool had_ = false;
};

TEST(ViewerReport, WritesSelfContainedFolder) {
  EXPECT_NO_THROW(CheckViewerAssets());
  const fs::path dir = TempDir("write");
  const Fixture& f = GetFixture();
  const ViewerInputs in = WriteFixtureModel(dir);
  const nlohmann::json report = {{"format", "facerig.report"}, {"stages", {{{"stage", "fit"}, {"seconds", 0.5}}}}};
  const nlohmann::json summary = WriteViewerReport(dir.string(), report, in);
  for (const char* p : {"report.html", "viewer/boot.js", "viewer/report.js", "viewer/report.css",
                        "viewer/data.js", "viewer/offline.js", "viewer/error_0.u16",
                        "viewer/three/build/three.module.js", "viewer/three/build/three.core.js",
                        "viewer/three/examples/jsm/loaders/GLTFLoader.js",
                        "viewer/three/examples/jsm/controls/OrbitControls.js",
                        "viewer/three/examples/jsm/utils/BufferGeometryUtils.js",
                        "viewer/three/examples/jsm/utils/SkeletonUtils.js", "viewer/three/LICENSE"})
    EXPECT_TRUE(fs::is_regular_file(dir / p)) << p;
  EXPECT_EQ(summary["files"].get<int>(), 14);
  EXPECT_GT(summary["offline_bytes"].get<long long>(), 2'000'000);  // three.js alone is 2 MB
  // No temporaries left behind.
  for (const auto& e : fs::recursive_directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  // The page names no host: nothing but relative paths and the import map.
  const std::string html = Slurp(dir / "report.html");
  EXPECT_EQ(html.find("http"), std::string::npos);
  EXPECT_NE(html.find("\"three\": \"./viewer/three/build/three.module.js\""), std::string::npos);

  const nlohmann::json data = ScriptJson(dir / "viewer/data.js", "FACERIG_VIEWER");
  EXPECT_EQ(data["format"], "facerig.viewer");
  EXPECT_EQ(data["version"], 1);
  EXPECT_EQ(data["report"], report);
  ASSERT_EQ(data["models"].size(), 1u);
  const auto& m = data["models"][0];
  EXPECT_EQ(m["glb"], "anim.glb");
  EXPECT_EQ(m["vertices"].get<int>(), f.rig.num_vertices());
  EXPECT_EQ(m["frames"].get<int>(), 4);
  EXPECT_EQ(m["joints"].get<int>(), f.rig.num_features() + 1);
  EXPECT_EQ(m["features"]["ids"].get<std::vector<int>>(), f.rig.feature_ids);
  EXPECT_EQ(m["features"]["segments"].size(), static_cast<size_t>(f.rig.segments.rows()));
  EXPECT_GT(f.rig.segments.rows(), 40);
  EXPECT_EQ(data["previews"][0]["file"], "shot.png");

  // Errors: uint16 micrometres, frame-major, 65535 where not evaluated.
  const std::string err = Slurp(dir / "viewer/error_0.u16");
  const int nv = f.rig.num_vertices();
  ASSERT_EQ(err.size(), 2u * 4 * nv);
  const auto at = [&](int frame, int v) {
    const size_t i = 2 * (static_cast<size_t>(frame) * nv + v);
    return static_cast<unsigned char>(err[i]) | (static_cast<unsigned char>(err[i + 1]) << 8);
  };
  EXPECT_EQ(at(3, 0), 65535);
  double worst = 0;
  for (int v = 1; v < nv; ++v) worst = std::max(worst, std::abs(at(3, v) / 1000.0 - std::min(65.534, f.errors[3][v])));
  EXPECT_LE(worst, 0.0005 + 1e-9);  // half a micrometre of rounding
  EXPECT_GT(f.errors[3].maxCoeff(), 0.05);  // jaw_open moves: there is something to show

  // The offline bundle carries the modules and the very same bytes.
  const nlohmann::json off = ScriptJson(dir / "viewer/offline.js", "FACERIG_OFFLINE");
  EXPECT_EQ(off["modules"]["viewer/report.js"].get<std::string>(), Slurp(dir / "viewer/report.js"));
  EXPECT_EQ(off["modules"]["viewer/three/build/three.core.js"].get<std::string>(),
            Slurp(dir / "viewer/three/build/three.core.js"));
  EXPECT_EQ(off["modules"].size(), 7u);
  EXPECT_EQ(DecodeBase64(off["files"]["anim.glb"].get<std::string>()), Slurp(dir / "anim.glb"));
  EXPECT_EQ(DecodeBase64(off["files"]["viewer/error_0.u16"].get<std::string>()), err);
}

TEST(ViewerReport, MissingThreeIsOneClearError) {
  const fs::path dir = TempDir("nothree");
  const ViewerInputs in = WriteFixtureModel(dir);
  EnvGuard env("FACERIG_THREE_DIR", (dir / "no_such_three").string());
  EXPECT_THROW(CheckViewerAssets(), IoError);
  try {
    WriteViewerReport(dir.string(), {}, in);
    FAIL() << "no error without three.js";
  } catch (const IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("three.js not found, "), std::string::npos) << what;
    EXPECT_NE(what.find("no_such_three/build/three.module.js"), std::string::npos) << what;
    EXPECT_NE(what.find("npm ci --prefix viewer"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
  EXPECT_FALSE(fs::exists(dir / "report.html"));
  EXPECT_FALSE(fs::exists(dir / "viewer"));
}

TEST(ViewerReport, RejectsInconsistentInputs) {
  const fs::path dir = TempDir("reject");
  const Fixture& f = GetFixture();
  ViewerInputs in = WriteFixtureModel(dir);
  ViewerInputs bad = in;
  bad.models[0].frame_errors_mm.pop_back();
  EXPECT_THROW(WriteViewerReport(dir.string(), {}, bad), InvalidInput);
  bad = in;
  bad.models[0].frame_errors_mm[1] = Eigen::VectorXd::Zero(10);
  EXPECT_THROW(WriteViewerReport(dir.string(), {}, bad), InvalidInput);
  bad = in;
  bad.models[0].glb = "missing.glb";
  EXPECT_THROW(WriteViewerReport(dir.string(), {}, bad), InvalidInput);
  bad = in;
  bad.previews[0].file = "../outside.png";
  WriteImageAtomically((dir.parent_path() / "outside.png").string(), cv::Mat(4, 4, CV_8UC3));
  EXPECT_THROW(WriteViewerReport(dir.string(), {}, bad), InvalidInput);
  bad = in;
  Rig other = f.rig;
  other.feature_ids.pop_back();
  other.feature_vertices.pop_back();
  bad.models[0].rig = &other;
  EXPECT_THROW(WriteViewerReport(dir.string(), {}, bad), InvalidInput);
  // A file that is not a glb.
  WriteTextFileAtomically((dir / "fake.glb").string(), "not a glb at all, long enough");
  bad = in;
  bad.models[0].glb = "fake.glb";
  EXPECT_THROW(WriteViewerReport(dir.string(), {}, bad), InvalidInput);
  EXPECT_FALSE(fs::exists(dir / "report.html"));
}

// ---- the page in a real browser -------------------------------------------------------

int Shell(const std::string& cmd) {
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct ViewStats {
  double coverage = 0;     // share of pixels that are not the view background
  double luma_sd = 0;      // standard deviation of luminance over those pixels
  double mean_bgr[3] = {0, 0, 0};
  int magenta = 0;         // feature point colour
  int white = 0;           // segmentation line colour
  double bluish = 0;       // share of face pixels with blue over red (the heatmap's low end)
  int pixels = 0;
};

// Pixels of one canvas rectangle (inset by 3 px) of a screenshot; background #2a2f3a.
ViewStats Analyse(const cv::Mat& img, const nlohmann::json& rect) {
  ViewStats s;
  const int x0 = static_cast<int>(rect["x"].get<double>()) + 3, y0 = static_cast<int>(rect["y"].get<double>()) + 3;
  const int x1 = std::min(img.cols, static_cast<int>(rect["x"].get<double>() + rect["width"].get<double>()) - 3);
  const int y1 = std::min(img.rows, static_cast<int>(rect["y"].get<double>() + rect["height"].get<double>()) - 3);
  double sum = 0, sum2 = 0;
  int face = 0, blue = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);  // BGR
      ++s.pixels;
      const int db = std::abs(p[0] - 0x3a), dg = std::abs(p[1] - 0x2f), dr = std::abs(p[2] - 0x2a);
      if (std::max({db, dg, dr}) <= 12) continue;
      ++face;
      const double l = 0.114 * p[0] + 0.587 * p[1] + 0.299 * p[2];
      sum += l;
      sum2 += l * l;
      for (int c = 0; c < 3; ++c) s.mean_bgr[c] += p[c];
      if (p[2] > 200 && p[1] < 110 && p[0] > 170) ++s.magenta;
      if (p[0] > 215 && p[1] > 215 && p[2] > 215) ++s.white;
      if (p[0] > p[2] + 30) ++blue;
    }
  s.coverage = s.pixels ? static_cast<double>(face) / s.pixels : 0;
  if (face) {
    const double mean = sum / face;
    s.luma_sd = std::sqrt(std::max(0.0, sum2 / face - mean * mean));
    for (double& c : s.mean_bgr) c /= face;
    s.bluish = static_cast<double>(blue) / face;
  }
  return s;
}

// Share of the pixels of a canvas rectangle that differ (any channel by more than 40).
double Changed(const cv::Mat& a, const cv::Mat& b, const nlohmann::json& rect) {
  const int x0 = static_cast<int>(rect["x"].get<double>()), y0 = static_cast<int>(rect["y"].get<double>());
  const int x1 = std::min({a.cols, b.cols, static_cast<int>(rect["x"].get<double>() + rect["width"].get<double>())});
  const int y1 = std::min({a.rows, b.rows, static_cast<int>(rect["y"].get<double>() + rect["height"].get<double>())});
  int changed = 0, n = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x, ++n) {
      const cv::Vec3b p = a.at<cv::Vec3b>(y, x), q = b.at<cv::Vec3b>(y, x);
      if (std::max({std::abs(p[0] - q[0]), std::abs(p[1] - q[1]), std::abs(p[2] - q[2])}) > 40) ++changed;
    }
  return n ? static_cast<double>(changed) / n : 0;
}

std::string Describe(const std::string& shot, int view, const ViewStats& s) {
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "%s view %d: %d px, coverage %.3f, luma sd %.1f, mean BGR (%.0f %.0f %.0f), "
                "magenta %d, white %d, bluish %.3f",
                shot.c_str(), view, s.pixels, s.coverage, s.luma_sd, s.mean_bgr[0], s.mean_bgr[1],
                s.mean_bgr[2], s.magenta, s.white, s.bluish);
  return buf;
}

TEST(ViewerBrowser, DemoReportPlaysInHeadlessChromium) {
  const std::string chromium = "/usr/bin/chromium";
  const bool ci = std::getenv("CI") != nullptr;
  if (!fs::exists(chromium)) {
    if (ci) FAIL() << chromium << " is missing in CI; scripts/install-deps installs chromium";
    GTEST_SKIP() << "chromium is not installed (" << chromium
                 << "); scripts/install-deps installs the Debian packages chromium and chromium-driver";
  }
  const fs::path modules = FACERIG_VIEWER_NODE_MODULES;
  ASSERT_TRUE(fs::exists(modules / "playwright-core/index.mjs"))
      << "playwright-core is not installed in " << modules << "; run scripts/install-deps (npm ci --prefix viewer)";
  ASSERT_EQ(Shell("node --version > /dev/null 2>&1"), 0) << "node is not installed";

  const fs::path dir = TempDir("browser");
  const fs::path out = dir / "demo";
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(Shell(std::string(FACERIG_BINARY) + " demo --quiet --out '" + out.string() + "' > '" +
                (dir / "demo.log").string() + "' 2>&1"),
            0)
      << Slurp(dir / "demo.log");
  const double demo_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(fs::exists(out / "report.html"));
  ASSERT_TRUE(fs::exists(out / "actor.glb"));
  const nlohmann::json report = nlohmann::json::parse(Slurp(out / "report.json"));
  ASSERT_TRUE(report.contains("viewer")) << "report.json does not record the viewer";

  // The three models through the Khronos validator (npm gltf-validator, installed with the viewer).
  ASSERT_TRUE(fs::exists(out / "take.glb"));
  if (fs::exists(modules / "gltf-validator")) {
    for (const char* glb : {"actor.glb", "animation.glb", "take.glb"}) {
      const std::string log = (dir / (std::string(glb) + ".validator.txt")).string();
      EXPECT_EQ(Shell("NODE_PATH='" + modules.string() + "' node '" + FACERIG_GLTF_VALIDATOR_JS + "' '" +
                    (out / glb).string() + "' > '" + log + "' 2>&1"),
                0)
          << glb << ": " << Slurp(log);
      EXPECT_NE(Slurp(log).find("errors=0 warnings=0"), std::string::npos) << Slurp(log);
    }
  } else {
    ADD_FAILURE() << "gltf-validator is not installed in " << modules << "; run npm ci --prefix viewer";
  }

  const fs::path shots = dir / "shots";
  const fs::path result_file = dir / "browser.json";
  const auto t1 = std::chrono::steady_clock::now();
  const int rc = Shell("timeout 450 node '" + std::string(FACERIG_BROWSER_CHECK_JS) + "' --dir '" + out.string() +
                     "' --shots '" + shots.string() + "' --profile '" + (dir / "profile").string() +
                     "' --modules '" + modules.string() + "' --chromium " + chromium + " --result '" +
                     result_file.string() + "' > '" + (dir / "browser.log").string() + "' 2>&1");
  const double browser_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  ASSERT_EQ(rc, 0) << Slurp(dir / "browser.log");
  const nlohmann::json r = nlohmann::json::parse(Slurp(result_file));
  ASSERT_TRUE(r.value("completed", false)) << r.value("failure", std::string()) << "\n" << r.dump(1);
  std::printf("viewer: demo %.1f s, browser session %.1f s (%s)\n", demo_s, browser_s,
              r.value("browser", std::string()).c_str());

  // Nothing went wrong in the page, and nothing left 127.0.0.1 / the output folder.
  for (const auto& m : r["console"]) {
    std::printf("console %s [%s]: %s\n", m["mode"].get<std::string>().c_str(),
                m["type"].get<std::string>().c_str(), m["text"].get<std::string>().c_str());
    EXPECT_NE(m["type"], "error") << m.dump();
  }
  EXPECT_TRUE(r["page_errors"].empty()) << r["page_errors"].dump(1);
  EXPECT_TRUE(r["failed_requests"].empty()) << r["failed_requests"].dump(1);
  EXPECT_TRUE(r["external_requests"].empty()) << r["external_requests"].dump(1);
  for (const auto& s : r["served"]) EXPECT_EQ(s["status"], 200) << s.dump();

  // Loaded, both models, overlays and heatmap available, eight influences in use.
  for (const char* mode : {"http_ready", "file_ready"}) {
    const auto& s = r["steps"][mode];
    ASSERT_TRUE(s["ready"].get<bool>()) << mode << ": " << s.dump();
    EXPECT_TRUE(s["error"].is_null()) << mode << ": " << s["error"];
    EXPECT_EQ(s["frameCount"], 30) << mode;
    EXPECT_NEAR(s["fps"].get<double>(), 30.0, 1e-3) << mode;
    ASSERT_EQ(s["models"].size(), 3u) << mode;
    // The take's scans, beside the two rigs: no rig, so no skin, overlays or heatmap.
    EXPECT_EQ(s["models"][2]["frames"], 30) << s["models"][2].dump();
    EXPECT_EQ(s["models"][2]["label"], "take: its scans") << s["models"][2].dump();
    for (int k = 0; k < 2; ++k) {
      const auto& m = s["models"][k];
      EXPECT_TRUE(m["eightInfluences"].get<bool>()) << m.dump();
      // WEIGHTS_0 restored after GLTFLoader's renormalisation: all eight sum to one again,
      // and thousands of vertices need more than four.
      EXPECT_LT(m["sumError"].get<double>(), 1e-5) << m.dump();
      EXPECT_GT(m["beyondFour"].get<int>(), 1000) << m.dump();
      EXPECT_TRUE(m["overlays"].get<bool>()) << m.dump();
      EXPECT_TRUE(m["heatmap"].get<bool>()) << m.dump();
      EXPECT_EQ(m["frames"], 30) << m.dump();
    }
    std::printf("viewer %s: ready %lld ms after navigation start (page clock), %lld ms waiting\n", mode,
                s["loadMs"].get<long long>(), s["wall_ms"].get<long long>());
    EXPECT_LT(s["loadMs"].get<double>(), 120000);
  }
  // The animation advances (over http, from disk, and after the speed change).
  for (const char* step : {"http_advance", "file_advance", "speed_advance"}) {
    const auto& a = r["steps"][step];
    EXPECT_TRUE(a["advanced"].get<bool>()) << step << ": " << a.dump();
    EXPECT_NE(a["before"], a["after"]) << step;
    std::printf("viewer %s: frame %d -> %d in %lld ms\n", step, a["before"].get<int>(), a["after"].get<int>(),
                a["ms"].get<long long>());
  }
  // Pause stops the clock; the scrubber (keyboard) lands on frame 15, named as the take's frame.
  const auto& pause = r["steps"]["pause"];
  EXPECT_FALSE(pause["playing"].get<bool>());
  EXPECT_EQ(pause["label"], "play");
  EXPECT_EQ(pause["frame_at_pause"], pause["frame_after_800ms"]);
  EXPECT_EQ(r["steps"]["scrub"]["counter"], "15");
  EXPECT_EQ(r["steps"]["scrub"]["frameName"], "f0015");
  EXPECT_EQ(r["steps"]["scrub"]["counterText"], "16 / 30");
  EXPECT_TRUE(r["steps"]["heatmap"]["toggles"]["heatmap"].get<bool>());
  EXPECT_EQ(r["steps"]["speed"]["speed"].get<double>(), 2.0);
  EXPECT_TRUE(r["steps"]["speed"]["playing"].get<bool>());
  // The report: a row per stage, accuracy rows, previews that load from disk.
  EXPECT_EQ(r["steps"]["tables"]["stages"].get<size_t>(), report["stages"].size());
  EXPECT_GE(r["steps"]["tables"]["accuracy"].get<int>(), 6);
  // Every preview the demo lists (both scan tracks, the stereo scan, the actor's stages, the
  // retarget) is on the page and loads.
  const nlohmann::json data = ScriptJson(out / "viewer/data.js", "FACERIG_VIEWER");
  EXPECT_GE(data["previews"].size(), 7u);
  ASSERT_EQ(r["steps"]["file_previews"].size(), data["previews"].size());
  for (const auto& p : r["steps"]["file_previews"]) {
    EXPECT_TRUE(p["complete"].get<bool>()) << p.dump();
    EXPECT_GT(p["width"].get<int>(), 100) << p.dump();
  }

  // Pixels: every view shows a shaded face; the toggles change what they should.
  ASSERT_EQ(r["rects"].size(), 3u);
  std::map<std::string, std::vector<ViewStats>> stats;
  std::map<std::string, cv::Mat> images;
  for (const char* shot : {"playing", "frame15", "features", "features_segments", "heatmap", "orbit", "file_frame15"}) {
    const cv::Mat img = cv::imread((shots / (std::string(shot) + ".png")).string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << shot;
    images[shot] = img;
    for (int v = 0; v < 2; ++v) {
      stats[shot].push_back(Analyse(img, r["rects"][v]));
      std::printf("%s\n", Describe(shot, v, stats[shot].back()).c_str());
      EXPECT_GT(stats[shot][v].coverage, 0.15) << Describe(shot, v, stats[shot][v]);
      EXPECT_LT(stats[shot][v].coverage, 0.9) << Describe(shot, v, stats[shot][v]);
      EXPECT_GT(stats[shot][v].luma_sd, 8.0) << Describe(shot, v, stats[shot][v]);
    }
  }
  for (int v = 0; v < 2; ++v) {
    const ViewStats &plain = stats["frame15"][v], &feat = stats["features"][v],
                    &seg = stats["features_segments"][v], &heat = stats["heatmap"][v];
    // Skin is red over blue; the heatmap of a good rig is mostly its blue end.
    EXPECT_LT(plain.bluish, 0.05) << Describe("frame15", v, plain);
    EXPECT_GT(heat.bluish, 0.3) << Describe("heatmap", v, heat);
    EXPECT_LT(plain.magenta, 20) << Describe("frame15", v, plain);
    EXPECT_GT(feat.magenta, 300) << Describe("features", v, feat);  // ~280 points of 7 px
    EXPECT_GT(seg.white, plain.white + 500) << Describe("features_segments", v, seg);
    // From disk the same frame looks the same as over http.
    EXPECT_NEAR(stats["file_frame15"][v].coverage, plain.coverage, 0.01);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(stats["file_frame15"][v].mean_bgr[c], plain.mean_bgr[c], 3.0);
    // Orbiting the first view turned both; from disk, frame 15 is the very picture of http.
    const double orbit = Changed(images["heatmap"], images["orbit"], r["rects"][v]);
    const double disk = Changed(images["frame15"], images["file_frame15"], r["rects"][v]);
    std::printf("view %d: orbit changed %.3f of the pixels, disk vs http %.4f\n", v, orbit, disk);
    EXPECT_GT(orbit, 0.05) << "view " << v << " did not move with the orbit";
    EXPECT_LT(disk, 0.002) << "view " << v << " differs from disk to http";
  }
  // The take's view: a coloured scan at frame 15, another than at the start of play.
  const ViewStats scan = Analyse(images["frame15"], r["rects"][2]);
  std::printf("%s\n", Describe("frame15", 2, scan).c_str());
  EXPECT_GT(scan.coverage, 0.1) << Describe("frame15", 2, scan);
  EXPECT_GT(scan.luma_sd, 8.0) << Describe("frame15", 2, scan);
  EXPECT_GT(scan.mean_bgr[2], scan.mean_bgr[0]) << Describe("frame15", 2, scan);  // skin, not grey
  EXPECT_NEAR(Analyse(images["file_frame15"], r["rects"][2]).coverage, scan.coverage, 0.01);
  std::printf("viewer: screenshots in %s\n", shots.c_str());
  // Keep the report and the screenshots; drop the demo's inputs (the actor's captures, 200 MB)
  // and the profile.
  if (!HasFailure()) {
    fs::remove_all(out / "inputs");
    fs::remove_all(dir / "profile");
  }
}


// A character's own glTF written back by `facerig run` ("target": {"onto": "skin"}): the report
// plays it beside the two rigs, textured, with its eyes, and its face moves from frame 0 to 15.
TEST(ViewerBrowser, CharacterWrittenBackPlays) {
  const std::string chromium = "/usr/bin/chromium";
  const fs::path modules = FACERIG_VIEWER_NODE_MODULES;
  if (!fs::exists(chromium) || !fs::exists(modules / "playwright-core/index.mjs")) {
    if (std::getenv("CI")) FAIL() << "chromium or playwright-core missing in CI; run scripts/install-deps";
    GTEST_SKIP() << "chromium or playwright-core is not installed (scripts/install-deps)";
  }
  const fs::path dir = TempDir("character");
  ASSERT_EQ(Shell(std::string(FACERIG_BINARY) + " synth --out '" + (dir / "a").string() +
                  "' --resolution 8000 --no-captures --no-obj --texture-size 256 --expressions jaw_open > '" +
                  (dir / "synth.log").string() + "' 2>&1"), 0) << Slurp(dir / "synth.log");
  BuildCharacter((dir / "character.glb").string(), 8000);  // a head of two primitives
  nlohmann::json frames = nlohmann::json::array();
  for (int k = 0; k < 20; ++k)
    frames.push_back({{"name", "f" + std::to_string(k)}, {"weights", {{"jaw_open", k / 19.0}}}});
  const nlohmann::json config = {
      {"format", "facerig.pipeline"}, {"version", 1}, {"out", "out"},
      {"actor", {{"mesh", "a/neutral.ply"}, {"landmarks_truth", "a/landmarks_gt.json"},
                 {"motion", {{"shapes", "a/expressions"}, {"frames", frames}}}}},
      {"target", {{"mesh", "character.glb"}, {"onto", "skin"}}},
      {"stages", {{"landmarks", {{"dlib", false}}}, {"sample", {{"count", 150}}}}}};
  std::ofstream(dir / "run.json") << config.dump(2);
  ASSERT_EQ(Shell("cd '" + dir.string() + "' && " + FACERIG_BINARY + " run --quiet --config run.json > run.log 2>&1"), 0)
      << Slurp(dir / "run.log");
  const fs::path out = dir / "out";
  const nlohmann::json report = nlohmann::json::parse(Slurp(out / "report.json"));
  const nlohmann::json* onto = nullptr;
  for (const auto& st : report["stages"])
    if (st["stage"] == "retarget onto the character") onto = &st;
  ASSERT_NE(onto, nullptr);
  EXPECT_EQ((*onto)["as"], "skin");
  EXPECT_EQ((*onto)["host_node"], "Head");
  const std::string glb = (out / "character_animated.glb").string();
  if (fs::exists(modules / "gltf-validator")) {
    const std::string log = glb + ".validator.txt";
    EXPECT_EQ(Shell("NODE_PATH='" + modules.string() + "' node '" + FACERIG_GLTF_VALIDATOR_JS + "' '" + glb +
                    "' > '" + log + "' 2>&1"), 0) << Slurp(log);
    EXPECT_NE(Slurp(log).find("errors=0"), std::string::npos) << Slurp(log);
  }
  const fs::path shots = dir / "shots", result_file = dir / "browser.json";
  ASSERT_EQ(Shell("timeout 450 node '" + std::string(FACERIG_BROWSER_CHECK_JS) + "' --dir '" + out.string() +
                  "' --shots '" + shots.string() + "' --profile '" + (dir / "profile").string() +
                  "' --modules '" + modules.string() + "' --chromium " + chromium + " --result '" +
                  result_file.string() + "' > '" + (dir / "browser.log").string() + "' 2>&1"), 0)
      << Slurp(dir / "browser.log");
  const nlohmann::json r = nlohmann::json::parse(Slurp(result_file));
  ASSERT_TRUE(r.value("completed", false)) << r.value("failure", std::string());
  for (const auto& m : r["console"]) EXPECT_NE(m["type"], "error") << m.dump();
  EXPECT_TRUE(r["page_errors"].empty()) << r["page_errors"].dump(1);
  for (const char* mode : {"http_ready", "file_ready"}) {
    const auto& st = r["steps"][mode];
    ASSERT_TRUE(st["ready"].get<bool>()) << mode << ": " << st.dump();
    ASSERT_EQ(st["models"].size(), 3u) << mode;
    EXPECT_EQ(st["models"][2]["frames"], 20) << st["models"][2].dump();
    EXPECT_TRUE(st["models"][2]["eightInfluences"].get<bool>()) << st["models"][2].dump();
  }
  EXPECT_TRUE(r["steps"]["http_advance"]["advanced"].get<bool>());
  ASSERT_EQ(r["rects"].size(), 3u);
  const cv::Mat f0 = cv::imread((shots / "frame0.png").string()), f15 = cv::imread((shots / "frame15.png").string());
  ASSERT_FALSE(f0.empty() || f15.empty());
  const ViewStats v = Analyse(f15, r["rects"][2]);
  std::printf("%s\n", Describe("frame15", 2, v).c_str());
  EXPECT_GT(v.coverage, 0.1) << Describe("frame15", 2, v);
  EXPECT_GT(v.luma_sd, 8.0) << Describe("frame15", 2, v);
  // The character's texture (orange, BGR 60 110 200) on its face, not the untextured grey.
  EXPECT_GT(v.mean_bgr[2], v.mean_bgr[0] + 20) << Describe("frame15", 2, v);
  const double moved = Changed(f0, f15, r["rects"][2]);
  std::printf("character view: %.4f of the pixels changed from frame 0 to 15\n", moved);
  EXPECT_GT(moved, 0.003) << "the character's face did not move";
  // The character's view at frames 0 and 15 side by side: the README's picture.
  const nlohmann::json& rect = r["rects"][2];
  const cv::Rect box(static_cast<int>(rect["x"].get<double>()), static_cast<int>(rect["y"].get<double>()),
                     static_cast<int>(rect["width"].get<double>()), static_cast<int>(rect["height"].get<double>()));
  cv::Mat pair;
  cv::hconcat(f0(box & cv::Rect(0, 0, f0.cols, f0.rows)), f15(box & cv::Rect(0, 0, f15.cols, f15.rows)), pair);
  cv::imwrite((dir / "character_frames.png").string(), pair);
  std::printf("character view, frames 0 and 15: %s\n", (dir / "character_frames.png").c_str());
  if (!HasFailure()) fs::remove_all(dir / "profile");
}

}  // namespace
}  // namespace facerig
