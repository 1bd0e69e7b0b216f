// libFuzzer target: the OpenCV YAML calibration readers (core/camera.h). The first byte picks
// the reader (single camera, stereo, structured light, multi-view); the rest is the file.
#include "core/camera.h"
#include "fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facerig;
  using namespace facerig::fuzz;
  if (size < 1) return 0;
  const int which = data[0] % 4;
  const std::string path = WriteFile("calibration.yaml", View(data + 1, size - 1));
  ExpectOnlyFacerigErrors([&] {
    switch (which) {
      case 0: (void)ReadCameraYaml(path); break;
      case 1: (void)ReadStereoCalibrationYaml(path); break;
      case 2: (void)ReadStructuredLightCalibrationYaml(path); break;
      default: (void)ReadMultiviewCalibrationYaml(path); break;
    }
  });
  return 0;
}
