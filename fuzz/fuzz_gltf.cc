// libFuzzer target: the glTF reader (core/gltf_io.h) on GLB bytes, written as input.glb (the
// JSON chunk, accessors, views, indices, node tree and data URIs inside it). Texture images
// are not decoded here (OpenCV's decoders are not ours).
#include "core/gltf_io.h"
#include "core/topology.h"
#include "fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facerig;
  using namespace facerig::fuzz;
  const std::string path = WriteFile("input.glb", View(data, size));
  ExpectOnlyFacerigErrors([&] {
    ReadMeshOptions options;
    options.max_bytes = 1 << 22;
    options.load_texture = false;
    const GltfScene scene = ReadGltfScene(path, options);
    (void)ComputeTopologyStats(scene.mesh);
    (void)MeshChecksum(scene.mesh);
  });
  return 0;
}
