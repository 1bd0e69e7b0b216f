// Test helper: extract a data archive (tar.xz from ../shared/data) into the build folder once,
// safely when several test processes (ctest -j) ask at the same time: each extracts into its
// own temporary folder and renames it into place; the loser of the race discards its copy.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace facerig::testing {

/// Returns true when `dir` holds the extracted archive (extracting it if needed).
inline bool ExtractArchiveOnce(const std::string& archive, const std::string& dir) {
  namespace fs = std::filesystem;
  if (fs::exists(fs::path(dir) / ".extracted")) return true;
  const fs::path tmp = fs::path(dir + ".tmp-" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  const std::string cmd = "tar -xJf '" + archive + "' -C '" + tmp.string() + "'";
  if (std::system(cmd.c_str()) != 0) {
    fs::remove_all(tmp);
    return false;
  }
  { std::FILE* f = std::fopen((tmp / ".extracted").c_str(), "w"); if (f) std::fclose(f); }
  std::error_code ec;
  fs::create_directories(fs::path(dir).parent_path(), ec);
  fs::rename(tmp, dir, ec);  // fails if another process got there first
  if (ec) fs::remove_all(tmp);
  return fs::exists(fs::path(dir) / ".extracted");
}

}  // namespace facerig::testing
