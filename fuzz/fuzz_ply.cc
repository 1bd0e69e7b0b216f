// libFuzzer target: the PLY reader (core/mesh_io.h).
#include "fuzz/fuzz_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  facerig::fuzz::FuzzMeshFile("input.ply", facerig::fuzz::View(data, size));
  return 0;
}
