// glTF test helpers: load a file with tinygltf, read an accessor (dense + sparse), and run the
// Khronos glTF-Validator (npm gltf-validator, installed into the build folder on first use).
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <tiny_gltf.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace facerig {

inline bool AcceptImage(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                 const unsigned char*, int size, void*) {
  return size > 0;
}

inline tinygltf::Model Load(const std::string& path) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(AcceptImage, nullptr);
  tinygltf::Model m;
  std::string err, warn;
  const bool ok = path.size() > 4 && path.substr(path.size() - 4) == ".glb"
                      ? loader.LoadBinaryFromFile(&m, &err, &warn, path)
                      : loader.LoadASCIIFromFile(&m, &err, &warn, path);
  EXPECT_TRUE(ok) << err;
  EXPECT_TRUE(err.empty()) << err;
  return m;
}

template <typename T>
std::vector<T> Read(const tinygltf::Model& m, int accessor, int comps) {
  const tinygltf::Accessor& a = m.accessors.at(accessor);
  std::vector<T> out(a.count * comps, T(0));
  if (a.bufferView >= 0) {
    const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
    std::memcpy(out.data(), m.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset,
                out.size() * sizeof(T));
  }
  if (a.sparse.isSparse) {
    const auto& iv = m.bufferViews[a.sparse.indices.bufferView];
    const auto& vv = m.bufferViews[a.sparse.values.bufferView];
    const auto* idx =
        reinterpret_cast<const uint32_t*>(m.buffers[iv.buffer].data.data() + iv.byteOffset);
    const auto* val = reinterpret_cast<const T*>(m.buffers[vv.buffer].data.data() + vv.byteOffset);
    for (int i = 0; i < a.sparse.count; ++i)
      for (int c = 0; c < comps; ++c) out[idx[i] * comps + c] = val[i * comps + c];
  }
  return out;
}

// Runs the Khronos glTF-Validator; returns false (with a reason) when it cannot run.
inline bool Validate(const std::string& file, int* rc, std::string* why) {
  const std::string npm = FACERIG_NPM_DIR;
  const std::string module = npm + "/node_modules/gltf-validator";
  if (std::system("node --version > /dev/null 2>&1") != 0) {
    *why = "node is not installed";
    return false;
  }
  if (!std::filesystem::exists(module)) {
    const std::string cmd = "timeout 180 npm install --prefix '" + npm + "' gltf-validator > '" +
                            npm + ".install.log' 2>&1";
    std::filesystem::create_directories(npm);
    if (std::system(cmd.c_str()) != 0 || !std::filesystem::exists(module)) {
      *why = "npm install gltf-validator failed (no network?), see " + npm + ".install.log";
      return false;
    }
  }
  const std::string log = file + ".validator.txt";
  const std::string cmd = "NODE_PATH='" + npm + "/node_modules' node '" +
                          FACERIG_GLTF_VALIDATOR_JS + "' '" + file + "' > '" + log + "' 2>&1";
  const int status = std::system(cmd.c_str());
  *rc = WEXITSTATUS(status);
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  std::printf("glTF-Validator %s: %s", std::filesystem::path(file).filename().c_str(),
              ss.str().c_str());
  if (*rc == 2) {
    *why = "validator could not run: " + ss.str();
    return false;
  }
  return true;
}

}  // namespace facerig
