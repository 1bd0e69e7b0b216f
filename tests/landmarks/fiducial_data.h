// Faces with known fiducials shared by the landmark tests and the landmarks_table tool:
// synthetic faces in random pose, unit and noise with holes (RunSynth), cleaned captured scans
// of the built-in identities (ScanOf), ICT-FaceKit with its Multi-PIE vertices (LoadIct,
// ScoreIct), and per-landmark error tables (mm).
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "capture/clean_mesh.h"
#include "capture/stereo_capture.h"
#include "capture/structured_light_capture.h"
#include "core/mesh_io.h"
#include "fixtures/capture_rigs.h"
#include "fixtures/synthface.h"
#include "landmarks/detect_fiducials.h"
#include "landmarks/preview.h"
#include "tests/extract_archive.h"

namespace facerig::testing {

struct Pose {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  double mm_per_unit;
};

inline Pose RandomPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Vector3d axis(u(rng), u(rng), u(rng));
  axis.normalize();
  const double angle = M_PI * u(rng);
  const double units[] = {1.0, 10.0, 100.0, 1000.0};
  Pose p;
  p.R = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  p.mm_per_unit = units[std::uniform_int_distribution<int>(0, 3)(rng)];
  p.t = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 300.0;  // mm
  return p;
}

// mesh_units = (R * p_mm + t) / mm_per_unit
inline Mesh ApplyPose(const Mesh& m, const Pose& p, double noise_mm, std::mt19937& rng) {
  Mesh out = m;
  std::normal_distribution<double> n(0.0, noise_mm);
  for (int i = 0; i < m.num_vertices(); ++i) {
    Eigen::Vector3d q = m.V.row(i).transpose();
    if (noise_mm > 0) q += Eigen::Vector3d(n(rng), n(rng), n(rng));
    out.V.row(i) = ((p.R * q + p.t) / p.mm_per_unit).transpose();
  }
  if (m.has_normals()) out.N = (m.N * p.R.transpose()).eval();
  if (noise_mm > 0) UpdateNormals(out);
  return out;
}

// Removes the faces around a few random points away from the fiducials ("a few holes").
inline Mesh PunchHoles(const Mesh& m, const std::vector<GroundTruthLandmark>& gt, int count,
                std::mt19937& rng) {
  std::vector<bool> keep(m.num_faces(), true);
  std::uniform_int_distribution<int> pick(0, m.num_vertices() - 1);
  int made = 0;
  for (int attempt = 0; attempt < 1000 && made < count; ++attempt) {
    const Eigen::Vector3d c = m.V.row(pick(rng)).transpose();
    bool near = false;
    for (const auto& g : gt) near |= (g.position - c).norm() < 25.0;
    if (near) continue;
    for (int f = 0; f < m.num_faces(); ++f)
      if ((m.V.row(m.F(f, 0)).transpose() - c).norm() < 2.5) keep[f] = false;
    ++made;
  }
  // Keep every vertex (and so the ground-truth vertex indices); drop only faces.
  Mesh full = m;
  int n = 0;
  for (bool k : keep) n += k;
  full.F.resize(n, 3);
  if (m.has_uvs()) full.FUV.resize(n, 3);
  for (int f = 0, j = 0; f < m.num_faces(); ++f) {
    if (!keep[f]) continue;
    full.F.row(j) = m.F.row(f);
    if (m.has_uvs()) full.FUV.row(j) = m.FUV.row(f);
    ++j;
  }
  full.N.resize(0, 3);
  UpdateNormals(full);
  return full;
}

struct ErrorTable {
  std::map<std::string, std::vector<double>> err;
  std::map<std::string, int> missing;
  std::map<std::string, std::map<std::string, int>> cues;  ///< landmark -> cue -> count
  void Add(const std::string& name, double e, const std::string& cue = "") {
    err[name].push_back(e);
    if (!cue.empty()) cues[name][cue]++;
  }
  double OverallMean() const {
    double s = 0;
    int n = 0;
    for (const auto& [name, v] : err)
      for (double x : v) s += x, ++n;
    return n ? s / n : 0.0;
  }
  double OverallMax() const {
    double m = 0;
    for (const auto& [name, v] : err)
      for (double x : v) m = std::max(m, x);
    return m;
  }
  void Print(const std::string& title) const {
    std::printf("\n%s\n%-18s %5s %7s %7s %7s %5s\n", title.c_str(), "landmark", "n", "mean",
                "p95", "max", "miss");
    double all = 0;
    int n = 0;
    for (const auto& [name, v] : err) {
      std::vector<double> s = v;
      std::sort(s.begin(), s.end());
      double m = 0;
      for (double x : s) m += x;
      all += m;
      n += s.size();
      m /= s.size();
      const double p95 = s[std::min(s.size() - 1, static_cast<size_t>(0.95 * s.size()))];
      const auto it = missing.find(name);
      std::printf("%-18s %5zu %7.2f %7.2f %7.2f %5d\n", name.c_str(), s.size(), m, p95, s.back(),
                  it == missing.end() ? 0 : it->second);
    }
    for (const auto& [name, c] : missing)
      if (!err.count(name)) std::printf("%-18s %5d %7s %7s %7s %5d\n", name.c_str(), 0, "-", "-", "-", c);
    std::printf("%-18s %5d %7.2f\n", "all", n, n ? all / n : 0.0);
  }
  double Mean(const std::string& name) const {
    const auto& v = err.at(name);
    double m = 0;
    for (double x : v) m += x;
    return m / v.size();
  }
  double Percentile(const std::string& name, double q) const {
    std::vector<double> s = err.at(name);
    std::sort(s.begin(), s.end());
    return s[std::min(s.size() - 1, static_cast<size_t>(q * s.size()))];
  }
  double Max(const std::string& name) const {
    return *std::max_element(err.at(name).begin(), err.at(name).end());
  }
};

// What a sweep run writes besides its table (the tool's flags; tests leave it empty).
struct SweepDebug {
  std::string only;         ///< "id:expr,id,..." scores only these faces
  std::string dump;         ///< TSV file, one row per landmark
  std::string preview_dir;  ///< a landmark preview per face, with the truth as gt_*
  bool verbose = false;     ///< notes, frame errors and every error over 2 mm
  std::function<void(DetectLandmarksOptions*)> options;  ///< edits the detector's options
};

inline ErrorTable RunSynth(bool use_dlib, int resolution, const std::vector<int>& identities,
                    bool all_expressions, int seed, bool textured = true,
                    const SweepDebug& debug = {}) {
  std::mt19937 rng(seed);
  ErrorTable table;
  SynthFaceOptions so;
  so.resolution = resolution;
  so.texture_size = textured ? 512 : 0;
  std::vector<ExpressionWeights> exprs = {{}};
  if (all_expressions)
    for (const auto& e : ExpressionNames()) exprs.push_back({{e, 1.0}});
  DetectLandmarksOptions opt;
  opt.use_dlib = use_dlib;
  if (debug.options) debug.options(&opt);
  opt.output_dlib68 = false;
  opt.dlib.yaw_deg = {0.0};  // one frontal view keeps the test fast
  FILE* dump = debug.dump.empty() ? nullptr : std::fopen(debug.dump.c_str(), "w");
  for (int id : identities) {
    for (const auto& w : exprs) {
      const SynthFace face = GenerateSynthFace(BuiltinIdentity(id), w, so);
      const Pose p = RandomPose(rng);
      Mesh m = PunchHoles(face.mesh, face.landmarks, 3, rng);
      m = ApplyPose(m, p, 0.1, rng);
      const std::string expr = w.empty() ? "neutral" : w.begin()->first;
      // debug.only = "id:expr,id:expr,id" runs only those faces (the others are still
      // generated, so the random poses stay those of the full sweep).
      if (!debug.only.empty()) {
        const std::string list = "," + debug.only + ",";
        if (list.find("," + std::to_string(id) + ",") == std::string::npos &&
            list.find("," + std::to_string(id) + ":" + expr + ",") == std::string::npos)
          continue;
      }
      DetectLandmarksReport rep;
      const auto lms = DetectLandmarks(m, opt, &rep);
      if (debug.verbose) {
        for (const auto& note : rep.notes)
          std::printf("  id %d expr %s note: %s\n", id, expr.c_str(), note.c_str());
        const auto deg = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
          return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180 / M_PI;
        };
        std::printf("  id %d expr %s frame: forward error %.2f deg, up error %.2f deg\n", id,
                    expr.c_str(), deg(rep.frame.forward, p.R.col(2)),
                    deg(rep.frame.up, p.R.col(1)));
      }
      if (!debug.preview_dir.empty()) {
        // The preview with the detections and the ground truth ("gt_" labels).
        std::vector<Landmark> all = lms;
        for (const auto& g : face.landmarks) {
          Landmark l;
          l.name = "gt_" + g.name;
          l.vertex = g.vertex;
          l.position = p.R * g.position + p.t;
          l.cue = "truth";
          all.push_back(l);
        }
        WriteLandmarkPreview(debug.preview_dir + "/id" + std::to_string(id) + "_" + expr + ".png",
                             m, rep.frame, all);
      }
      for (size_t k = 0; k < face.landmarks.size(); ++k) {
        const auto& g = face.landmarks[k];
        const Landmark& lm = lms[k];
        if (lm.name != g.name) throw std::logic_error("landmark order: " + lm.name + " at " + g.name);
        if (!lm.found()) {
          table.missing[g.name]++;
          if (dump)
            std::fprintf(dump, "%d\t%s\t%s\tmissing\tnan\tnan\tnan\tnan\t%.3f\t%.3f\t%.3f\t0\n", id,
                         expr.c_str(), g.name.c_str(), g.position.x(), g.position.y(),
                         g.position.z());
          continue;
        }
        // Back to the head frame (mm).
        const Eigen::Vector3d q = p.R.transpose() * (lm.position - p.t);
        const double e = (q - g.position).norm();
        table.Add(g.name, e, lm.cue);
        if (dump)  // one row per landmark
          std::fprintf(dump, "%d\t%s\t%s\t%s\t%.3f\t%.3f\t%.3f\t%.3f\t%.3f\t%.3f\t%.3f\t%.2f\n",
                       id, expr.c_str(), g.name.c_str(), lm.cue.c_str(), e, q.x(), q.y(), q.z(),
                       g.position.x(), g.position.y(), g.position.z(), lm.confidence);
        if (e > 2.0 && debug.verbose)
          std::printf("  id %d expr %s: %s error %.2f mm (cue %s) at %.1f %.1f %.1f, truth %.1f "
                      "%.1f %.1f\n",
                      id, expr.c_str(), g.name.c_str(), e, lm.cue.c_str(), q.x(), q.y(), q.z(),
                      g.position.x(), g.position.y(), g.position.z());
      }
    }
  }
  if (dump) std::fclose(dump);
  return table;
}

// ---------------------------------------------------------------------------------------------
// Captured scans of the built-in identities, made as `facerig demo` makes the actor's
// (cli/cmd_demo.cc).

constexpr int kDemoFaceResolution = 30000;
constexpr int kDemoCleanVertices = 60000;
constexpr double kDemoStereoSpikeThreshold = 12.0;

// The cleaned scan of built-in identity `id` by `kind` ("sl" or "stereo"), from the cache or
// rendered, reconstructed and cleaned now; `truth` gets the face's true fiducials.
inline Mesh ScanOf(int id, const std::string& kind, const std::string& cache,
            std::vector<GroundTruthLandmark>* truth) {
  SynthFaceOptions so;
  so.resolution = kDemoFaceResolution;
  const SynthFace face = GenerateSynthFace(BuiltinIdentity(id), {}, so);
  *truth = face.landmarks;
  const std::string dir = cache + "/id" + std::to_string(id);
  const std::string clean_path = dir + "/" + kind + "_clean.ply";
  if (std::filesystem::exists(clean_path)) return ReadMesh(clean_path);
  std::filesystem::create_directories(dir);
  const std::string capture_dir = dir + "/" + kind;
  Mesh scan;
  CleanOptions co;
  co.target_vertices = kDemoCleanVertices;
  if (kind == "sl") {
    WriteStructuredLightCapture(face.mesh, capture_dir);
    scan = CaptureStructuredLight(capture_dir);
  } else {
    WriteStereoCapture(face.mesh, capture_dir);
    scan = CaptureStereo(capture_dir);
    co.spike_threshold = kDemoStereoSpikeThreshold;
  }
  std::filesystem::remove_all(capture_dir);
  CleanMesh(scan, co);
  WriteMesh(clean_path, scan);
  return ReadMesh(clean_path);  // as a later run reads it (float positions)
}

// ---------------------------------------------------------------------------------------------
// ICT-FaceKit.

struct Ict {
  Mesh neutral;  // face + head (vertices 0..11247), mm
  std::vector<int> lm68;
  std::map<std::string, RowMatrixX3d> deltas;  // expression deltas (mm)
  std::vector<RowMatrixX3d> id_modes;          // identity deltas (mm)
};

inline const std::string kIctDir = std::string(FACERIG_SHARED_DATA) + "/ict-facekit";

inline Mesh IctSubset(const Mesh& full) {
  std::vector<bool> keep(full.num_faces(), false);
  for (int f = 0; f < full.num_faces(); ++f)
    keep[f] = full.F.row(f).maxCoeff() < 11248;
  Mesh m;
  m.V = full.V.topRows(11248);
  int n = 0;
  for (bool k : keep) n += k;
  m.F.resize(n, 3);
  int j = 0;
  for (int f = 0; f < full.num_faces(); ++f)
    if (keep[f]) m.F.row(j++) = full.F.row(f);
  UpdateNormals(m);
  return m;
}

// The ICT neutral with 12 expressions (all 57 with all_expressions, from the first call) and,
// with identities, the 30 first identity modes.
inline const Ict* LoadIct(bool identities, bool all_expressions = false) {
  static std::unique_ptr<Ict> ict;
  static bool have_ids = false;
  if (!std::filesystem::exists(kIctDir + "/generic_neutral_mesh.obj")) return nullptr;
  ReadMeshOptions ro;
  ro.load_texture = false;
  ro.scale = 10.0;  // cm -> mm
  if (!ict) {
    ict = std::make_unique<Ict>();
    const Mesh full = ReadMesh(kIctDir + "/generic_neutral_mesh.obj", ro);
    ict->neutral = IctSubset(full);
    std::ifstream in(kIctDir + "/landmarks_multipie68_vertex_indices.txt");
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream ss(line);
      int v;
      while (ss >> v) ict->lm68.push_back(v);
      break;
    }
    const std::string dir = std::string(FACERIG_TEST_TMP) + "/ict_expressions_lm";
    if (!facerig::testing::ExtractArchiveOnce(kIctDir + "/expressions.tar.xz", dir)) return nullptr;
    std::vector<std::string> names = {"jawOpen", "mouthSmile_L", "mouthSmile_R", "mouthPucker",
                                      "browInnerUp_L", "eyeBlink_L", "eyeBlink_R", "mouthFunnel",
                                      "cheekPuff_L", "mouthLeft", "noseSneer_L", "mouthStretch_R"};
    if (all_expressions) {
      // Every expression of the archive (a wider set than the test's 12).
      names.clear();
      for (const auto& f : std::filesystem::directory_iterator(dir))
        if (f.path().extension() == ".obj") names.push_back(f.path().stem().string());
      std::sort(names.begin(), names.end());
    }
    for (const auto& e : names) {
      const Mesh m = ReadMesh(dir + "/" + e + ".obj", ro);
      ict->deltas[e] = m.V.topRows(11248) - ict->neutral.V;
    }
  }
  if (identities && !have_ids) {
    const std::string dir = std::string(FACERIG_TEST_TMP) + "/ict_identities_lm";
    if (!facerig::testing::ExtractArchiveOnce(kIctDir + "/identities.tar.xz", dir)) return nullptr;
    for (int i = 0; i < 30; ++i) {
      char name[64];
      std::snprintf(name, sizeof(name), "/identity%03d.obj", i);
      const Mesh m = ReadMesh(dir + name, ro);
      ict->id_modes.push_back(m.V.topRows(11248) - ict->neutral.V);
    }
    have_ids = true;
  }
  return ict.get();
}

// Multi-PIE counterparts of the fiducials (ICT's 68 markup).
const std::map<std::string, int>& IctFiducials() {
  static const std::map<std::string, int> m = {
      {"pronasale", 30},      {"subnasale", 33},      {"exocanthion_r", 36},
      {"endocanthion_r", 39}, {"endocanthion_l", 42}, {"exocanthion_l", 45},
      {"cheilion_r", 48},     {"cheilion_l", 54},     {"labrale_superius", 51},
      {"labrale_inferius", 57}};
  return m;
}

inline void ScoreIct(const Mesh& m, const std::vector<int>& lm68, const std::vector<Landmark>& lms,
              ErrorTable* fid, ErrorTable* d68) {
  for (const auto& [name, k] : IctFiducials()) {
    const Landmark* lm = nullptr;
    for (const auto& l : lms)
      if (l.name == name) lm = &l;
    if (!lm || !lm->found()) {
      fid->missing[name]++;
      continue;
    }
    fid->Add(name, (lm->position - m.V.row(lm68[k]).transpose()).norm(), lm->cue);
  }
  if (!d68) return;
  for (int k = 17; k < 68; ++k) {
    char buf[16];
    std::snprintf(buf, sizeof(buf), "dlib68_%02d", k);
    const Landmark* lm = nullptr;
    for (const auto& l : lms)
      if (l.name == buf) lm = &l;
    if (!lm) {
      d68->missing[buf]++;
      continue;
    }
    d68->Add(buf, (lm->position - m.V.row(lm68[k]).transpose()).norm());
  }
}

// The ICT neutral, its loaded expressions and `identities` random identities (30 modes,
// standard normal coefficients, seed 3), named "neutral", the expression, "identityN".
inline std::vector<std::pair<std::string, Mesh>> IctFaces(const Ict& ict, int identities) {
  std::vector<std::pair<std::string, Mesh>> faces;
  faces.emplace_back("neutral", ict.neutral);
  for (const auto& [name, d] : ict.deltas) {
    Mesh m = ict.neutral;
    m.V += d;
    UpdateNormals(m);
    faces.emplace_back(name, m);
  }
  std::mt19937 rng(3);
  std::normal_distribution<double> nd(0.0, 1.0);
  for (int i = 0; i < (ict.id_modes.empty() ? 0 : identities); ++i) {
    Mesh m = ict.neutral;
    for (const auto& mode : ict.id_modes) m.V += nd(rng) * mode;
    UpdateNormals(m);
    faces.emplace_back("identity" + std::to_string(i), m);
  }
  return faces;
}

}  // namespace facerig::testing
