// The face frame of a scan in any orientation, position and unit: the nose tip, the forward
// (out of the face), up and subject's-left axes, and the length of one mesh unit in mm.
//
// How: (1) units: the bounding-box diagonal of a face or head scan is 150..450 mm, so the unit
// is the power of ten that brings it nearest 250 mm (mm, cm, dm, m); (2) forward: over ~400
// directions on the sphere, the most protruding vertex is scored by how far the surface
// falls away from it on a ring 22..32 mm around it (the nose tip falls ~20 mm in every
// direction, the crown of the head ~5 mm, an ear or a chin only on some sides); (3) the
// mid-sagittal plane by reflective symmetry (grid search of the plane's angle about the
// forward axis, then ICP-style refinement of mirror pairs); (4) the up sign from the nose:
// the surface falls much faster below the tip (to the subnasale) than above it (the nasal
// ridge); (5) pitch from the least-squares plane of the face around the nose; (6) the origin:
// the tip vertex moved sideways onto the apex of a quadric fitted to the nose within 9 mm.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "core/mesh.h"

namespace facerig {

struct FaceFrameOptions {
  /// Length of one mesh unit in mm; 0 = estimate from the size (power of ten).
  double mm_per_unit = 0.0;
  /// Number of forward directions tried on the sphere (>= 50).
  int num_directions = 400;
  /// Number of vertices sampled for the searches (>= 500).
  int num_samples = 6000;
  bool Check() const;
};

struct FaceFrame {
  /// Length of one mesh unit in mm (estimated or given).
  double mm_per_unit = 1.0;
  /// Nose tip estimate in mesh coordinates (mesh units): the most protruding vertex near the
  /// symmetry plane, moved sideways onto the apex of the nose's crest (so the head frame's
  /// x = 0 is the nose's midline, not a vertex up to a mesh edge beside it).
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  /// Unit axes in mesh coordinates: out of the face, up (toward the forehead), and the
  /// subject's left (left = up x forward), a right-handed orthonormal frame.
  Eigen::Vector3d forward = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  Eigen::Vector3d left = Eigen::Vector3d::UnitX();
  /// Mean mirror distance (mm) of the face region across the symmetry plane (lower is more
  /// symmetric; a face scan is typically under 1.5 mm).
  double symmetry_rms_mm = 0.0;
  /// Depth (mm) the surface falls on the ring around the nose tip (typical faces 12..30).
  double protrusion_mm = 0.0;

  /// head_from_mesh: mesh units -> mm in the head frame (x left, y up, z forward, origin at
  /// the nose tip).
  Eigen::Vector3d ToHead(const Eigen::Vector3d& p_mesh) const;
  /// Inverse of ToHead.
  Eigen::Vector3d FromHead(const Eigen::Vector3d& p_head) const;
  /// Direction (unit) from head to mesh axes.
  Eigen::Vector3d DirFromHead(const Eigen::Vector3d& d_head) const;
};

/// The length in mm of one unit of a mesh, from its bounding box (1, 10, 100 or 1000...).
double EstimateMmPerUnit(const Mesh& mesh);

/// Estimates the face frame. Throws InvalidInput on bad options, an empty mesh, or a mesh
/// with no face-like protrusion (e.g. a plane).
FaceFrame EstimateFaceFrame(const Mesh& mesh, const FaceFrameOptions& options = {});

/// The frame re-estimated about a known nose tip `tip_mesh` (mesh units), e.g. where another
/// cue shows that `rough`'s tip is another cap (puckered lips, a chin): steps (3)-(5) again
/// from `rough`'s forward axis and units, the tip snapped within 8 mm. Keeps
/// `rough.protrusion_mm`. Throws InvalidInput on bad options or a non-finite tip.
FaceFrame RefineFaceFrameAt(const Mesh& mesh, const FaceFrame& rough,
                            const Eigen::Vector3d& tip_mesh,
                            const FaceFrameOptions& options = {});

/// Mesh vertices in the head frame (#V by 3, mm).
RowMatrixX3d ToHeadFrame(const Mesh& mesh, const FaceFrame& frame);

/// Points of the section of a mesh (vertices `H`, #V by 3, faces `F`) by the plane
/// H(:, axis) = value, sampled every `step` along each crossing triangle's segment; only
/// triangles with a vertex inside the box [lo, hi] are cut.
std::vector<Eigen::Vector3d> PlaneSection(const RowMatrixX3d& H, const RowMatrixX3i& F, int axis,
                                          double value, double step, const Eigen::Vector3d& lo,
                                          const Eigen::Vector3d& hi);

/// The front envelope of section points: over bins of coordinate `param`, the point with the
/// largest coordinate `depth` (NaN where a bin is empty).
struct Envelope {
  double start = 0, bin = 0.5;
  std::vector<double> z;
  std::vector<Eigen::Vector3d> p;
  int size() const { return static_cast<int>(z.size()); }
  double param(int i) const { return start + (i + 0.5) * bin; }
  int index(double t) const { return static_cast<int>(std::floor((t - start) / bin)); }
  /// Depth at parameter t (NaN outside or empty).
  double at(double t) const;
};

Envelope MakeEnvelope(const std::vector<Eigen::Vector3d>& pts, int param, int depth, double lo,
                      double hi, double bin);

/// Concavity D_w(t) = z(t) - (z(t - w) + z(t + w)) / 2 of an envelope (negative in a groove,
/// NaN where a sample is missing).
double Concavity(const Envelope& e, double t, double w);

}  // namespace facerig
