// One mesh-reader fuzz target per format: the bytes become a file with the format's
// extension, read by ReadMesh (the product's entry point: format parse, scaling, validation);
// a mesh that reads is then checked and summarised as the clean stage would.
#pragma once

#include "core/mesh_io.h"
#include "core/mesh.h"
#include "core/topology.h"
#include "fuzz/fuzz_common.h"

namespace facerig::fuzz {

inline void FuzzMeshFile(const std::string& name, std::string_view bytes) {
  const std::string path = WriteFile(name, bytes);
  ExpectOnlyFacerigErrors([&] {
    ReadMeshOptions options;
    options.max_bytes = 1 << 22;
    const Mesh mesh = ReadMesh(path, options);
    const TopologyStats stats = ComputeTopologyStats(mesh);
    (void)stats;
    (void)MeshChecksum(mesh);
    (void)BoundaryLoops(mesh);
    (void)FaceComponents(mesh);
  });
}

}  // namespace facerig::fuzz
