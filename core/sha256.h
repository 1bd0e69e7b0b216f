// SHA-256 digests (OpenSSL libcrypto), used to tie landmark/feature/rig files to the mesh
// they index.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

namespace facerig {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void Update(const void* data, std::size_t bytes);
  /// Lower-case hex of the digest; the object cannot be updated afterwards.
  std::string HexDigest();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Hex SHA-256 of a byte string.
std::string Sha256Hex(const std::string& bytes);

}  // namespace facerig
