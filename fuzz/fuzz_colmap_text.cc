// libFuzzer target: COLMAP text models. Input: cameras.txt, images.txt, points3D.txt separated
// by kPartSeparator; read by the capture reader (capture/colmap_io.h) and by the calibration
// reader of core/camera.h.
#include "capture/colmap_io.h"
#include "fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facerig;
  using namespace facerig::fuzz;
  const auto parts = SplitParts(View(data, size), 3);
  WriteFile("cameras.txt", parts[0]);
  WriteFile("images.txt", parts[1]);
  WriteFile("points3D.txt", parts[2]);
  ExpectOnlyFacerigErrors([&] { (void)ReadColmapModelTextFiles(TempDir()).PosedCameras(); });
  ExpectOnlyFacerigErrors([&] { (void)ReadColmapModelText(TempDir()); });
  return 0;
}
