#include "core/errors.h"

namespace facerig {

std::string Where(const std::string& file, long line) {
  if (line < 0) return file;
  return file + ":" + std::to_string(line);
}

}  // namespace facerig
