// libFuzzer target: every facerig JSON reader. The first byte picks the reader, the rest is
// the file: landmarks.json, features.json, features.json + kPartSeparator + segments.json (the
// segmentation read against those features, as `facerig fit` does), facerig.motion (whose
// frame names must never give a per-frame file outside the output folder), facerig.take (a
// take's truth, whose true meshes must never lie outside its folder).
#include <algorithm>
#include <filesystem>

#include "fuzz/fuzz_common.h"
#include "landmarks/features_io.h"
#include "landmarks/landmarks_io.h"
#include "retarget/motion_io.h"
#include "rig/segments_io.h"
#include "track/take_truth.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facerig;
  using namespace facerig::fuzz;
  if (size < 1) return 0;
  const int which = data[0] % 5;
  const std::string_view rest = View(data + 1, size - 1);
  const std::string path = WriteFile("input.json", rest);
  ExpectOnlyFacerigErrors([&] {
    switch (which) {
      case 0: (void)ReadLandmarks(path); break;
      case 1: (void)ReadFeatures(path); break;
      case 2: {
        const auto parts = SplitParts(rest, 2);
        const Features features = ReadFeatures(WriteFile("features.json", parts[0]));
        (void)ReadSegmentation(WriteFile("segments.json", parts[1]), features);
        break;
      }
      case 3:
        ExpectFramePathsInsideOutput(ReadMotion(path).frame_names);
        break;
      default: {
        namespace fs = std::filesystem;
        const fs::path dir = fs::path(path).parent_path().lexically_normal();
        for (const auto& f : ReadTakeTruth(path).frames) {
          const fs::path mesh = fs::path(f.truth_mesh).lexically_normal();
          if (std::mismatch(dir.begin(), dir.end(), mesh.begin(), mesh.end()).first != dir.end())
            std::abort();
        }
        break;
      }
    }
  });
  return 0;
}
