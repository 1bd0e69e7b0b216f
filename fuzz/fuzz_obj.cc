// libFuzzer target: the OBJ reader with its MTL (core/mesh_io.h). Input: OBJ text, then
// kPartSeparator, then the MTL text, written as input.obj and input.mtl (seeds say
// `mtllib input.mtl`). Texture images are not fuzzed here (OpenCV's decoders are not ours).
#include "fuzz/fuzz_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facerig::fuzz;
  const auto parts = SplitParts(View(data, size), 2);
  WriteFile("input.mtl", parts[1]);
  FuzzMeshFile("input.obj", parts[0]);
  return 0;
}
