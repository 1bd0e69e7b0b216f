// Plumbing shared by the runners that chain stages in-process (`facerig run`, `facerig demo`)
// and the single-stage commands: stage timing and logging, the capture dispatch, and the
// clean stage's report.
#pragma once

#include <chrono>
#include <nlohmann/json.hpp>
#include <string>

#include "capture/clean_mesh.h"
#include "cli/stage_names.h"
#include "core/mesh.h"

namespace facerig {

using StageClock = std::chrono::steady_clock;

/// Wall seconds since `since`.
double SecondsSince(StageClock::time_point since);

/// `dir / name` as a string.
std::string JoinPath(const std::string& dir, const std::string& name);

/// `v` with `digits` decimals ("%.*f").
std::string FixedDecimals(double v, int digits);

/// The frame whose feature displacements (#F by 3 each) are largest on average.
int MostMovingFrame(const std::vector<RowMatrixX3d>& displacements);

/// The list of stages of a report: each Done() appends {"stage", "seconds", details...} to
/// `stages` (a JSON array) and logs "<prefix>: <name> (1.23 s)".
struct StageLog {
  nlohmann::json& stages;
  std::string prefix;
  int seconds_digits = 2;
  void Done(const std::string& name, StageClock::time_point t0,
            nlohmann::json details = nlohmann::json::object()) const;
};

/// The reconstruction of one capture (`facerig capture --<kind> PATH`), in mm: COLMAP
/// workspaces and point clouds are scaled by `units` (the other captures are calibrated in
/// mm). Checks the result is face-sized, naming `path`.
Mesh CaptureFace(CaptureKind kind, const std::string& path, const std::string& units);

/// The clean report file (`facerig clean --report`): "facerig.clean_report" version 1 with
/// the input and output paths.
nlohmann::json CleanReportFile(const CleanReport& report, const std::string& input,
                               const std::string& output);

/// What a report's clean stage lists: output, vertex counts before and after, faces, holes
/// filled, islands removed.
nlohmann::json CleanStageDetails(const CleanReport& report, const Mesh& cleaned,
                                 const std::string& output);

}  // namespace facerig
