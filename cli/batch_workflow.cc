#include "cli/batch_workflow.h"

#include <pwd.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <thread>
#include <filesystem>

#include "core/errors.h"
#include "track/take_frames.h"

extern char** environ;

namespace facerig {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// A take's frames as the workflow sees them: the paths (job inputs) and chunks [first, count].
json TakeConfig(const std::string& dir, int chunk_frames) {
  const std::vector<TakeFrame> frames = ListTakeFrames(dir);
  json paths = json::array(), chunks = json::object();
  for (const auto& f : frames) paths.push_back(fs::absolute(f.path).lexically_normal().string());
  const int n = static_cast<int>(frames.size());
  for (int first = 0, c = 0; first < n; first += chunk_frames, ++c) {
    char name[16];
    std::snprintf(name, sizeof name, "c%03d", c);
    chunks[name] = {first, std::min(chunk_frames, n - first)};
  }
  return {{"path", dir}, {"frames", paths}, {"chunks", chunks}};
}

}  // namespace

json BatchConfig(const BatchManifest& m, const std::string& facerig_binary) {
  json actors = json::object(), targets = json::object(), args = json::object(),
       resources = json::object();
  for (const BatchActor& a : m.actors) {
    json actor = json::object(), takes = json::object();
    if (!a.neutral.empty()) actor["neutral"] = a.neutral;
    if (!a.capture.empty()) actor["capture"] = {{"kind", a.capture_kind}, {"path", a.capture}};
    if (!a.rom.empty()) actor["rom"] = TakeConfig(a.rom, m.chunk_frames);
    for (const BatchTake& t : a.takes) takes[t.name] = TakeConfig(t.frames, m.chunk_frames);
    actor["takes"] = takes;
    actors[a.name] = actor;
  }
  for (const BatchTarget& t : m.targets) targets[t.name] = {{"mesh", t.mesh}};
  for (const std::string& s : BatchStages()) {
    args[s] = m.args.count(s) ? m.args.at(s) : std::vector<std::string>{};
    json r = json::object();
    if (m.resources.count(s)) {
      const BatchResources& br = m.resources.at(s);
      if (br.threads) r["threads"] = br.threads;
      if (br.mem_mb) r["mem_mb"] = br.mem_mb;
      if (br.runtime_min) r["runtime"] = br.runtime_min;
    }
    resources[s] = r;
  }
  return {{"format", "facerig.batch_config"}, {"version", 1},      {"facerig", facerig_binary},
          {"chunk_frames", m.chunk_frames},   {"actors", actors},  {"targets", targets},
          {"args", args},                     {"resources", resources}};
}

int SnakemakeOptions::DefaultCores() {
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

bool SnakemakeOptions::Check() const {
  if (cores < 1) throw InvalidInput("cores must be at least 1, --cores; give a count");
  if (jobs < 1) throw InvalidInput("jobs must be at least 1, --jobs; give a count");
  if (retries < 0) throw InvalidInput("retries must not be negative, --retries; give 0 or more");
  return true;
}

std::vector<std::string> SnakemakeCommand(const std::string& out, const SnakemakeOptions& o) {
  o.Check();
  std::vector<std::string> argv = {"snakemake", "--snakefile", out + "/Snakefile", "--directory",
                                   out,         "--keep-going", "--retries",
                                   std::to_string(o.retries)};
  if (!o.quiet) argv.push_back("--printshellcmds");
  if (o.slurm) {
    argv.insert(argv.end(), {"--slurm", "--jobs", std::to_string(o.jobs),
                             "--max-status-checks-per-second", "1", "--local-cores",
                             std::to_string(o.cores)});
    if (!o.partition.empty())
      argv.insert(argv.end(), {"--default-resources", "slurm_partition=" + o.partition});
  } else {
    argv.insert(argv.end(), {"--cores", std::to_string(o.cores)});
  }
  if (o.dry_run) argv.push_back("--dry-run");
  if (o.quiet) argv.push_back("--quiet");
  return argv;
}

std::string LocateSnakefile(const std::string& explicit_path, const std::string& binary) {
  std::error_code ec;
  if (!explicit_path.empty()) {
    if (!fs::is_regular_file(explicit_path, ec))
      throw IoError("Snakefile " + explicit_path + " does not exist, --snakefile; give the "
                    "workflow's Snakefile (batch/Snakefile in the source tree)");
    return explicit_path;
  }
  const fs::path installed =
      fs::path(binary).parent_path() / ".." / "share" / "facerig" / "batch" / "Snakefile";
  if (fs::is_regular_file(installed, ec)) return installed.lexically_normal().string();
  const std::string source = std::string(FACERIG_BATCH_DIR_DEFAULT) + "/Snakefile";
  if (fs::is_regular_file(source, ec)) return source;
  throw IoError("the workflow's Snakefile is neither at " + installed.string() + " nor at " +
                source + ", facerig batch; give it with --snakefile");
}

int RunProgram(const std::vector<std::string>& argv) {
  // Snakemake's Slurm executor reads USER, which some shells and containers leave unset.
  if (!std::getenv("USER")) {
    const passwd* pw = ::getpwuid(::getuid());
    ::setenv("USER", pw && pw->pw_name ? pw->pw_name : "root", 1);
  }
  std::vector<char*> cargv;
  for (const auto& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  cargv.push_back(nullptr);
  pid_t pid = 0;
  if (::posix_spawnp(&pid, cargv[0], nullptr, nullptr, cargv.data(), environ) != 0) return 127;
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace facerig
