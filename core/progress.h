// Progress reporting on stderr for long work: a bar redrawn in place when stderr is a
// terminal, plain "stage: 40%" lines (at most every 10%) otherwise; silent when quiet.
#pragma once

#include <string>

namespace facerig {

/// Global verbosity, set by the CLI's --quiet / --verbose.
enum class Verbosity { kQuiet = 0, kNormal = 1, kVerbose = 2 };
void SetVerbosity(Verbosity v);
Verbosity GetVerbosity();

/// Prints a message on stderr unless quiet (verbose-only messages with `verbose_only`).
void LogInfo(const std::string& message, bool verbose_only = false);

class Progress {
 public:
  /// `total` units of work named `label`.
  Progress(std::string label, long long total);
  ~Progress();
  /// Advance to `done` units (monotone).
  void Update(long long done);
  void Finish();

 private:
  std::string label_;
  long long total_;
  int last_percent_ = -1;
  bool tty_;
  bool finished_ = false;
};

}  // namespace facerig
