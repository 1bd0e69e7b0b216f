// landmarks_table: per-fiducial error of DetectLandmarks (mm) on three sets of faces with known
// landmarks, so a change to the detector is judged on all of them at once:
//  - scans: the structured-light and stereo captures of the built-in identities rendered,
//    reconstructed and cleaned as `facerig demo` does (30k-vertex face, clean decimating to
//    60k vertices; stereo with the spike rule at 12 median edges), against the synthetic
//    ground truth; the cleaned scans are cached under --cache and reused;
//  - sweep: the synthetic sweep of Fiducials.SyntheticFacesGeometry (random pose, units,
//    noise, holes; one frontal dlib view);
//  - real: ICT-FaceKit (neutral, 12 expressions, 6 identities; the Multi-PIE vertices) and
//    the MediaPipe canonical face (its vertex table), fiducials and dlib68 17..67; the Lee
//    Perry-Smith scan (no truth: found / missing and cues).
// Usage: landmarks_table [--sets scans,sweep,real] [--ids 0,1] [--kinds sl,stereo]
//   [--sweep-ids 0,1] [--sweep-neutral] [--sweep-grey] [--sweep-res N] [--ict-all]
//   [--cache DIR] [--markdown FILE] [--verbose]
//   [--dump FILE.tsv] [--preview-dir DIR] [--no-dlib]
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "capture/clean_mesh.h"
#include "capture/stereo_capture.h"
#include "capture/structured_light_capture.h"
#include "core/atomic_file.h"
#include "core/landmark_names.h"
#include "core/mesh_io.h"
#include "fixtures/capture_rigs.h"
#include "fixtures/synthface.h"
#include "landmarks/detect_fiducials.h"
#include "landmarks/face_frame.h"
#include "landmarks/preview.h"
#include "tests/landmarks/fiducial_data.h"
#include "tests/retarget/other_targets.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;
using testing::ErrorTable;

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

struct Flags {
  std::set<std::string> sets = {"scans", "sweep", "real"};
  std::vector<int> ids, sweep_ids;
  std::vector<std::string> kinds = {"sl", "stereo"};
  bool sweep_neutral = false;
  bool sweep_grey = false;       ///< sweep faces without texture
  int sweep_resolution = 20000;  ///< sweep mesh vertices
  bool ict_all = false;          ///< ICT: the neutral and all 57 expressions, no identities
  bool use_dlib = true;
  std::string cache = std::string(FACERIG_TEST_TMP) + "/landmarks_scans";
  std::string markdown;
  testing::SweepDebug debug;
};

DetectLandmarksOptions ScanOptions(const Flags& f) {
  DetectLandmarksOptions o;
  o.mm_per_unit = 1.0;  // as the pipeline runs it on a cleaned scan
  o.use_dlib = f.use_dlib;
  o.output_dlib68 = f.use_dlib;
  if (f.debug.options) f.debug.options(&o);
  return o;
}

void Report(const std::string& title, const ErrorTable& t, std::string* md) {
  t.Print(title);
  std::printf("%-18s cues\n", "landmark");
  for (const auto& [name, cues] : t.cues) {
    std::printf("%-18s", name.c_str());
    for (const auto& [cue, n] : cues) std::printf(" %s:%d", cue.c_str(), n);
    std::printf("\n");
  }
  std::printf("%s: mean %.2f mm, max %.2f mm\n", title.c_str(), t.OverallMean(), t.OverallMax());
  if (!md) return;
  char buf[256];
  *md += "\n### " + title + "\n\n| landmark | n | mean | p95 | max | missing | cues |\n|---|---|---|---|---|---|---|\n";
  for (const auto& [name, v] : t.err) {
    std::string cues;
    if (t.cues.count(name))
      for (const auto& [cue, n] : t.cues.at(name))
        cues += (cues.empty() ? "" : ", ") + cue + " " + std::to_string(n);
    const auto miss = t.missing.find(name);
    std::snprintf(buf, sizeof(buf), "| %s | %zu | %.2f | %.2f | %.2f | %d | %s |\n", name.c_str(),
                  v.size(), t.Mean(name), t.Percentile(name, 0.95), t.Max(name),
                  miss == t.missing.end() ? 0 : miss->second, cues.c_str());
    *md += buf;
  }
  std::snprintf(buf, sizeof(buf), "| all | | %.2f | | %.2f | | |\n", t.OverallMean(), t.OverallMax());
  *md += buf;
}

void RunScans(const Flags& f, std::string* md) {
  for (const std::string& kind : f.kinds) {
    ErrorTable t;
    for (int id : f.ids) {
      std::vector<GroundTruthLandmark> truth;
      const auto t0 = std::chrono::steady_clock::now();
      const Mesh scan = testing::ScanOf(id, kind, f.cache, &truth);
      DetectLandmarksReport rep;
      const std::vector<Landmark> lms = DetectLandmarks(scan, ScanOptions(f), &rep);
      std::vector<Landmark> preview = lms;
      for (const auto& g : truth) {
        const Landmark* lm = nullptr;
        for (const auto& l : lms)
          if (l.name == g.name) lm = &l;
        if (!lm || !lm->found()) {
          t.missing[g.name]++;
          continue;
        }
        const double e = (lm->position - g.position).norm();
        t.Add(g.name, e, lm->cue);
        const auto k = testing::IctFiducials().find(g.name);
        if (f.debug.verbose && rep.dlib.found() && k != testing::IctFiducials().end() &&
            rep.dlib.vertex[k->second] >= 0)
          std::printf("  %s id %d: %s dlib's point %.2f mm off\n", kind.c_str(), id,
                      g.name.c_str(), (rep.dlib.points[k->second] - g.position).norm());
        if (f.debug.verbose && e > 2.0)
          std::printf("  %s id %d: %s error %.2f mm (cue %s) at %.1f %.1f %.1f, truth %.1f %.1f %.1f\n",
                      kind.c_str(), id, g.name.c_str(), e, lm->cue.c_str(), lm->position.x(),
                      lm->position.y(), lm->position.z(), g.position.x(), g.position.y(),
                      g.position.z());
        Landmark gt;
        gt.name = "gt_" + g.name;
        gt.position = g.position;
        gt.vertex = lm->vertex;
        gt.cue = "truth";
        preview.push_back(gt);
      }
      if (f.debug.verbose)
        for (const auto& note : rep.notes) std::printf("  %s id %d note: %s\n", kind.c_str(), id, note.c_str());
      if (!f.debug.preview_dir.empty())
        WriteLandmarkPreview(f.debug.preview_dir + "/scan_" + kind + "_id" + std::to_string(id) + ".png",
                             scan, rep.frame, preview);
      std::printf("  %s id %d: %d vertices, %.1f s\n", kind.c_str(), id, scan.num_vertices(),
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    Report(std::string("Scans: ") + (kind == "sl" ? "structured light" : "stereo") +
               ", built-in identities, cleaned to 60k vertices",
           t, md);
  }
}

void RunSweep(const Flags& f, std::string* md) {
  const ErrorTable t = testing::RunSynth(f.use_dlib, f.sweep_resolution, f.sweep_ids,
                                         !f.sweep_neutral, 11, !f.sweep_grey, f.debug);
  Report(f.sweep_neutral ? "Synthetic sweep (neutral faces)"
                         : "Synthetic sweep (neutral + every expression)",
         t, md);
}

void Dlib68Mean(const std::string& title, const ErrorTable& d68) {
  std::printf("%s dlib68 17..67 mean %.2f mm, max %.2f mm\n", title.c_str(), d68.OverallMean(),
              d68.OverallMax());
}

void RunReal(const Flags& f, std::string* md) {
  DetectLandmarksOptions opt;
  opt.use_dlib = f.use_dlib;
  opt.output_dlib68 = f.use_dlib;
  if (f.debug.options) f.debug.options(&opt);
  if (const testing::Ict* ict = testing::LoadIct(true, f.ict_all)) {
    ErrorTable fid, d68;
    for (const auto& [name, m] : testing::IctFaces(*ict, f.ict_all ? 0 : 6)) {
      DetectLandmarksReport rep;
      const auto lms = DetectLandmarks(m, opt, &rep);
      testing::ScoreIct(m, ict->lm68, lms, &fid, &d68);
      if (f.debug.verbose)
        for (const auto& [fname, k] : testing::IctFiducials())
          for (const auto& l : lms)
            if (l.name == fname && l.found()) {
              const double e = (l.position - m.V.row(ict->lm68[k]).transpose()).norm();
              if (e > 2.0)
                std::printf("  ICT %s: %s error %.2f mm (cue %s)\n", name.c_str(), fname.c_str(),
                            e, l.cue.c_str());
            }
      if (!f.debug.preview_dir.empty())
        WriteLandmarkPreview(f.debug.preview_dir + "/ict_" + name + ".png", m, rep.frame, lms);
    }
    Report(f.ict_all ? "ICT-FaceKit (neutral, every expression) vs Multi-PIE vertices"
                     : "ICT-FaceKit (neutral, 12 expressions, 6 identities) vs Multi-PIE vertices",
           fid, md);
    Dlib68Mean("ICT-FaceKit", d68);
    if (md) {
      char buf[128];
      std::snprintf(buf, sizeof(buf), "\nICT-FaceKit dlib68 17..67: mean %.2f mm\n", d68.OverallMean());
      *md += buf;
    }
  } else {
    std::printf("ICT-FaceKit not found under %s\n", FACERIG_SHARED_DATA);
  }
  const std::string mp = std::string(FACERIG_SHARED_DATA) + "/mediapipe-canonical/canonical_face_model.obj";
  if (fs::exists(mp)) {
    Mesh m = ReadMesh(mp);
    m.V *= EstimateMmPerUnit(m);
    DetectLandmarksOptions o = opt;
    o.mm_per_unit = 1.0;
    DetectLandmarksReport rep;
    const auto lms = DetectLandmarks(m, o, &rep);
    const std::vector<Eigen::Vector3d> table = testing::MediaPipeTablePoints(m);
    ErrorTable fid, d68;
    for (const auto& l : lms) {
      const auto it = testing::IctFiducials().find(l.name);
      if (it != testing::IctFiducials().end()) {
        if (l.found()) fid.Add(l.name, (l.position - table[it->second]).norm(), l.cue);
        else fid.missing[l.name]++;
      }
      if (l.name.rfind("dlib68_", 0) == 0 && std::stoi(l.name.substr(7)) >= 17)
        d68.Add(l.name, (l.position - table[std::stoi(l.name.substr(7))]).norm());
    }
    if (!f.debug.preview_dir.empty())
      WriteLandmarkPreview(f.debug.preview_dir + "/mediapipe.png", m, rep.frame, lms);
    Report("MediaPipe canonical face vs its vertex table", fid, md);
    Dlib68Mean("MediaPipe", d68);
    if (md) {
      char buf[128];
      std::snprintf(buf, sizeof(buf), "\nMediaPipe dlib68 17..67: mean %.2f mm\n", d68.OverallMean());
      *md += buf;
    }
  }
  const std::string lps = std::string(FACERIG_SHARED_DATA) + "/lee-perry-smith/leeperry_j3d.obj";
  if (fs::exists(lps)) {
    const Mesh m = ReadMesh(lps);
    DetectLandmarksReport rep;
    const auto lms = DetectLandmarks(m, opt, &rep);
    int found = 0;
    std::printf("\nLee Perry-Smith (no truth):");
    for (const auto& l : lms)
      if (LandmarkIndex(l.name) >= 0) {
        found += l.found();
        std::printf(" %s:%s", l.name.c_str(), l.cue.c_str());
      }
    std::printf("\nLee Perry-Smith: %d of %d fiducials found\n", found, kNumLandmarks);
    if (!f.debug.preview_dir.empty())
      WriteLandmarkPreview(f.debug.preview_dir + "/lee_perry_smith.png", m, rep.frame, lms);
  }
}

int Usage() {
  std::fprintf(stderr,
               "usage: landmarks_table [--sets scans,sweep,real] [--ids 0,1,..] [--kinds sl,stereo] "
               "[--sweep-ids 0,1,..] [--sweep-neutral] [--sweep-grey] [--sweep-res N] [--ict-all] "
               "[--only id:expr,..] [--cache DIR] "
               "[--markdown FILE] [--dump FILE.tsv] [--preview-dir DIR] [--verbose] [--no-dlib]\n");
  return 2;
}

}  // namespace
}  // namespace facerig

int main(int argc, char** argv) {
  using namespace facerig;
  Flags f;
  for (int i = 0; i < NumBuiltinIdentities(); ++i) f.ids.push_back(i), f.sweep_ids.push_back(i);
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    auto ints = [&] {
      std::vector<int> v;
      for (const auto& s : Split(next())) v.push_back(std::stoi(s));
      return v;
    };
    if (a == "--sets") {
      const auto v = Split(next());
      f.sets = std::set<std::string>(v.begin(), v.end());
    } else if (a == "--ids") {
      f.ids = ints();
    } else if (a == "--kinds") {
      f.kinds = Split(next());
    } else if (a == "--sweep-ids") {
      f.sweep_ids = ints();
    } else if (a == "--sweep-neutral") {
      f.sweep_neutral = true;
    } else if (a == "--sweep-grey") {
      f.sweep_grey = true;
    } else if (a == "--sweep-res") {
      f.sweep_resolution = std::stoi(next());
    } else if (a == "--ict-all") {
      f.ict_all = true;
    } else if (a == "--only") {
      f.debug.only = next();
    } else if (a == "--cache") {
      f.cache = next();
    } else if (a == "--markdown") {
      f.markdown = next();
    } else if (a == "--dump") {
      f.debug.dump = next();
    } else if (a == "--preview-dir") {
      f.debug.preview_dir = next();
      fs::create_directories(f.debug.preview_dir);
    } else if (a == "--verbose") {
      f.debug.verbose = true;
    } else if (a == "--no-dlib") {
      f.use_dlib = false;
    } else {
      return Usage();
    }
  }
  std::string md;
  std::string* out = f.markdown.empty() ? nullptr : &md;
  if (f.sets.count("scans")) RunScans(f, out);
  if (f.sets.count("sweep")) RunSweep(f, out);
  if (f.sets.count("real")) RunReal(f, out);
  if (out) WriteTextFileAtomically(f.markdown, md);
  return 0;
}
