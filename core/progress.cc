#include "core/progress.h"

#include <unistd.h>

#include <cstdio>

namespace facerig {
namespace {
Verbosity g_verbosity = Verbosity::kNormal;
}

void SetVerbosity(Verbosity v) { g_verbosity = v; }
Verbosity GetVerbosity() { return g_verbosity; }

void LogInfo(const std::string& message, bool verbose_only) {
  if (g_verbosity == Verbosity::kQuiet) return;
  if (verbose_only && g_verbosity != Verbosity::kVerbose) return;
  std::fprintf(stderr, "%s\n", message.c_str());
}

Progress::Progress(std::string label, long long total)
    : label_(std::move(label)), total_(total > 0 ? total : 1), tty_(isatty(fileno(stderr))) {}

// Unwinding (an error) ends a bar's line but does not claim the work was done.
Progress::~Progress() {
  if (!finished_ && tty_ && g_verbosity != Verbosity::kQuiet && last_percent_ >= 0)
    std::fprintf(stderr, "\n");
  finished_ = true;
}

void Progress::Update(long long done) {
  if (g_verbosity == Verbosity::kQuiet || finished_) return;
  const int percent = static_cast<int>(100 * (done < total_ ? done : total_) / total_);
  if (tty_) {
    if (percent == last_percent_) return;
    const int width = 30, filled = percent * width / 100;
    std::fprintf(stderr, "\r%s [%.*s%*s] %3d%%", label_.c_str(), filled,
                 "##############################", width - filled, "", percent);
    std::fflush(stderr);
  } else {
    if (last_percent_ >= 0 && percent / 10 == last_percent_ / 10) return;
    std::fprintf(stderr, "%s: %d%%\n", label_.c_str(), percent);
  }
  last_percent_ = percent;
}

void Progress::Finish() {
  if (finished_) return;
  if (g_verbosity != Verbosity::kQuiet && last_percent_ >= 0) {
    if (last_percent_ < 100) Update(total_);
    if (tty_) std::fprintf(stderr, "\n");
  }
  finished_ = true;
}

}  // namespace facerig
