// Atomic file output: write to "<target>.tmp-XXXX" beside the target, then rename.
// A failure (exception) removes the temporary, so no half-written file is left.
#pragma once

#include <functional>
#include <ostream>
#include <opencv2/core.hpp>
#include <string>

namespace facerig {

/// Calls `write(stream)` on a temporary file beside `path`, then renames it to `path`.
/// Throws IoError if the folder does not exist or is not writable, or a write fails.
void WriteFileAtomically(const std::string& path,
                         const std::function<void(std::ostream&)>& write,
                         bool binary = true);

/// Writes a string atomically.
void WriteTextFileAtomically(const std::string& path, const std::string& text);

/// Writes an image (PNG/JPG by extension) atomically via cv::imencode.
void WriteImageAtomically(const std::string& path, const cv::Mat& image);

/// Reads a whole file; IoError if missing or unreadable, InvalidInput if over max_bytes.
std::string ReadFileToString(const std::string& path, long long max_bytes = 1LL << 30);

/// Creates a folder and its parents; IoError on failure.
void MakeDirectories(const std::string& path);

}  // namespace facerig
