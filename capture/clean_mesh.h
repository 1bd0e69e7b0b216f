// The `clean` stage (docs/pipeline.md: `facerig clean --in scan.ply --out clean.ply --report r.json`):
// turns a raw reconstruction into one manifold face mesh and counts every defect it fixed.
//
// Steps, in order (each in its own file):
//   1. degenerate and duplicate faces            capture/fix_nonmanifold.h
//   2. non-manifold edges, orientation, vertices capture/fix_nonmanifold.h
//   3. border band and border spikes             capture/trim_borders.h
//   4. one component: islands and other pieces   capture/remove_components.h
//   5. holes up to a size limit (Liepa 2003)     capture/fill_holes.h
//   6. optional bilateral denoising              capture/denoise.h
//   7. optional decimation to a vertex count     capture/decimate.h
// After it: one component, no non-manifold edge or vertex, no degenerate or duplicate face,
// every hole under the limits filled, colours carried (filled vertices interpolate them).
// Surviving vertices keep their relative order; CleanReport::new_from_old maps raw-scan
// indices (e.g. landmarks picked on the raw scan) to the cleaned mesh.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <utility>
#include <vector>

#include "capture/fill_holes.h"
#include "capture/remove_components.h"
#include "core/mesh.h"
#include "core/topology.h"

namespace facerig {

struct CleanOptions {
  // Components.
  /// Pieces with less than this fraction of the scan's surface area are islands; [0, 1).
  double min_component_fraction = 0.01;
  /// Which piece is the face: the largest, or the large one nearest the scan's centre.
  KeepComponent keep_component = KeepComponent::kLargest;

  // Border.
  /// Width (mm, along edges) of a band removed along every boundary; 0 = none.
  double border_trim_width_mm = 0.0;
  /// Border spikes: a boundary vertex whose longest edge, or whose distance from its
  /// neighbours' mean, exceeds this many local median edge lengths is trimmed; 0 = off,
  /// else > 1.
  double spike_threshold = 4.0;
  /// Spike trimming passes (a spike n triangles long needs n); [0, 100].
  int spike_passes = 4;

  // Holes.
  bool fill_holes = true;
  /// Holes with more rim edges than this stay open; [3, 1000].
  int max_hole_edges = 300;
  /// Holes wider than this (largest rim-to-rim distance, mm) stay open; 0 = no limit.
  /// 12 mm closes reconstruction gaps but leaves eyes (about 30 mm) and mouth open.
  double max_hole_diameter_mm = 12.0;
  Fairing hole_fairing = Fairing::kBiLaplacian;

  // Smoothing and resolution.
  /// Bilateral denoising iterations; 0 = off (default), 1..3 is light. [0, 100]
  int denoise_iterations = 0;
  /// Decimate to this many vertices; 0 = keep the resolution.
  int target_vertices = 0;

  /// A result with fewer faces than this means the input was not a surface: InvalidInput.
  int min_result_faces = 10;

  bool Check() const;
};

struct CleanReport {
  int vertices_before = 0;
  int faces_before = 0;
  int vertices_after = 0;
  int faces_after = 0;

  int degenerate_faces_removed = 0;
  int duplicate_faces_removed = 0;
  /// Vertices merged to collapse zero-area faces.
  int vertices_merged = 0;

  int nonmanifold_edges_fixed = 0;
  /// Faces removed at non-manifold edges (fins) or for non-orientable spots.
  int nonmanifold_faces_removed = 0;
  int nonmanifold_vertices_fixed = 0;
  /// Vertices appended to split non-manifold vertices.
  int vertices_split = 0;
  int faces_flipped = 0;

  int border_faces_trimmed = 0;
  int border_spikes_trimmed = 0;
  int spike_faces_removed = 0;

  int components_before = 0;
  int islands_removed = 0;
  int island_faces_removed = 0;
  /// Large pieces that are not the face (body, clothes, background) and their faces.
  int large_components_removed = 0;
  int large_component_faces_removed = 0;

  int holes_found = 0;
  int holes_filled = 0;
  int holes_left_too_large = 0;
  int holes_left_failed = 0;
  int hole_vertices_added = 0;
  int hole_faces_added = 0;

  int denoise_iterations = 0;
  double denoise_mean_displacement_mm = 0;

  int decimated_vertices_removed = 0;
  int unreferenced_vertices_removed = 0;

  /// Topology of the input and of the result.
  TopologyStats before;
  TopologyStats after;

  /// #V (input) entries: index of each input vertex in the cleaned mesh, -1 if removed
  /// (a vertex merged into another maps to that one).
  std::vector<int> new_from_old;
  /// Indices (cleaned mesh) of the vertices created by hole filling.
  std::vector<int> filled_vertices;
  /// Wall time of each step (name, seconds), for benchmarks; not part of ToJson.
  std::vector<std::pair<std::string, double>> step_seconds;
};

/// Cleans `mesh` in place. Throws InvalidInput on invalid options, an empty mesh, a mesh
/// without faces, invalid indices/coordinates, or when nothing surface-like is left.
CleanReport CleanMesh(Mesh& mesh, const CleanOptions& options = {});

/// The report for `--report` (counts and topology; the index map is not included).
nlohmann::json ToJson(const CleanReport& report);

}  // namespace facerig
