// Private helpers shared by the mesh readers and writers (core/*_io.cc). Not part of
// the public API: include only from core/ IO sources.
#pragma once

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <string>
#include <string_view>

#include "core/errors.h"
#include "core/mesh.h"
#include "core/mesh_io.h"

namespace facerig {
namespace io_detail {

/// What a malformed-file message tells the user to do.
inline constexpr const char* kFixFile = "fix the file or re-export it from the modelling tool";

/// "<path>:<line>" (line <= 0: just the path).
inline std::string AtLine(const std::string& path, long line) {
  return Where(path, line > 0 ? line : -1);
}

/// "<path> at byte <offset>".
inline std::string AtByte(const std::string& path, std::size_t offset) {
  return path + " at byte " + std::to_string(offset);
}

/// Throws InvalidInput("<what>, <where>; <todo>").
[[noreturn]] inline void Fail(const std::string& what, const std::string& where,
                              const std::string& todo = kFixFile) {
  throw InvalidInput(what + ", " + where + "; " + todo);
}

/// Parses a whole token as a double (leading '+' allowed, "nan"/"inf" accepted so that
/// the caller can report them as non-finite). False if the token is not a number.
inline bool ParseDouble(std::string_view tok, double* value) {
  if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
  if (tok.empty()) return false;
  const char* end = tok.data() + tok.size();
  auto res = std::from_chars(tok.data(), end, *value);
  return res.ec == std::errc() && res.ptr == end;
}

/// Parses a whole token as a 64-bit integer (leading '+' allowed).
inline bool ParseInt(std::string_view tok, long long* value) {
  if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
  if (tok.empty()) return false;
  const char* end = tok.data() + tok.size();
  auto res = std::from_chars(tok.data(), end, *value);
  return res.ec == std::errc() && res.ptr == end;
}

inline bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

/// Whitespace-separated tokens of one line.
class Tokens {
 public:
  explicit Tokens(std::string_view s) : s_(s) {}
  /// Next token, false at the end of the line.
  bool Next(std::string_view* tok) {
    std::size_t i = 0;
    while (i < s_.size() && IsBlank(s_[i])) ++i;
    if (i == s_.size()) {
      s_ = {};
      return false;
    }
    std::size_t j = i;
    while (j < s_.size() && !IsBlank(s_[j])) ++j;
    *tok = s_.substr(i, j - i);
    s_.remove_prefix(j);
    return true;
  }
  /// The rest of the line with surrounding blanks removed (for file names with spaces).
  std::string_view Rest() const {
    std::size_t i = 0, j = s_.size();
    while (i < j && IsBlank(s_[i])) ++i;
    while (j > i && IsBlank(s_[j - 1])) --j;
    return s_.substr(i, j - i);
  }

 private:
  std::string_view s_;
};

/// Splits a buffer into lines ('\n', optional '\r' stripped) and counts them (1-based).
class LineReader {
 public:
  LineReader(const char* begin, const char* end) : p_(begin), begin_(begin), end_(end) {}
  bool Next(std::string_view* line) {
    if (p_ >= end_) return false;
    const char* nl = static_cast<const char*>(std::memchr(p_, '\n', end_ - p_));
    const char* stop = nl ? nl : end_;
    const char* e = stop;
    if (e > p_ && e[-1] == '\r') --e;
    *line = std::string_view(p_, e - p_);
    p_ = nl ? nl + 1 : end_;
    ++line_;
    return true;
  }
  /// Number of the line last returned by Next().
  long line() const { return line_; }
  /// Byte offset just after the line last returned.
  std::size_t offset() const { return static_cast<std::size_t>(p_ - begin_); }

 private:
  const char* p_;
  const char* begin_;
  const char* end_;
  long line_ = 0;
};

/// Appends the shortest decimal form that reads back to exactly `v`.
inline void AppendNumber(std::string& out, double v) {
  char buf[32];
  auto res = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, res.ptr);
}
inline void AppendNumber(std::string& out, float v) {
  char buf[32];
  auto res = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, res.ptr);
}
inline void AppendNumber(std::string& out, long long v) {
  char buf[24];
  auto res = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, res.ptr);
}

/// Colour channel from a float in [0, 1] (clamped, rounded).
inline std::uint8_t UnitToByte(double v) {
  if (!(v > 0.0)) return 0;
  if (v >= 1.0) return 255;
  return static_cast<std::uint8_t>(std::lround(v * 255.0));
}

/// Directory part of a path ("" -> ".").
std::string DirName(const std::string& path);
/// File name without directory and extension.
std::string StemName(const std::string& path);

/// A whole file's bytes, memory-mapped when possible (regular files), else read.
/// Throws IoError if missing, a folder or unreadable; InvalidInput if over max_bytes.
class FileBytes {
 public:
  FileBytes(const std::string& path, long long max_bytes);
  ~FileBytes();
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;
  std::string_view view() const { return view_; }

 private:
  void* map_ = nullptr;
  std::size_t map_size_ = 0;
  std::string copy_;
  std::string_view view_;
};

/// Throws IoError if `path` is missing or a folder, InvalidInput if a regular file over
/// max_bytes; returns the size of a regular file, or -1 for other kinds (pipes...).
long long CheckReadableFile(const std::string& path, long long max_bytes);

// Format readers: `data` is the whole file, `path` names it in messages. They fill
// V, F and whatever attributes the file has, check indices and finiteness with the
// location, and leave scaling and final validation to ReadMesh.
Mesh ReadPly(std::string_view data, const std::string& path, const ReadMeshOptions& options);
Mesh ReadObj(std::string_view data, const std::string& path, const ReadMeshOptions& options);
Mesh ReadStl(std::string_view data, const std::string& path, const ReadMeshOptions& options);
Mesh ReadOff(std::string_view data, const std::string& path, const ReadMeshOptions& options);

void WritePly(const std::string& path, const Mesh& mesh, const WriteMeshOptions& options);
void WriteObj(const std::string& path, const Mesh& mesh, const WriteMeshOptions& options);
void WriteStl(const std::string& path, const Mesh& mesh, const WriteMeshOptions& options);
void WriteOff(const std::string& path, const Mesh& mesh, const WriteMeshOptions& options);

}  // namespace io_detail
}  // namespace facerig
