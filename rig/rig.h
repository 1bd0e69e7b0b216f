// The rig: a rest mesh and sparse weights over its feature points, applied by eq. (6):
//   v_f = v_0 + sum_k W(v, k) (feature_k,f - feature_k,0).
//
// The .rig file (version 1), self-contained, little-endian:
//   line 1   "facerig.rig 1\n"                         magic and version
//   line 2   "<n>\n"                                   byte length of the JSON header
//   n bytes  JSON header: {"format":"facerig.rig","version":1,"units":"mm","method":...,
//            "mesh":{"vertices","faces","sha256" (MeshChecksum of the rest mesh),"uvs","colors"},
//            "features":{"count","ids":[...],"vertices":[...]},"segments":S,
//            "weights":{"rows","cols","nnz"},"report":{...} (free-form; a rig trained on shapes
//            carries "report":{"train":{...}}, see rig/train_rig.h),
//            "arrays":[{"name","dtype":"f64|i32|u8","rows","cols","offset","bytes"},...],
//            "blob":{"bytes","sha256"}}
//   blob     the arrays back to back: V f64 #Vx3 (mm), F i32 #Fx3, [UV f64 #Tx2, FUV i32 #Fx3],
//            [C u8 #Vx3], segments i32 #Sx3 (feature indices), vertex_segment i32 #V,
//            w_outer i32 #V+1, w_inner i32 nnz (feature index), w_value f64 nnz (CSR, row = vertex)
// The reader rejects another magic, format or version, a blob whose size or SHA-256 differs, a
// rest mesh whose checksum differs, and any index out of range.
#pragma once

#include <string>
#include <vector>

#include "core/mesh.h"
#include "rig/weight_matrix.h"

namespace facerig {

struct Rig {
  /// Fitting method name (FitMethods(): "sparse-biharmonic", "bezier2", "bezier3", "nearest",
  /// "barycentric", "rbf", "biharmonic", ...).
  std::string method;
  /// Rest (neutral) mesh: positions (mm), faces, UVs and colours where present.
  Mesh rest;
  /// MeshChecksum(rest).
  std::string rest_sha256;
  /// #F feature ids and their vertex indices into `rest`.
  std::vector<int> feature_ids;
  std::vector<int> feature_vertices;
  /// #S by 3 segmentation triangles (feature indices), and #V segment per vertex (-1 none).
  RowMatrixX3i segments;
  std::vector<int> vertex_segment;
  /// #V by #F sparse weights (row-major).
  WeightMatrix weights;
  /// Free-form fit report (JSON text), kept in the file.
  std::string report_json = "{}";

  int num_features() const { return static_cast<int>(feature_vertices.size()); }
  int num_vertices() const { return rest.num_vertices(); }
  /// #F by 3 rest positions of the features (mm).
  RowMatrixX3d FeatureRestPositions() const;
  /// Eq. (6): #V by 3 positions for #F by 3 feature displacements (mm). Throws InvalidInput
  /// on a wrong shape.
  RowMatrixX3d Apply(const RowMatrixX3d& feature_displacements) const;
  /// Eq. (6) without allocation: out (#V*3, row-major) = rest + W * disp (#F*3, row-major).
  void ApplyInto(const double* feature_displacements, double* out_positions) const;
  /// Throws InvalidInput naming the first inconsistency (sizes, indices, non-finite weights).
  void Validate(const std::string& where) const;
};

/// Eq. (6) for many frames of one rig: the weights packed once (PackWeights), each frame
/// through ApplyPackedWeights (AVX2/FMA where the CPU has it), the product `facerig reconstruct`
/// and `facerig retarget` use. Same positions as Rig::Apply to rounding (FMA vs separate
/// multiply-add: ~1e-13 mm). Keeps a reference to `rig`, which must outlive it and not change.
class RigEvaluator {
 public:
  explicit RigEvaluator(const Rig& rig);
  const Rig& rig() const { return rig_; }
  const PackedWeights& packed() const { return packed_; }
  /// #V by 3 positions for #F by 3 feature displacements. Throws InvalidInput on a wrong shape
  /// or non-finite displacements.
  RowMatrixX3d Apply(const RowMatrixX3d& feature_displacements) const;
  /// Without allocation or checks: out (#V*3) = rest + W * disp (#F*3, finite), row-major.
  void ApplyInto(const double* feature_displacements, double* out_positions) const;

 private:
  const Rig& rig_;
  PackedWeights packed_;
};

/// Serialises to the .rig byte layout above / parses it (`where` names the source in errors).
std::string RigToBytes(const Rig& rig);
Rig RigFromBytes(const std::string& bytes, const std::string& where);

/// Atomic write; IoError on failure.
void WriteRig(const std::string& path, const Rig& rig);
/// IoError if missing, InvalidInput if malformed (see the header comment).
Rig ReadRig(const std::string& path);

}  // namespace facerig
