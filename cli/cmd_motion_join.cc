// `facerig motion-join`: the motions of a take's chunks (`facerig track --frames`) into one
// facerig.motion, head-pose continuity across the chunk borders in --report.
#include <nlohmann/json.hpp>

#include "cli/cli_common.h"
#include "cli/commands.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/progress.h"
#include "retarget/motion_join.h"

namespace facerig {
namespace {

nlohmann::json JoinReport(const MotionJoinResult& r, size_t chunks) {
  nlohmann::json borders = nlohmann::json::array();
  for (const auto& b : r.borders)
    borders.push_back({{"frame", b.frame},
                       {"step_deg", b.step.deg},
                       {"step_mm", b.step.mm},
                       {"flagged", b.flagged}});
  return {{"format", "facerig.join_report"},
          {"version", 1},
          {"chunks", chunks},
          {"frames", r.motion.num_frames()},
          {"max_inner_step_deg", r.max_inner.deg},
          {"max_inner_step_mm", r.max_inner.mm},
          {"borders", borders},
          {"flagged", r.flagged}};
}

}  // namespace

int RunMotionJoin(int argc, char** argv) {
  CLI::App app{"Join the motions of consecutive chunks of a take (facerig track --frames) into "
               "one motion; head-pose continuity across the borders in --report",
               "facerig motion-join"};
  std::vector<std::string> in;
  std::string out, report;
  MotionJoinOptions options;
  app.add_option("--in", in, "The chunks' motion files, in frame order")->required();
  app.add_option("--out", out, "Output facerig.motion (.json)")->required();
  app.add_option("--report", report,
                 "JSON: per border the head pose's step (deg, mm) and whether it is flagged");
  app.add_option("--step-factor", options.step_factor,
                 "Flag a border step over this times the largest step inside the chunks (plus "
                 "0.5 deg / 1 mm)")
      ->capture_default_str();
  AddVerbosityFlags(app);
  return RunCommand("motion-join", app, argc, argv, [&] {
    std::vector<FeatureMotion> parts;
    for (const auto& p : in) parts.push_back(ReadMotion(p));
    const MotionJoinResult r = JoinMotions(parts, in, options);
    if (!report.empty())
      WriteTextFileAtomically(report, JoinReport(r, parts.size()).dump(2) + "\n");
    WriteMotion(out, r.motion);
    LogInfo("motion-join: " + std::to_string(parts.size()) + " chunks, " +
            std::to_string(r.motion.num_frames()) + " frames (" + std::to_string(r.flagged) +
            " borders flagged) -> " + out);
  });
}

}  // namespace facerig
