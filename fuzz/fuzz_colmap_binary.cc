// libFuzzer target: COLMAP binary models and the fused point cloud's visibility file. Input:
// cameras.bin, images.bin, points3D.bin, fused.ply.vis separated by kPartSeparator; the model
// is read by capture/colmap_io.h's binary reader, the .vis beside a fixed small fused.ply.
#include "capture/colmap_io.h"
#include "fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facerig;
  using namespace facerig::fuzz;
  static const std::string fused = WriteFile(
      "fused.ply",
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n");
  const auto parts = SplitParts(View(data, size), 4);
  WriteFile("cameras.bin", parts[0]);
  WriteFile("images.bin", parts[1]);
  WriteFile("points3D.bin", parts[2]);
  WriteFile("fused.ply.vis", parts[3]);
  ExpectOnlyFacerigErrors([&] { (void)ReadColmapModelBinaryFiles(TempDir()).PosedCameras(); });
  ExpectOnlyFacerigErrors([&] { (void)ReadColmapFused(fused); });
  return 0;
}
