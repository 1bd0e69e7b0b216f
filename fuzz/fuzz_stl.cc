// libFuzzer target: the STL reader (core/mesh_io.h).
#include "fuzz/fuzz_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  facerig::fuzz::FuzzMeshFile("input.stl", facerig::fuzz::View(data, size));
  return 0;
}
