// `facerig batch`: a capture day (a facerig.batch manifest) through the Snakemake workflow
// batch/Snakefile, locally or on Slurm: writes the workflow's config into the batch folder and
// runs snakemake on it; `--report-only` writes batch_report.json / .md from the folder's files.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "cli/batch_manifest.h"
#include "cli/batch_report.h"
#include "cli/batch_workflow.h"
#include "cli/cli_common.h"
#include "cli/commands.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/progress.h"

namespace facerig {
namespace fs = std::filesystem;

namespace {

std::string ThisBinary() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw IoError("cannot find the facerig binary (/proc/self/exe), facerig batch; run it on Linux");
  return p.string();
}

// Each stage's manifest options must be flags of its command (its --help lists them), so a
// typo fails here and not in the middle of the day.
void CheckStageFlags(const BatchManifest& m, const std::string& binary, const std::string& where) {
  for (const auto& [stage, args] : m.args) {
    if (args.empty()) continue;
    const std::string cmd = "'" + binary + "' " + BatchStageCommand(stage) + " --help 2>/dev/null";
    std::unique_ptr<FILE, int (*)(FILE*)> pipe(::popen(cmd.c_str(), "r"), ::pclose);
    std::string help;
    char buf[4096];
    while (pipe && fgets(buf, sizeof buf, pipe.get())) help += buf;
    for (const std::string& a : args) {
      if (a.rfind("--", 0) != 0) continue;
      const size_t at = help.find(a);
      const char next = at == std::string::npos || at + a.size() >= help.size() ? '\0' : help[at + a.size()];
      if (at == std::string::npos || (std::isalnum(static_cast<unsigned char>(next)) || next == '-'))
        throw InvalidInput("\"options." + stage + "." + a.substr(2) + "\" is not a flag of facerig " +
                           BatchStageCommand(stage) + ", " + where + "; see facerig " +
                           BatchStageCommand(stage) + " --help");
    }
  }
}

void WriteReport(const std::string& out) {
  const nlohmann::json r = BatchReport(out);
  WriteTextFileAtomically(out + "/batch_report.json", r.dump(2) + "\n");
  WriteTextFileAtomically(out + "/batch_report.md", BatchReportMarkdown(r));
  LogInfo("batch: " + std::to_string(r["jobs"]["done"].get<int>()) + " jobs done, " +
          std::to_string(r["jobs"]["failed"].get<int>()) + " failed -> " + out +
          "/batch_report.md");
}

}  // namespace

int RunBatch(int argc, char** argv) {
  CLI::App app{"Run a capture day (a facerig.batch manifest: actors, takes, targets) through the "
               "Snakemake workflow, locally or on Slurm; summary in OUT/batch_report.json / .md",
               "facerig batch"};
  std::string manifest_path, out, snakefile;
  SnakemakeOptions sm;
  bool report_only = false;
  app.add_option("--manifest", manifest_path, "The day's facerig.batch manifest (JSON)");
  app.add_option("--out", out, "Batch folder (created if missing): config, Snakefile, outputs")
      ->required();
  app.add_option("--cores", sm.cores,
                 "Local: cores to use (default: the machine's); Slurm: cores for local rules");
  app.add_flag("--slurm", sm.slurm, "Submit every job to Slurm (snakemake --slurm)");
  app.add_option("--jobs", sm.jobs, "Slurm: jobs queued at once")->capture_default_str();
  app.add_option("--partition", sm.partition, "Slurm: partition (default: the cluster's)");
  app.add_option("--retries", sm.retries, "Retry a failed job this many times")
      ->capture_default_str();
  app.add_flag("--dry-run", sm.dry_run, "Write the config and show the jobs; run nothing");
  app.add_option("--snakefile", snakefile, "The workflow (default: the one shipped with facerig)");
  app.add_flag("--report-only", report_only,
               "Only write OUT/batch_report.json / .md from OUT's files (the workflow does this "
               "at its end)");
  AddVerbosityFlags(app);
  return RunCommand("batch", app, argc, argv, [&] {
    if (report_only) {
      WriteReport(out);
      return;
    }
    if (manifest_path.empty())
      throw InvalidInput("no manifest, --manifest; give the day's facerig.batch file");
    sm.quiet = GetVerbosity() == Verbosity::kQuiet;
    sm.Check();
    const std::string binary = ThisBinary();
    const BatchManifest m = ReadBatchManifest(manifest_path);
    CheckStageFlags(m, binary, manifest_path);
    const nlohmann::json config = BatchConfig(m, binary);
    const std::string source = LocateSnakefile(snakefile, binary);
    MakeDirectories(out);
    const std::string dir = fs::absolute(out).lexically_normal().string();
    WriteTextFileAtomically(dir + "/config.json", config.dump(2) + "\n");
    WriteTextFileAtomically(dir + "/Snakefile", ReadFileToString(source, 16LL << 20));
    const std::vector<std::string> cmd = SnakemakeCommand(dir, sm);
    std::string line;
    for (const auto& a : cmd) line += (line.empty() ? "" : " ") + a;
    LogInfo("batch: " + line, true);
    std::fflush(stdout);
    const int rc = RunProgram(cmd);
    if (rc == 127)
      throw IoError("snakemake did not start, PATH; install the Debian package snakemake "
                    "(scripts/install-deps)");
    if (rc != 0) {
      std::error_code ec;
      const std::string report = dir + "/batch_report.json";
      if (!sm.dry_run && fs::exists(report, ec)) {
        const nlohmann::json r = nlohmann::json::parse(ReadFileToString(report));
        throw Error(std::to_string(r["jobs"]["failed"].get<int>()) + " jobs failed, " + dir +
                    "/batch_report.md; see its failures and their logs, fix, and run again "
                    "(done jobs are kept)");
      }
      throw Error("snakemake exited with " + std::to_string(rc) + ", " + dir +
                  "; see its output above");
    }
  });
}

}  // namespace facerig
