#include "cli/batch_report.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/errors.h"

namespace facerig {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct Job {
  std::string stage, log, benchmark;
  std::vector<std::string> outputs;
};

// A job's state from its files: "done" (outputs exist), "failed" (a log without the outputs),
// "not run" (neither: an earlier job failed, or the run stopped).
json JobEntry(const std::string& out, const Job& j) {
  bool done = true;
  std::error_code ec;
  for (const auto& o : j.outputs) done = done && fs::exists(fs::path(out) / o, ec);
  json e = {{"stage", j.stage}, {"log", j.log}};
  if (done) {
    e["state"] = "done";
    std::ifstream b(fs::path(out) / j.benchmark);
    std::string header, row;
    if (std::getline(b, header) && std::getline(b, row)) {
      try {
        e["seconds"] = std::stod(row);
      } catch (const std::exception&) {
      }
    }
    return e;
  }
  std::ifstream log(fs::path(out) / j.log);
  if (!log) {
    e["state"] = "not run";
    return e;
  }
  e["state"] = "failed";
  std::string line, error;
  while (std::getline(log, line))
    if (line.rfind("facerig ", 0) == 0 && line.find(": error: ") != std::string::npos) error = line;
  e["error"] = error.empty() ? "no facerig error line (killed, or out of time or memory?); see the log"
                             : error;
  return e;
}

json ReadJsonOr(const fs::path& p) {
  std::ifstream in(p);
  if (!in) return nullptr;
  try {
    return json::parse(in);
  } catch (const json::exception&) {
    return nullptr;
  }
}

// A take's tracking summary from its chunks' track reports and the join report.
json TrackingSummary(const fs::path& dir, const json& chunks) {
  json flagged = json::array();
  std::vector<double> medians;
  double max_p95 = 0;
  int frames = 0;
  for (const auto& c : chunks.items()) {
    const json r = ReadJsonOr(dir / "chunks" / (c.key() + ".report.json"));
    if (!r.is_object() || !r.contains("frames")) continue;
    for (const json& f : r["frames"]) {
      ++frames;
      medians.push_back(f.value("residual_median_mm", 0.0));
      max_p95 = std::max(max_p95, f.value("residual_p95_mm", 0.0));
      if (!f.value("flags", json::array()).empty())
        flagged.push_back({{"frame", f["name"]}, {"flags", f["flags"]}});
    }
  }
  json s = {{"frames_tracked", frames}, {"flagged_frames", flagged}};
  if (!medians.empty()) {
    std::sort(medians.begin(), medians.end());
    s["residual_median_mm"] = medians[medians.size() / 2];
    s["residual_max_p95_mm"] = max_p95;
  }
  const json join = ReadJsonOr(dir / "join.json");
  if (join.is_object()) {
    s["border_steps_flagged"] = join.value("flagged", 0);
    s["max_inner_step_deg"] = join.value("max_inner_step_deg", 0.0);
    double deg = 0;
    for (const json& b : join.value("borders", json::array()))
      deg = std::max(deg, b.value("step_deg", 0.0));
    s["max_border_step_deg"] = deg;
  }
  return s;
}

std::string P(const std::string& a, const std::string& b) { return a + "/" + b; }

}  // namespace

json BatchReport(const std::string& out) {
  const json config = ReadJsonOr(fs::path(out) / "config.json");
  if (config.is_null())
    throw IoError("no readable config.json in " + out + ", --out; give a folder `facerig batch` wrote");
  if (config.value("format", "") != "facerig.batch_config")
    throw InvalidInput("config.json is not a facerig.batch_config, " + out +
                       "; give a folder `facerig batch` wrote");
  json actors = json::object(), failures = json::array();
  int counts[3] = {0, 0, 0};
  auto add = [&](json& list, const Job& j) {
    json e = JobEntry(out, j);
    const std::string st = e["state"];
    ++counts[st == "done" ? 0 : st == "failed" ? 1 : 2];
    if (st == "failed") failures.push_back({{"stage", j.stage}, {"log", j.log}, {"error", e["error"]}});
    list.push_back(e);
  };
  for (const auto& a : config["actors"].items()) {
    const std::string an = a.key(), ad = "actors/" + an;
    json jobs = json::array(), takes = json::object(), targets = json::object();
    if (a.value().contains("capture"))
      add(jobs, {"capture", "logs/capture/" + an + ".log", "benchmarks/capture/" + an + ".tsv", {ad + "/scan.ply"}});
    const std::vector<std::pair<std::string, std::string>> stages = {
        {"clean", "clean.ply"}, {"landmarks", "landmarks.json"}, {"sample", "features.json"},
        {"segment", "segments.json"}, {"fit", "face.rig"}};
    for (const auto& [s, file] : stages)
      add(jobs, {s, "logs/" + s + "/" + an + ".log", "benchmarks/" + s + "/" + an + ".tsv", {P(ad, file)}});
    json all_takes = a.value()["takes"];
    if (a.value().contains("rom")) all_takes["rom"] = a.value()["rom"];
    for (const auto& t : all_takes.items()) {
      const std::string tn = t.key(), td = ad + "/takes/" + tn, id = an + "." + tn;
      json tjobs = json::array();
      for (const auto& c : t.value()["chunks"].items()) {
        const std::string cid = id + "." + c.key();
        add(tjobs, {"track", "logs/track/" + cid + ".log", "benchmarks/track/" + cid + ".tsv",
                    {td + "/chunks/" + c.key() + ".json"}});
        tjobs.back()["chunk"] = c.key();
        tjobs.back()["frames"] = c.value();
        if (tjobs.back()["state"] == "failed") failures.back()["chunk"] = cid;
      }
      add(tjobs, {"motion_join", "logs/motion_join/" + id + ".log",
                  "benchmarks/motion_join/" + id + ".tsv", {td + "/motion.json"}});
      if (!(tn == "rom" && a.value().contains("rom")))
        for (const auto& g : config["targets"].items()) {
          const std::string gid = id + "." + g.key();
          add(tjobs, {"retarget", "logs/retarget/" + gid + ".log",
                      "benchmarks/retarget/" + gid + ".tsv", {td + "/retarget/" + g.key() + ".glb"}});
          tjobs.back()["target"] = g.key();
        }
      json take = TrackingSummary(fs::path(out) / td, t.value()["chunks"]);
      take["frames"] = t.value()["frames"].size();
      take["motion"] = td + "/motion.json";
      take["jobs"] = tjobs;
      takes[tn] = take;
    }
    for (const auto& g : config["targets"].items()) {
      const std::string gid = an + "." + g.key(), gd = ad + "/targets/" + g.key();
      json gjobs = json::array();
      add(gjobs, {"correspond", "logs/correspond/" + gid + ".log",
                  "benchmarks/correspond/" + gid + ".tsv", {gd + "/features.json"}});
      add(gjobs, {"target_fit", "logs/target_fit/" + gid + ".log",
                  "benchmarks/target_fit/" + gid + ".tsv", {gd + "/face.rig"}});
      targets[g.key()] = {{"jobs", gjobs}};
    }
    actors[an] = {{"jobs", jobs}, {"takes", takes}, {"targets", targets}};
  }
  json targets = json::object();
  for (const auto& g : config["targets"].items()) {
    const std::string gn = g.key();
    json jobs = json::array();
    add(jobs, {"clean", "logs/target_clean/" + gn + ".log", "benchmarks/target_clean/" + gn + ".tsv",
               {"targets/" + gn + "/clean.ply"}});
    add(jobs, {"landmarks", "logs/target_landmarks/" + gn + ".log",
               "benchmarks/target_landmarks/" + gn + ".tsv", {"targets/" + gn + "/landmarks.json"}});
    targets[gn] = {{"jobs", jobs}};
  }
  return {{"format", "facerig.batch_report"},
          {"version", 1},
          {"jobs", {{"done", counts[0]}, {"failed", counts[1]}, {"not_run", counts[2]}}},
          {"failures", failures},
          {"actors", actors},
          {"targets", targets}};
}

namespace {

std::string Seconds(const json& job) {
  if (!job.contains("seconds")) return job["state"].get<std::string>();
  std::ostringstream s;
  s.precision(3);
  s << job["seconds"].get<double>() << " s";
  return s.str();
}

std::string Num(const json& v, const char* key) {
  if (!v.contains(key)) return "-";
  std::ostringstream s;
  s.precision(3);
  s << v[key].get<double>();
  return s.str();
}

}  // namespace

std::string BatchReportMarkdown(const json& r) {
  std::ostringstream md;
  const json& n = r["jobs"];
  md << "# Batch report\n\nJobs: " << n["done"] << " done, " << n["failed"] << " failed, "
     << n["not_run"] << " not run.\n\n";
  if (!r["failures"].empty()) {
    md << "## Failures\n\n| job | error | log |\n|---|---|---|\n";
    for (const json& f : r["failures"])
      md << "| " << f["stage"].get<std::string>() << (f.contains("chunk") ? " " + f["chunk"].get<std::string>() : "")
         << " | " << f["error"].get<std::string>() << " | [log](" << f["log"].get<std::string>() << ") |\n";
    md << "\n";
  }
  md << "## Actors\n\n| actor | stage | time |\n|---|---|---|\n";
  for (const auto& a : r["actors"].items())
    for (const json& j : a.value()["jobs"])
      md << "| " << a.key() << " | " << j["stage"].get<std::string>() << " | " << Seconds(j) << " |\n";
  md << "\n## Takes\n\n| actor | take | frames | residual median (mm) | max p95 (mm) | flagged "
        "frames | border steps flagged | motion |\n|---|---|---|---|---|---|---|---|\n";
  for (const auto& a : r["actors"].items())
    for (const auto& t : a.value()["takes"].items()) {
      const json& v = t.value();
      md << "| " << a.key() << " | " << t.key() << " | " << v["frames_tracked"] << " / " << v["frames"]
         << " | " << Num(v, "residual_median_mm") << " | " << Num(v, "residual_max_p95_mm") << " | "
         << v["flagged_frames"].size() << " | " << v.value("border_steps_flagged", 0) << " | ["
         << "motion.json](" << v["motion"].get<std::string>() << ") |\n";
    }
  md << "\n## Jobs per take\n\n| actor | take | job | time |\n|---|---|---|---|\n";
  for (const auto& a : r["actors"].items())
    for (const auto& t : a.value()["takes"].items())
      for (const json& j : t.value()["jobs"]) {
        std::string what = j["stage"];
        if (j.contains("chunk")) what += " " + j["chunk"].get<std::string>();
        if (j.contains("target")) what += " -> " + j["target"].get<std::string>();
        md << "| " << a.key() << " | " << t.key() << " | " << what << " | " << Seconds(j) << " |\n";
      }
  md << "\n## Targets\n\n| target | actor | stage | time |\n|---|---|---|---|\n";
  for (const auto& g : r["targets"].items())
    for (const json& j : g.value()["jobs"])
      md << "| " << g.key() << " | - | " << j["stage"].get<std::string>() << " | " << Seconds(j) << " |\n";
  for (const auto& a : r["actors"].items())
    for (const auto& g : a.value()["targets"].items())
      for (const json& j : g.value()["jobs"])
        md << "| " << g.key() << " | " << a.key() << " | " << j["stage"].get<std::string>() << " | "
           << Seconds(j) << " |\n";
  return md.str();
}

}  // namespace facerig
