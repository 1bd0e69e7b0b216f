// Safe file stems and paths from names read in files (see core/safe_path.h).
#include "core/safe_path.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <set>

#include "core/errors.h"

namespace facerig {

void FileStemOptions::Check() const {
  if (max_bytes == 0 || max_bytes > 240)
    throw InvalidInput("file stem length limit must be 1..240 bytes, FileStemOptions::max_bytes");
}

std::string FileStemProblem(const std::string& name, const FileStemOptions& options) {
  options.Check();
  if (name.empty()) return "is empty";
  if (name == "." || name == "..") return "is '" + name + "'";
  for (const char ch : name) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '/' || c == '\\') return "holds a path separator";
    if (c < 0x20 || c == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02x", c);
      return std::string("holds control character ") + hex;
    }
  }
  if (name.size() > options.max_bytes)
    return "is over " + std::to_string(options.max_bytes) + " bytes";
  return "";
}

namespace {

bool HasControl(const std::string& s) {
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7f) return true;
  }
  return false;
}

}  // namespace

std::string PathInside(const std::string& dir, const std::string& relative) {
  namespace fs = std::filesystem;
  std::string name = relative;
  std::replace(name.begin(), name.end(), '\\', '/');
  if (name.empty() || HasControl(name)) return "";
  const bool drive =
      name.size() >= 2 && std::isalpha(static_cast<unsigned char>(name[0])) && name[1] == ':';
  if (drive) return "";  // "C:/..." is absolute where the file was written
  const fs::path p = fs::path(name).lexically_normal();
  if (p.is_absolute() || p.has_root_name() || p.has_root_directory()) return "";
  if (p.empty() || *p.begin() == ".." || p == ".") return "";
  return (fs::path(dir) / p).lexically_normal().string();
}

std::string FileNamedIn(const std::string& dir, const std::string& name) {
  namespace fs = std::filesystem;
  std::string found = PathInside(dir, name);
  if (found.empty()) {
    std::string n = name;
    std::replace(n.begin(), n.end(), '\\', '/');
    const std::string base = fs::path(n).filename().string();
    if (!FileStemProblem(base).empty()) return "";
    found = PathInside(dir, base);
  }
  std::error_code ec;
  const fs::path absolute = fs::absolute(found, ec);
  return ec ? found : absolute.lexically_normal().string();
}

std::string PrintableName(const std::string& name) {
  constexpr std::size_t kShown = 64;
  std::string out;
  for (std::size_t i = 0; i < name.size() && i < kShown; ++i) {
    const auto c = static_cast<unsigned char>(name[i]);
    if (c < 0x20 || c >= 0x7f || c == '"') {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    } else {
      out += static_cast<char>(c);
    }
  }
  if (name.size() > kShown) out += "...";
  return out;
}

const std::string& CheckFileStem(const std::string& name, const std::string& what,
                                 const std::string& where, const FileStemOptions& options) {
  const std::string problem = FileStemProblem(name, options);
  if (!problem.empty())
    throw InvalidInput(what + " \"" + PrintableName(name) + "\" " + problem +
                       " and cannot name a file, " + where +
                       "; rename it (a plain file name: no folders, no control characters)");
  return name;
}

void CheckFileStems(const std::vector<std::string>& names, const std::string& what,
                    const std::string& where, const FileStemOptions& options) {
  std::set<std::string> seen;
  for (const auto& n : names) {
    CheckFileStem(n, what, where, options);
    if (!seen.insert(n).second)
      throw InvalidInput("two " + what + "s are \"" + PrintableName(n) + "\", " + where +
                         "; give every frame its own name");
  }
}

std::string PathInFolder(const std::string& dir, const std::string& name, const std::string& ext,
                         const std::string& what, const std::string& where) {
  return (std::filesystem::path(dir) / (CheckFileStem(name, what, where) + ext)).string();
}

}  // namespace facerig
