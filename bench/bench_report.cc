// bench_report: Google Benchmark JSON outputs of one bench/run -> bench/results.json,
// bench/results.md and the gnuplot data and script of the scaling plots.
//
//   bench_report --machine machine.json --out DIR run1.json [run2.json ...]
//
// Every number written comes from the inputs: the median aggregate of each benchmark when it was
// repeated, else its single run. Growth exponents are least-squares slopes of log(time) against
// log(size). Nothing is hard-coded except the speed targets, which are stated as targets.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <iterator>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

using nlohmann::json;

namespace {

struct Run {
  std::string name;       // run_name (without the aggregate suffix)
  std::string file;       // which executable's output
  double time_s = 0.0;    // median real time per iteration, seconds
  double cpu_s = 0.0;     // median CPU time per iteration, seconds
  double cv = -1.0;       // coefficient of variation of the real time (-1: one run)
  int repetitions = 1;
  std::string label;
  json counters = json::object();
  json cv_counters = json::object();  // coefficient of variation of each counter (repetitions)
};

double ToSeconds(double t, const std::string& unit) {
  if (unit == "ns") return t * 1e-9;
  if (unit == "us") return t * 1e-6;
  if (unit == "ms") return t * 1e-3;
  return t;
}

const std::vector<std::string> kNotCounters = {
    "name",          "family_index", "per_family_instance_index", "run_name", "run_type",
    "repetitions",   "repetition_index", "threads", "iterations", "real_time", "cpu_time",
    "time_unit",     "aggregate_name", "aggregate_unit", "label", "error_occurred",
    "error_message", "bytes_per_second", "items_per_second"};

bool IsCounter(const std::string& k) {
  return std::find(kNotCounters.begin(), kNotCounters.end(), k) == kNotCounters.end();
}

// Google Benchmark appends the run settings to the name ("/iterations:1", "/repeats:3",
// "/process_time", "/real_time", "/min_time:..."); the report keys on the name without them.
std::string CleanName(const std::string& name) {
  std::string out;
  size_t i = 0;
  while (i < name.size()) {
    size_t j = name.find('/', i + 1);
    if (j == std::string::npos) j = name.size();
    const std::string part = name.substr(i, j - i);  // with its leading '/', except the first
    const std::string bare = part[0] == '/' ? part.substr(1) : part;
    const bool setting = bare.rfind("iterations:", 0) == 0 || bare.rfind("repeats:", 0) == 0 ||
                         bare.rfind("min_time:", 0) == 0 || bare == "process_time" ||
                         bare == "real_time" || bare == "manual_time";
    if (!setting) out += part;
    i = j;
  }
  return out;
}

std::vector<Run> ReadRuns(const std::string& path, json* context) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  // Google Benchmark writes non-finite values as bare NaN / -nan / inf (not JSON): e.g. the
  // coefficient of variation of a counter that is 0 in every repetition. Read them as null.
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  text = std::regex_replace(text, std::regex(R"(:\s*-?(nan|NaN|inf|Inf|infinity|Infinity)\b)"),
                            ": null");
  const json j = json::parse(text);
  if (context) *context = j.value("context", json::object());
  std::map<std::string, Run> by_name;
  std::vector<std::string> order;
  for (const json& b : j.at("benchmarks")) {
    const std::string name = CleanName(b.value("run_name", b.value("name", "")));
    if (b.value("error_occurred", false)) {
      std::cerr << "bench_report: " << name << ": " << b.value("error_message", "") << "\n";
      continue;
    }
    const std::string type = b.value("run_type", "iteration");
    const std::string agg = b.value("aggregate_name", "");
    if (!by_name.count(name)) order.push_back(name);
    Run& r = by_name[name];
    r.name = name;
    r.file = path;
    const std::string unit = b.value("time_unit", "ns");
    if (type == "aggregate" && agg == "cv") {
      r.cv = b.value("real_time", 0.0);
      for (auto it = b.begin(); it != b.end(); ++it)
        if (IsCounter(it.key()) && it.value().is_number()) r.cv_counters[it.key()] = it.value();
      continue;
    }
    if (type == "aggregate" && agg != "median") continue;
    // A single run is kept unless the median of repetitions is there (it comes after them).
    if (type == "iteration" && r.repetitions > 1) continue;
    if (type == "aggregate") r.repetitions = std::max(2, b.value("repetitions", 2));
    r.time_s = ToSeconds(b.value("real_time", 0.0), unit);
    r.cpu_s = ToSeconds(b.value("cpu_time", 0.0), unit);
    r.label = b.value("label", "");
    for (auto it = b.begin(); it != b.end(); ++it)
      if (IsCounter(it.key()) && it.value().is_number()) r.counters[it.key()] = it.value();
  }
  std::vector<Run> out;
  for (const std::string& n : order) out.push_back(by_name[n]);
  return out;
}

std::string Fmt(double v, int digits = 3) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  const double a = std::abs(v);
  if (a != 0.0 && (a >= 1e5 || a < 1e-3)) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  } else {
    // `digits` significant digits in fixed notation.
    const int mag = a == 0.0 ? 0 : static_cast<int>(std::floor(std::log10(a)));
    const int decimals = std::max(0, digits - 1 - mag);
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  }
  return buf;
}

std::string FmtInt(double v) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.0f", std::abs(v));
  const std::string d = buf;
  std::string out = v < 0 ? "-" : "";
  for (size_t i = 0; i < d.size(); ++i) {
    if (i > 0 && (d.size() - i) % 3 == 0) out += ',';
    out += d[i];
  }
  return out;
}

std::string FmtTime(double s) {
  if (s >= 1.0) return Fmt(s) + " s";
  if (s >= 1e-3) return Fmt(s * 1e3) + " ms";
  return Fmt(s * 1e6) + " µs";
}

double Counter(const Run& r, const std::string& k, double fallback = NAN) {
  return r.counters.contains(k) ? r.counters[k].get<double>() : fallback;
}

// Least-squares slope and intercept of log(y) against log(x).
struct Fit {
  double exponent = NAN, log_intercept = NAN;
  int points = 0;
};
Fit LogLogFit(const std::vector<double>& x, const std::vector<double>& y) {
  Fit f;
  const size_t n = x.size();
  f.points = static_cast<int>(n);
  if (n < 2) return f;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = 0; i < n; ++i) {
    const double lx = std::log(x[i]), ly = std::log(y[i]);
    sx += lx;
    sy += ly;
    sxx += lx * lx;
    sxy += lx * ly;
  }
  const double d = n * sxx - sx * sx;
  f.exponent = (n * sxy - sx * sy) / d;
  f.log_intercept = (sy - f.exponent * sx) / n;
  return f;
}

std::string ShortName(const std::string& name) {
  const size_t s = name.find('/');
  return s == std::string::npos ? name : name.substr(s + 1);
}

}  // namespace

int main(int argc, char** argv) {
  std::string machine_path, out_dir = ".";
  std::vector<std::string> inputs;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--machine" && i + 1 < argc) {
      machine_path = argv[++i];
    } else if (a == "--out" && i + 1 < argc) {
      out_dir = argv[++i];
    } else {
      inputs.push_back(a);
    }
  }
  if (inputs.empty()) {
    std::cerr << "usage: bench_report --machine machine.json --out DIR run.json...\n";
    return 2;
  }
  try {
    json machine = json::object();
    if (!machine_path.empty()) {
      std::ifstream in(machine_path);
      if (in) in >> machine;
    }
    std::vector<Run> runs;
    json contexts = json::object();
    for (const std::string& p : inputs) {
      json ctx;
      std::vector<Run> r = ReadRuns(p, &ctx);
      const std::string exe = ctx.value("executable", p);
      contexts[exe.substr(exe.find_last_of('/') + 1)] = {
          {"date", ctx.value("date", "")},
          {"library_build_type", ctx.value("library_build_type", "")},
          {"mhz_per_cpu", ctx.value("mhz_per_cpu", 0)},
          {"load_avg", ctx.value("load_avg", json::array())}};
      runs.insert(runs.end(), r.begin(), r.end());
    }
    auto find = [&](const std::string& name) -> const Run* {
      for (const Run& r : runs)
        if (r.name == name) return &r;
      return nullptr;
    };

    json results = {{"machine", machine}, {"benchmark_contexts", contexts}};
    std::ostringstream md;
    md << "# facerig benchmarks\n\n";
    md << "Written by `bench/run` (bench/bench_report.cc) from the Google Benchmark outputs of one "
          "run; times are medians of the repetitions (column `reps`; 1 = a single run).\n\n";
    md << "Machine: " << machine.value("cpu", std::string("?")) << ", "
       << machine.value("cores", 0) << " cores, " << machine.value("memory", std::string("?"))
       << ", " << machine.value("compiler", std::string("?")) << ", "
       << machine.value("date", std::string("")) << ". Load average before / after: "
       << machine.value("load_before", std::string("?")) << " / "
       << machine.value("load_after", std::string("?"))
       << " (the machine is shared: other work running at the same time makes times upper "
          "bounds; ratios are measured in one process, interleaved). Source: commit "
       << machine.value("commit", std::string("?")) << machine.value("source_note", std::string(""))
       << ".\n\n";

    md << "| executable | started | load average (1, 5, 15 min) |\n|---|---|---|\n";
    for (auto it = contexts.begin(); it != contexts.end(); ++it) {
      std::string l;
      for (const json& x : it.value()["load_avg"]) l += (l.empty() ? "" : ", ") + Fmt(x.get<double>(), 3);
      md << "| " << it.key() << " | " << it.value()["date"].get<std::string>() << " | " << l
         << " |\n";
    }
    md << "\n";

    // ---- every benchmark ----
    json all = json::array();
    md << "## All benchmarks\n\nWall and CPU time per iteration (CPU: the process, every thread; "
          "under load from other processes the wall time grows, the CPU time much less).\n\n"
          "| benchmark | wall | CPU | reps | cv (wall) | counters |\n|---|---|---|---|---|---|\n";
    for (const Run& r : runs) {
      all.push_back({{"name", r.name},
                     {"label", r.label},
                     {"time_s", r.time_s},
                     {"cpu_s", r.cpu_s},
                     {"cv", r.cv},
                     {"repetitions", r.repetitions},
                     {"counters", r.counters}});
      std::string c;
      for (auto it = r.counters.begin(); it != r.counters.end(); ++it) {
        if (!c.empty()) c += ", ";
        c += it.key() + " " + Fmt(it.value().get<double>());
      }
      md << "| " << r.name << (r.label.empty() ? "" : " (" + r.label + ")") << " | "
         << FmtTime(r.time_s) << " | " << FmtTime(r.cpu_s) << " | " << r.repetitions << " | "
         << (r.cv >= 0 ? Fmt(100 * r.cv, 2) + "%" : "-") << " | " << c << " |\n";
    }
    results["benchmarks"] = all;

    // ---- roofline ----
    const Run* roofline = nullptr;
    for (const Run& r : runs)
      if (r.name.rfind("BM_Roofline", 0) == 0) roofline = &r;
    if (const Run* r = roofline) {
      json roof = r->counters;
      const double hot = Counter(*r, "packed_over_copy"), cold = Counter(*r, "packed_over_copy_cold");
      roof["target_apply_over_copy"] = 1.5;
      roof["met_hot"] = hot <= 1.5;
      roof["met_cold"] = cold <= 1.5;
      roof["label"] = r->label;
      results["roofline"] = roof;
      md << "\n## Roofline: eq. (6), one frame, one thread\n\n";
      md << "Rig of `bench_rig`: " << FmtInt(Counter(*r, "vertices")) << " vertices, "
         << FmtInt(Counter(*r, "nnz")) << " weights (bezier2, 1000 features). Copy and triad move "
         << "the same bytes (read + written) as the product they are compared with: CSR "
         << Fmt(Counter(*r, "csr_bytes") / 1e6) << " MB, packed "
         << Fmt(Counter(*r, "packed_bytes") / 1e6) << " MB. Thread CPU time, medians of "
         << FmtInt(Counter(*r, "rounds")) << " interleaved rounds (" << r->label
         << "). Hot: 20 calls back to back (the data stays in the caches, as frame after frame); "
            "cold: caches evicted before each call (the bytes come from DRAM).\n\n";
      md << "| kernel | hot | cold |\n|---|---|---|\n";
      auto line = [&](const std::string& what, const std::string& key) {
        md << "| " << what << " | " << Fmt(Counter(*r, key + "_us")) << " µs | "
           << Fmt(Counter(*r, key + "_cold_us")) << " µs |\n";
      };
      line("memcpy, CSR bytes", "copy_csr");
      line("STREAM triad, CSR bytes", "triad_csr");
      line("memcpy, packed bytes", "copy_packed");
      line("STREAM triad, packed bytes", "triad_packed");
      line("facerig `Rig::ApplyInto` (CSR, f64 weights, i32 ids)", "csr");
      line("facerig `ApplyPackedWeights` (6 slots, f64 weights, i32 byte offsets, AVX2/FMA, "
           "vertex pairs)",
           "packed");
      line("the same, portable loop", "packed_scalar");
      line("Eigen `out = rest; out += W * D`, row-major dense", "eigen");
      line("Eigen, column-major dense", "eigen_col");
      md << "\n| ratio (median of per-round ratios) | hot | cold |\n|---|---|---|\n";
      auto ratio = [&](const std::string& what, const std::string& key) {
        md << "| " << what << " | " << Fmt(Counter(*r, key)) << " | "
           << Fmt(Counter(*r, key + "_cold")) << " |\n";
      };
      md << "| packed / copy, best times (STREAM's convention) | "
         << Fmt(Counter(*r, "packed_over_copy_best")) << " | "
         << Fmt(Counter(*r, "packed_over_copy_cold_best")) << " |\n";
      ratio("packed / copy (target <= 1.5)", "packed_over_copy");
      ratio("packed / triad", "packed_over_triad");
      ratio("CSR / copy", "csr_over_copy");
      ratio("CSR / triad", "csr_over_triad");
      md << "| CSR / packed | " << Fmt(Counter(*r, "csr_over_packed")) << " | |\n";
      md << "| Eigen row-major / CSR | " << Fmt(Counter(*r, "eigen_over_csr")) << " | |\n";
      ratio("Eigen row-major / packed", "eigen_over_packed");
      md << "| Eigen column-major / packed | " << Fmt(Counter(*r, "eigen_col_over_packed"))
         << " | |\n";
      md << "\nTarget apply / copy <= 1.5 (medians of per-round ratios): hot "
         << (hot <= 1.5 ? "met" : "not met") << " (" << Fmt(hot) << "), cold "
         << (cold <= 1.5 ? "met" : "not met") << " (" << Fmt(cold) << ")";
      if (r->repetitions > 1 && r->cv_counters.contains("packed_over_copy")) {
        const double cv_hot = r->cv_counters.value("packed_over_copy", 0.0);
        const double cv_cold = r->cv_counters.value("packed_over_copy_cold", 0.0);
        roof["packed_over_copy_cv"] = cv_hot;
        roof["packed_over_copy_cold_cv"] = cv_cold;
        results["roofline"] = roof;
        md << "; median of " << r->repetitions << " repetitions of the whole roofline, which "
           << "vary by " << Fmt(100 * cv_hot, 2) << "% (hot) and " << Fmt(100 * cv_cold, 2)
           << "% (cold) (coefficient of variation)";
      }
      md << ". Largest difference from `Rig::ApplyInto`: packed "
         << Fmt(Counter(*r, "packed_max_diff_mm")) << " mm (portable loop "
         << Fmt(Counter(*r, "packed_scalar_max_diff_mm")) << " mm), Eigen "
         << Fmt(Counter(*r, "eigen_max_diff_mm")) << " mm.\n";
    }

    // ---- peers on ICT ----
    std::vector<const Run*> fr, cg;
    for (const Run& r : runs) {
      if (r.name.rfind("BM_IctFacerig/", 0) == 0) fr.push_back(&r);
      if (r.name.rfind("BM_IctCgal/", 0) == 0) cg.push_back(&r);
    }
    if (!fr.empty() || !cg.empty()) {
      json peers = json::array();
      md << "\n## Peers on ICT-FaceKit (9,409 face vertices, 57 expressions, 300 features)\n\n";
      md << "Error at every non-feature face vertex, pooled over the 57 expressions (mm); time "
            "per frame, one thread, CPU time (median of the repetitions): facerig eq. (6) in the "
            "packed layout of `facerig reconstruct` (column CSR: `Rig::ApplyInto`), CGAL "
            "reset + 300 handle targets + deform. Setup (wall, once): facerig fit, CGAL "
            "preprocess.\n\n";
      md << "| method | mean | p95 | max | time per frame | CSR | setup |\n"
            "|---|---|---|---|---|---|---|\n";
      auto row = [&](const Run* r, const std::string& who) {
        const std::string name = who + " " + ShortName(r->name);
        peers.push_back({{"method", name},
                         {"mean_mm", Counter(*r, "mean_mm")},
                         {"p95_mm", Counter(*r, "p95_mm")},
                         {"max_mm", Counter(*r, "max_mm")},
                         {"rms_mm", Counter(*r, "rms_mm")},
                         {"frame_ms", r->cpu_s * 1e3},
                         {"frame_wall_ms", r->time_s * 1e3},
                         {"csr_frame_ms", Counter(*r, "csr_frame_us") * 1e-3},
                         {"setup_s", Counter(*r, "setup_s")},
                         {"repetitions", r->repetitions}});
        md << "| " << name << " | " << Fmt(Counter(*r, "mean_mm")) << " | "
           << Fmt(Counter(*r, "p95_mm")) << " | " << Fmt(Counter(*r, "max_mm")) << " | "
           << FmtTime(r->cpu_s) << " | "
           << (r->counters.contains("csr_frame_us") ? FmtTime(Counter(*r, "csr_frame_us") * 1e-6)
                                                     : std::string("-"))
           << " | " << FmtTime(Counter(*r, "setup_s")) << " |\n";
      };
      for (const Run* r : fr) row(r, "facerig");
      for (const Run* r : cg) row(r, "CGAL");
      json summary = {{"rows", peers}};
      const Run* def = find("BM_IctFacerig/bezier2");
      const Run* best = nullptr;
      for (const Run* r : cg)
        if (!best || Counter(*r, "mean_mm") < Counter(*best, "mean_mm")) best = r;
      if (def && best) {
        const double acc_mean = Counter(*best, "mean_mm") / Counter(*def, "mean_mm");
        const double acc_p95 = Counter(*best, "p95_mm") / Counter(*def, "p95_mm");
        const double speed = best->cpu_s / def->cpu_s;
        summary["default"] = "bezier2";
        summary["best_cgal"] = ShortName(best->name);
        summary["cgal_over_default_mean"] = acc_mean;
        summary["cgal_over_default_p95"] = acc_p95;
        summary["speedup_default_vs_best_cgal"] = speed;
        summary["target_accuracy_met"] = acc_mean >= 2.0 && acc_p95 >= 2.0;
        summary["target_speed_met"] = speed >= 100.0;
        md << "\nDefault `bezier2` against the most accurate CGAL setting (" << ShortName(best->name)
           << "): CGAL's mean error is " << Fmt(acc_mean) << "x and its p95 " << Fmt(acc_p95)
           << "x facerig's (target >= 2x: "
           << (summary["target_accuracy_met"].get<bool>() ? "met" : "not met")
           << "); facerig is " << Fmt(speed) << "x faster per frame (target >= 100x: "
           << (summary["target_speed_met"].get<bool>() ? "met" : "not met") << ").\n";
        // The setting the issue's independent measurement found best (Spokes-and-Rims, 5 it.).
        if (const Run* ref = find("BM_IctCgal/SPOKES_AND_RIMS/5")) {
          summary["reference_cgal"] = "SPOKES_AND_RIMS/5";
          summary["cgal_ref_over_default_mean"] = Counter(*ref, "mean_mm") / Counter(*def, "mean_mm");
          summary["cgal_ref_over_default_p95"] = Counter(*ref, "p95_mm") / Counter(*def, "p95_mm");
          summary["speedup_default_vs_reference_cgal"] = ref->cpu_s / def->cpu_s;
          md << "Against SPOKES_AND_RIMS/5 (the issue's reference setting): mean "
             << Fmt(summary["cgal_ref_over_default_mean"].get<double>()) << "x, p95 "
             << Fmt(summary["cgal_ref_over_default_p95"].get<double>()) << "x, "
             << Fmt(summary["speedup_default_vs_reference_cgal"].get<double>())
             << "x faster per frame.\n";
        }
        const Run* fastest = nullptr;
        for (const Run* r : cg)
          if (!fastest || r->cpu_s < fastest->cpu_s) fastest = r;
        summary["fastest_cgal"] = ShortName(fastest->name);
        summary["speedup_default_vs_fastest_cgal"] = fastest->cpu_s / def->cpu_s;
        md << "Against the fastest CGAL setting (" << ShortName(fastest->name) << "): "
           << Fmt(summary["speedup_default_vs_fastest_cgal"].get<double>())
           << "x faster per frame.\n";
        // The most accurate facerig method too.
        const Run* fbest = nullptr;
        for (const Run* r : fr)
          if (!fbest || Counter(*r, "mean_mm") < Counter(*fbest, "mean_mm")) fbest = r;
        if (fbest) {
          summary["best_facerig"] = ShortName(fbest->name);
          summary["cgal_over_best_facerig_mean"] = Counter(*best, "mean_mm") / Counter(*fbest, "mean_mm");
          summary["cgal_over_best_facerig_p95"] = Counter(*best, "p95_mm") / Counter(*fbest, "p95_mm");
          summary["speedup_best_facerig_vs_best_cgal"] = best->cpu_s / fbest->cpu_s;
          md << "Most accurate facerig method (" << ShortName(fbest->name) << "): CGAL mean "
             << Fmt(summary["cgal_over_best_facerig_mean"].get<double>()) << "x, p95 "
             << Fmt(summary["cgal_over_best_facerig_p95"].get<double>()) << "x, "
             << Fmt(summary["speedup_best_facerig_vs_best_cgal"].get<double>())
             << "x faster per frame.\n";
        }
      }
      results["peers"] = summary;
    }

    // ---- scaling ----
    struct Point {
      double vertices = 0, features = 0, fit_s = 0, apply_s = 0, sample_s = 0, packed_s = 0;
    };
    std::map<std::string, Point> points;  // "<res>/<features>"
    for (const Run& r : runs) {
      for (const char* kind : {"BM_ScaleFit/", "BM_ScaleApply/"}) {
        if (r.name.rfind(kind, 0) != 0) continue;
        const std::string key = r.name.substr(std::string(kind).size());
        Point& p = points[key];
        p.vertices = Counter(r, "vertices");
        p.features = Counter(r, "features");
        p.sample_s = Counter(r, "sample_s");
        if (std::string(kind) == "BM_ScaleFit/") {
          p.fit_s = r.cpu_s;
        } else {
          p.apply_s = r.cpu_s;
          p.packed_s = Counter(r, "packed_us", 0.0) * 1e-6;
        }
      }
    }
    if (!points.empty()) {
      std::vector<Point> by_v, by_f;
      for (const auto& [k, p] : points) {
        if (p.features == 300) by_v.push_back(p);
        if (k.rfind("100000/", 0) == 0) by_f.push_back(p);
      }
      auto sort_by = [](std::vector<Point>& v, double Point::*m) {
        std::sort(v.begin(), v.end(), [m](const Point& a, const Point& b) { return a.*m < b.*m; });
      };
      sort_by(by_v, &Point::vertices);
      sort_by(by_f, &Point::features);
      auto fit = [](const std::vector<Point>& v, double Point::*x, double Point::*y) {
        std::vector<double> xs, ys;
        for (const Point& p : v)
          if (p.*y > 0) {
            xs.push_back(p.*x);
            ys.push_back(p.*y);
          }
        return LogLogFit(xs, ys);
      };
      const Fit fv = fit(by_v, &Point::vertices, &Point::fit_s);
      const Fit av = fit(by_v, &Point::vertices, &Point::apply_s);
      const Fit sv = fit(by_v, &Point::vertices, &Point::sample_s);
      const Fit ff = fit(by_f, &Point::features, &Point::fit_s);
      const Fit af = fit(by_f, &Point::features, &Point::apply_s);
      const Fit pv = fit(by_v, &Point::vertices, &Point::packed_s);
      const Fit pf = fit(by_f, &Point::features, &Point::packed_s);
      const Fit sf = fit(by_f, &Point::features, &Point::sample_s);
      auto to_json = [](const std::vector<Point>& v) {
        json a = json::array();
        for (const Point& p : v)
          a.push_back({{"vertices", p.vertices},
                       {"features", p.features},
                       {"fit_s", p.fit_s},
                       {"apply_s", p.apply_s},
                       {"apply_packed_s", p.packed_s},
                       {"sample_s", p.sample_s}});
        return a;
      };
      results["scaling"] = {
          {"vertex_sweep", to_json(by_v)},
          {"feature_sweep", to_json(by_f)},
          {"exponents",
           {{"fit_vs_vertices", fv.exponent},
            {"apply_vs_vertices", av.exponent},
            {"apply_packed_vs_vertices", pv.exponent},
            {"apply_packed_vs_features", pf.exponent},
            {"sample_vs_vertices", sv.exponent},
            {"fit_vs_features", ff.exponent},
            {"apply_vs_features", af.exponent},
            {"sample_vs_features", sf.exponent}}}};
      md << "\n## Scaling (synthetic faces, the paper's `bezier2`, fit = segment + fit, one Ceres "
            "thread; apply = one frame, one thread: `Rig::ApplyInto` (CSR) and the packed product "
            "of `facerig reconstruct`; CPU times)\n\n";
      md << "| vertices | features | sample | fit | apply (CSR) | apply (packed) |\n"
            "|---|---|---|---|---|---|\n";
      std::vector<Point> rows = by_v;
      for (const Point& p : by_f)
        if (p.features != 300) rows.push_back(p);
      for (const Point& p : rows)
        md << "| " << FmtInt(p.vertices) << " | " << FmtInt(p.features) << " | "
           << FmtTime(p.sample_s) << " | " << FmtTime(p.fit_s) << " | " << FmtTime(p.apply_s)
           << " | " << FmtTime(p.packed_s) << " |\n";
      md << "\nGrowth exponents (time ~ size^k, log-log least squares): fit k = "
         << Fmt(fv.exponent) << ", apply k = " << Fmt(av.exponent) << " (packed "
         << Fmt(pv.exponent) << ") in the vertex count (" << fv.points
         << " points, 300 features); fit k = " << Fmt(ff.exponent) << ", apply k = "
         << Fmt(af.exponent) << " (packed " << Fmt(pf.exponent) << ")"
         << " in the feature count (" << ff.points << " points, 100k vertices); sampling k = "
         << Fmt(sv.exponent) << " (vertices), " << Fmt(sf.exponent) << " (features).\n";

      // gnuplot data and script.
      auto write_dat = [&](const std::string& file, const std::vector<Point>& v, double Point::*x) {
        std::ofstream o(out_dir + "/" + file);
        o << "# x fit_s apply_s sample_s apply_packed_s\n";
        for (const Point& p : v)
          o << p.*x << " " << p.fit_s << " " << p.apply_s << " " << p.sample_s << " "
            << p.packed_s << "\n";
      };
      write_dat("scaling_vertices.dat", by_v, &Point::vertices);
      write_dat("scaling_features.dat", by_f, &Point::features);
      std::ofstream gp(out_dir + "/scaling.gp");
      auto fitline = [](const Fit& f) {
        std::ostringstream s;
        s << std::exp(f.log_intercept) << "*x**" << f.exponent;
        return s.str();
      };
      gp << "# Written by bench_report; run from the output folder: gnuplot scaling.gp\n"
            "set terminal pngcairo size 900,560 font ',11'\n"
            "set key top left box opaque\n"
            "set logscale xy\nset grid\nset format y '10^{%L}'\nset format x '10^{%L}'\n"
            "set linetype 1 lc rgb '#1f77b4' lw 2\nset linetype 2 lc rgb '#d62728' lw 2\n"
            "set linetype 3 lc rgb '#ff7f0e' lw 2\nset linetype 4 lc rgb '#2ca02c' lw 2\n"
            "set ylabel 'CPU seconds (median)'\n";
      gp << "set output 'scaling_vertices.png'\nset xlabel 'vertices (300 features)'\n"
            "set xrange [7000:1.4e6]\n"
            "set title 'facerig: time against vertex count (synthetic faces)'\n";
      gp << "plot 'scaling_vertices.dat' u 1:2 w lp lt 1 pt 7 t 'fit (segment + bezier2), k = "
         << Fmt(fv.exponent) << "', " << fitline(fv) << " w l dt 2 lc 1 notitle, "
         << "'scaling_vertices.dat' u 1:3 w lp lt 2 pt 5 t 'apply (CSR), one frame, k = " << Fmt(av.exponent)
         << "', " << fitline(av) << " w l dt 2 lc 2 notitle, "
         << "'scaling_vertices.dat' u 1:5 w lp lt 3 pt 13 t 'apply (packed), one frame, k = " << Fmt(pv.exponent)
         << "', 'scaling_vertices.dat' u 1:4 w lp lt 4 pt 9 t 'sample (FPS), k = " << Fmt(sv.exponent)
         << "'\n";
      gp << "set output 'scaling_features.png'\nset xlabel 'features (100k-vertex face)'\n"
            "set xrange [70:7000]\nset key right center\n"
            "set title 'facerig: time against feature count (synthetic face)'\n";
      gp << "plot 'scaling_features.dat' u 1:2 w lp lt 1 pt 7 t 'fit (segment + bezier2), k = "
         << Fmt(ff.exponent) << "', " << fitline(ff) << " w l dt 2 lc 1 notitle, "
         << "'scaling_features.dat' u 1:3 w lp lt 2 pt 5 t 'apply (CSR), one frame, k = " << Fmt(af.exponent)
         << "', " << fitline(af) << " w l dt 2 lc 2 notitle, "
         << "'scaling_features.dat' u 1:5 w lp lt 3 pt 13 t 'apply (packed), one frame, k = " << Fmt(pf.exponent)
         << "', 'scaling_features.dat' u 1:4 w lp lt 4 pt 9 t 'sample (FPS), k = " << Fmt(sf.exponent)
         << "'\n";
    }

    {
      std::ofstream o(out_dir + "/results.json");
      o << results.dump(1) << "\n";
    }
    {
      std::ofstream o(out_dir + "/results.md");
      o << md.str();
    }
    std::cout << md.str();
  } catch (const std::exception& e) {
    std::cerr << "bench_report: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
