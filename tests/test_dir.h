// A fresh, empty folder for a test's files under the build's test_tmp/ (FACERIG_TEST_TMP, set
// by facerig_add_test): removed first, so a test never sees an earlier run's files.
#pragma once

#include <filesystem>
#include <string>

inline std::filesystem::path FreshTestDir(const std::filesystem::path& relative) {
  const std::filesystem::path p = std::filesystem::path(FACERIG_TEST_TMP) / relative;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}
