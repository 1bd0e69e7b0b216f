#include "cli/stage_common.h"

#include <cstdio>
#include <filesystem>

#include "capture/colmap_io.h"
#include "capture/multiview_capture.h"
#include "capture/point_cloud_mesh.h"
#include "capture/stereo_capture.h"
#include "capture/structured_light_capture.h"
#include "cli/cli_common.h"
#include "core/progress.h"

namespace facerig {

double SecondsSince(StageClock::time_point since) {
  return std::chrono::duration<double>(StageClock::now() - since).count();
}

std::string JoinPath(const std::string& dir, const std::string& name) {
  return (std::filesystem::path(dir) / name).string();
}

std::string FixedDecimals(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

void StageLog::Done(const std::string& name, StageClock::time_point t0, nlohmann::json details) const {
  const double s = SecondsSince(t0);
  details["stage"] = name;
  details["seconds"] = s;
  LogInfo(prefix + ": " + name + " (" + FixedDecimals(s, seconds_digits) + " s)");
  stages.push_back(details);
}

Mesh CaptureFace(CaptureKind kind, const std::string& path, const std::string& units) {
  Mesh mesh;
  switch (kind) {
    case CaptureKind::kStructuredLight: mesh = CaptureStructuredLight(path); break;
    case CaptureKind::kStereo: mesh = CaptureStereo(path); break;
    case CaptureKind::kMultiview: mesh = CaptureMultiview(path); break;
    case CaptureKind::kColmap: mesh = CaptureColmap(path); break;
    case CaptureKind::kPoints: mesh = CapturePoints(path); break;
  }
  if (kind == CaptureKind::kColmap || kind == CaptureKind::kPoints) mesh.V *= UnitsToMillimetres(units);
  CheckFaceSize(mesh, 1.0, "the reconstruction of " + path);
  return mesh;
}

nlohmann::json CleanReportFile(const CleanReport& report, const std::string& input,
                               const std::string& output) {
  nlohmann::json j = ToJson(report);
  j["format"] = "facerig.clean_report";
  j["version"] = 1;
  j["input"] = input;
  j["output"] = output;
  return j;
}

nlohmann::json CleanStageDetails(const CleanReport& report, const Mesh& cleaned,
                                 const std::string& output) {
  return {{"out", output},
          {"vertices_before", report.vertices_before},
          {"vertices", cleaned.num_vertices()},
          {"faces", cleaned.num_faces()},
          {"holes_filled", report.holes_filled},
          {"islands_removed", report.islands_removed}};
}

int MostMovingFrame(const std::vector<RowMatrixX3d>& displacements) {
  int shown = 0;
  double most = -1;
  for (size_t f = 0; f < displacements.size(); ++f) {
    const double m = displacements[f].rowwise().norm().mean();
    if (m > most) most = m, shown = static_cast<int>(f);
  }
  return shown;
}

}  // namespace facerig
