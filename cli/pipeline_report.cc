// report.md of `facerig run` (cli/pipeline.h): the stages and every error summary as tables.
#include <cstdio>
#include <functional>
#include <map>
#include <sstream>

#include "cli/pipeline.h"

namespace facerig {

using nlohmann::json;

std::string PipelineReportMarkdown(const json& report) {
  std::ostringstream md;
  auto num = [](const json& v) -> std::string {
    if (v.is_number_integer()) return std::to_string(v.get<long long>());
    if (v.is_number()) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.4g", v.get<double>());
      return buf;
    }
    if (v.is_string()) return v.get<std::string>();
    return v.dump();
  };
  md << "# facerig report\n\n";
  if (report.contains("config")) md << "Pipeline file: `" << num(report["config"]) << "`  \n";
  if (report.contains("out")) md << "Output folder: `" << num(report["out"]) << "`  \n";
  if (report.contains("total_seconds")) md << "Total: " << num(report["total_seconds"]) << " s\n";
  md << "\n## Stages\n\n| stage | seconds | what it did |\n|---|---|---|\n";
  const json stages = report.value("stages", json::array());
  for (const auto& st : stages) {
    std::string what;
    for (const auto& [k, v] : st.items()) {
      if (k == "stage" || k == "seconds" || v.is_object() || v.is_array()) continue;
      what += (what.empty() ? "" : ", ") + k + " " + num(v);
    }
    md << "| " << st.value("stage", std::string("?")) << " | "
       << (st.contains("seconds") ? num(st["seconds"]) : "") << " | " << what << " |\n";
  }
  // Error summaries: objects with at least two of mean/median/p95/max/rms (as report.html).
  md << "\n## Accuracy (mm)\n\n| stage | what | mean | median | p95 | max | rms |\n|---|---|---|---|---|---|---|\n";
  int rows = 0;
  std::function<void(const json&, const std::string&, const std::string&)> walk =
      [&](const json& v, const std::string& stage, const std::string& path) {
        if (!v.is_object()) return;
        int n = 0;
        std::map<std::string, std::string> cells;
        for (const char* key : {"mean", "median", "p95", "max", "rms"}) {
          for (const auto& k : {std::string(key), std::string(key) + "_mm"})
            if (v.contains(k) && v[k].is_number()) {
              cells[key] = num(v[k]);
              ++n;
              break;
            }
        }
        if (n >= 2) {
          md << "| " << stage << " | " << (path.empty() ? "(stage)" : path);
          for (const char* key : {"mean", "median", "p95", "max", "rms"}) md << " | " << cells[key];
          md << " |\n";
          ++rows;
        }
        for (const auto& [k, c] : v.items())
          if (c.is_object()) walk(c, stage, path.empty() ? k : path + " > " + k);
      };
  for (const auto& st : stages) walk(st, st.value("stage", std::string("?")), "");
  if (rows == 0) md << "| (no ground truth) | | | | | | |\n";
  if (report.contains("viewer") && report["viewer"].contains("html"))
    md << "\nViewer: `" << num(report["viewer"]["html"]) << "`\n";
  return md.str();
}

}  // namespace facerig
