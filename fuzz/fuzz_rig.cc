// libFuzzer target: the .rig reader (rig/rig.h), including Rig::Validate on what it accepts.
#include "fuzz/fuzz_common.h"
#include "rig/rig.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facerig::fuzz;
  const std::string path = WriteFile("input.rig", View(data, size));
  ExpectOnlyFacerigErrors([&] {
    const facerig::Rig rig = facerig::ReadRig(path);
    // A rig that reads must be applicable: zero motion gives the rest mesh.
    facerig::RowMatrixX3d zero = facerig::RowMatrixX3d::Zero(rig.num_features(), 3);
    (void)rig.Apply(zero);
  });
  return 0;
}
