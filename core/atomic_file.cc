#include "core/atomic_file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "core/errors.h"
#include "core/io_detail.h"

namespace facerig {
namespace fs = std::filesystem;

namespace {

std::string ParentOf(const std::string& path) {
  fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

// Unique name beside the target: "<target>.tmp-<pid>-<counter><clock>".
std::string TempNameFor(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  const auto ticks = std::chrono::steady_clock::now().time_since_epoch().count();
  char buf[64];
  std::snprintf(buf, sizeof(buf), ".tmp-%ld-%u-%llx", static_cast<long>(::getpid()),
                counter.fetch_add(1), static_cast<unsigned long long>(ticks) & 0xffffffULL);
  return path + buf;
}

void RemoveQuietly(const std::string& path) {
  std::error_code ec;
  fs::remove(path, ec);
}

}  // namespace

void WriteFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& write,
                         bool binary) {
  if (path.empty()) throw IoError("cannot write a file with an empty name; give an output path");
  const std::string parent = ParentOf(path);
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) {
    throw IoError("cannot write " + path + ", folder " + parent +
                  " does not exist; create it first or choose another output folder");
  }
  if (fs::is_directory(path, ec)) {
    throw IoError("cannot write " + path + ", it is a folder; choose a file name");
  }
  const std::string tmp = TempNameFor(path);
  {
    std::ofstream out(tmp, binary ? std::ios::out | std::ios::binary | std::ios::trunc
                                  : std::ios::out | std::ios::trunc);
    if (!out) {
      throw IoError("cannot create " + tmp + " (writing " + path +
                    "); check that the folder is writable");
    }
    try {
      write(out);
      out.flush();
    } catch (...) {
      out.close();
      RemoveQuietly(tmp);
      throw;
    }
    if (!out) {
      out.close();
      RemoveQuietly(tmp);
      throw IoError("writing " + path + " failed; check free disk space and permissions");
    }
    out.close();
    if (out.fail()) {
      RemoveQuietly(tmp);
      throw IoError("closing " + path + " failed; check free disk space and permissions");
    }
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    RemoveQuietly(tmp);
    throw IoError("cannot rename " + tmp + " to " + path + ": " + ec.message() +
                  "; check permissions of the output folder");
  }
}

void WriteTextFileAtomically(const std::string& path, const std::string& text) {
  WriteFileAtomically(
      path, [&](std::ostream& out) { out.write(text.data(), static_cast<long>(text.size())); },
      true);
}

void WriteImageAtomically(const std::string& path, const cv::Mat& image) {
  if (image.empty()) {
    throw InvalidInput("cannot write an empty image to " + path + "; render or load it first");
  }
  std::string ext = fs::path(path).extension().string();
  if (ext.empty()) {
    throw InvalidInput("image path " + path + " has no extension; use .png or .jpg");
  }
  std::vector<uchar> bytes;
  bool ok = false;
  try {
    ok = cv::imencode(ext, image, bytes);
  } catch (const cv::Exception& e) {
    throw InvalidInput("cannot encode image as " + ext + " for " + path + " (" + e.what() +
                       "); use .png or .jpg and an 8-bit image");
  }
  if (!ok) {
    throw InvalidInput("cannot encode image as " + ext + " for " + path +
                       "; use .png or .jpg and an 8-bit image");
  }
  WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<long>(bytes.size()));
      },
      true);
}

namespace io_detail {

namespace {

// FACERIG_MAX_INPUT_MB=N raises every input size limit to N MiB (for scans that are really
// that large); unset, empty or not a positive whole number: the readers' own limits.
long long EffectiveLimit(long long max_bytes) {
  static const long long env_bytes = [] {
    const char* s = std::getenv("FACERIG_MAX_INPUT_MB");
    if (!s || !*s) return 0LL;
    char* end = nullptr;
    const long long mb = std::strtoll(s, &end, 10);
    if (*end != '\0' || mb <= 0 || mb > (1LL << 40)) return 0LL;
    return mb << 20;
  }();
  return std::max(max_bytes, env_bytes);
}

std::string OverLimitHint() {
  return "; if the file is really that large, set FACERIG_MAX_INPUT_MB to the size in MiB "
         "allowed";
}

}  // namespace

long long CheckReadableFile(const std::string& path, long long max_bytes) {
  max_bytes = EffectiveLimit(max_bytes);
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) {
    throw IoError("cannot open " + path + ", no such file; check the path");
  }
  if (fs::is_directory(st)) {
    throw IoError("cannot read " + path + ", it is a folder; give a file");
  }
  if (!fs::is_regular_file(st)) return -1;
  const auto size = fs::file_size(path, ec);
  if (ec) throw IoError("cannot read the size of " + path + "; check the file");
  if (static_cast<long long>(size) > max_bytes) {
    throw InvalidInput("file is " + std::to_string(size) + " bytes, over the limit of " +
                       std::to_string(max_bytes) + " bytes, " + path + OverLimitHint());
  }
  return static_cast<long long>(size);
}

FileBytes::FileBytes(const std::string& path, long long max_bytes) {
  const long long size = CheckReadableFile(path, max_bytes);
  if (size > 0) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw IoError("cannot open " + path + " for reading; check permissions");
    void* p = ::mmap(nullptr, static_cast<std::size_t>(size), PROT_READ, MAP_PRIVATE, fd, 0);
    ::close(fd);
    if (p != MAP_FAILED) {
      map_ = p;
      map_size_ = static_cast<std::size_t>(size);
      ::madvise(p, map_size_, MADV_SEQUENTIAL | MADV_WILLNEED);
      view_ = std::string_view(static_cast<const char*>(p), map_size_);
      return;
    }
  }
  copy_ = ReadFileToString(path, max_bytes);
  view_ = copy_;
}

FileBytes::~FileBytes() {
  if (map_) ::munmap(map_, map_size_);
}

}  // namespace io_detail

std::string ReadFileToString(const std::string& path, long long max_bytes) {
  max_bytes = io_detail::EffectiveLimit(max_bytes);
  const long long size = io_detail::CheckReadableFile(path, max_bytes);
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw IoError("cannot open " + path + " for reading; check permissions");
  std::string data;
  if (size >= 0) {
    // One read straight into the string (the common case: a regular file).
    data.resize(static_cast<std::size_t>(size));
    const std::size_t got = size ? std::fread(&data[0], 1, data.size(), f) : 0;
    data.resize(got);
  }
  char buf[1 << 16];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) {
    data.append(buf, n);
    if (static_cast<long long>(data.size()) > max_bytes) {
      std::fclose(f);
      throw InvalidInput("file is over the limit of " + std::to_string(max_bytes) + " bytes, " +
                         path + io_detail::OverLimitHint());
    }
  }
  const bool err = std::ferror(f) != 0;
  std::fclose(f);
  if (err) throw IoError("reading " + path + " failed; check the file and the disk");
  return data;
}

void MakeDirectories(const std::string& path) {
  if (path.empty()) return;
  std::error_code ec;
  fs::create_directories(path, ec);
  std::error_code ec2;
  if (ec || !fs::is_directory(path, ec2)) {
    throw IoError("cannot create folder " + path + (ec ? ": " + ec.message() : std::string()) +
                  "; check permissions and that no file has that name");
  }
}

}  // namespace facerig
