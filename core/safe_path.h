// Names read from files that become paths. Such names (motion frames, pipeline-file
// blendshape frames, take frames, batch manifest entries, a mesh's texture, a calibration's
// image names) may come from another person or tool, so they never choose where facerig writes
// or reads: a name that becomes a file is a safe stem (no separator, not "." or "..", no control
// character or NUL, not empty or overlong); a relative path read from a file stays inside the
// folder it is relative to. Paths a user types on the command line or in their own pipeline
// file are theirs and are not checked here.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace facerig {

struct FileStemOptions {
  /// Longest stem in bytes: leaves room for an extension within NAME_MAX (255).
  static constexpr std::size_t kDefaultMaxBytes = 200;
  std::size_t max_bytes = kDefaultMaxBytes;
  /// Throws InvalidInput when max_bytes is 0 or over 240.
  void Check() const;
};

/// Why `name` is not a safe file stem ("" when it is one): "is empty", "is '..'",
/// "holds a path separator", "holds control character 0x00", "is over 200 bytes".
std::string FileStemProblem(const std::string& name, const FileStemOptions& options = {});

/// `name` unchanged when it is a safe file stem; else throws InvalidInput
///   "<what> \"<name, control characters escaped>\" <problem>, <where>; rename it ..."
/// `what` says what the name is ("motion frame name"), `where` the file it came from.
const std::string& CheckFileStem(const std::string& name, const std::string& what,
                                 const std::string& where, const FileStemOptions& options = {});

/// CheckFileStem on every name, then that no two are equal (two frames would write one file).
void CheckFileStems(const std::vector<std::string>& names, const std::string& what,
                    const std::string& where, const FileStemOptions& options = {});

/// `dir`/`name``ext` for a name checked by CheckFileStem: always a file directly inside `dir`.
std::string PathInFolder(const std::string& dir, const std::string& name, const std::string& ext,
                         const std::string& what, const std::string& where);

/// `dir`/`relative` (lexically normal) when `relative` is a relative path without control
/// characters that stays inside `dir` (no leading "..", not absolute; '\\' read as '/'), else "".
std::string PathInside(const std::string& dir, const std::string& relative);

/// A file named inside a mesh or calibration file, looked up in `dir`: PathInside(dir, name),
/// or, when `name` is absolute or leaves `dir` (a path from the machine that wrote the file),
/// the same file name directly in `dir`; "" when there is none.
std::string FileNamedIn(const std::string& dir, const std::string& name);

/// `name` with control characters and non-ASCII bytes as \xNN, and at most 64 bytes of it
/// (then "..."): safe to print in an error line.
std::string PrintableName(const std::string& name);

}  // namespace facerig
