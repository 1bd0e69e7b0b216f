// Shared helpers of the libFuzzer targets (fuzz/fuzz_*.cc).
//
// Every target hands the fuzzer's bytes to a facerig reader the way the product does: as a
// file on disk (in a private temporary folder), so path handling, size limits and error
// messages are exercised too. A reader may reject an input only by throwing facerig::Error;
// any other exception escapes the target and libFuzzer reports it as a crash, as it does
// for sanitizer findings, timeouts and memory blow-ups.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "core/errors.h"
#include "core/safe_path.h"

namespace facerig::fuzz {

/// Separator between the files of a multi-file input (OBJ + MTL, COLMAP's three files).
inline constexpr std::string_view kPartSeparator = "\n--facerig-fuzz-part--\n";

/// A folder private to this process, created on first use (under $TMPDIR or /tmp).
inline const std::string& TempDir() {
  static const std::string dir = [] {
    const char* base = std::getenv("TMPDIR");
    std::string tmpl = std::string(base && *base ? base : "/tmp") + "/facerig-fuzz-XXXXXX";
    if (!mkdtemp(tmpl.data())) std::abort();
    return tmpl;
  }();
  return dir;
}

/// Writes `bytes` to TempDir()/name and returns the path.
inline std::string WriteFile(const std::string& name, std::string_view bytes) {
  const std::string path = TempDir() + "/" + name;
  std::ofstream os(path, std::ios::binary | std::ios::trunc);
  os.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  os.close();
  if (!os) std::abort();
  return path;
}

inline std::string_view View(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// Splits a multi-file input at kPartSeparator into exactly `n` parts (missing ones empty,
/// extra separators stay inside the last part).
inline std::vector<std::string_view> SplitParts(std::string_view all, int n) {
  std::vector<std::string_view> parts;
  for (int i = 0; i + 1 < n; ++i) {
    const size_t at = all.find(kPartSeparator);
    if (at == std::string_view::npos) break;
    parts.push_back(all.substr(0, at));
    all.remove_prefix(at + kPartSeparator.size());
  }
  parts.push_back(all);
  while (static_cast<int>(parts.size()) < n) parts.emplace_back();
  return parts;
}

/// Runs `read`; a facerig::Error is the expected way to reject an input.
template <typename F>
void ExpectOnlyFacerigErrors(F&& read) {
  try {
    read();
  } catch (const facerig::Error&) {
  }
}

/// The per-frame files a command would write for `names` (as `reconstruct` and `retarget
/// --out DIR/` derive them): every name either is refused with facerig::Error or gives a file
/// directly inside the output folder; anything else aborts (libFuzzer reports it).
inline void ExpectFramePathsInsideOutput(const std::vector<std::string>& names) {
  namespace fs = std::filesystem;
  const fs::path out = fs::path(TempDir()) / "out";
  ExpectOnlyFacerigErrors([&] {
    CheckFileStems(names, "frame name", "fuzz input");
    for (const auto& n : names) {
      const fs::path p(PathInFolder(out.string(), n, ".ply", "frame name", "fuzz input"));
      if (p.lexically_normal().parent_path() != out.lexically_normal()) std::abort();
    }
  });
}

}  // namespace facerig::fuzz
