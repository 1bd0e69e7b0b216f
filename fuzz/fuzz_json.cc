// libFuzzer target: every facerig JSON reader. The first byte picks the reader, the rest is
// the file: landmarks.json, features.json, features.json + kPartSeparator + segments.json (the
// segmentation read against those features, as `facerig fit` does), facerig.motion (whose
// frame names must never give a per-frame file outside the output folder).
#include "fuzz/fuzz_common.h"
#include "landmarks/features_io.h"
#include "landmarks/landmarks_io.h"
#include "retarget/motion_io.h"
#include "rig/segments_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facerig;
  using namespace facerig::fuzz;
  if (size < 1) return 0;
  const int which = data[0] % 4;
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
      default:
        ExpectFramePathsInsideOutput(ReadMotion(path).frame_names);
        break;
    }
  });
  return 0;
}
