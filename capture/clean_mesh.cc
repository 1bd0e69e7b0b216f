#include "capture/clean_mesh.h"

#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numeric>
#include <string>

#include "capture/decimate.h"
#include "capture/denoise.h"
#include "capture/fix_nonmanifold.h"
#include "capture/mesh_edit.h"
#include "capture/trim_borders.h"
#include "core/errors.h"

namespace facerig {

bool CleanOptions::Check() const {
  RemoveComponentsOptions rc{min_component_fraction, keep_component};
  TrimBordersOptions tb{border_trim_width_mm, spike_threshold, spike_passes};
  FillHolesOptions fh;
  fh.max_hole_edges = max_hole_edges;
  fh.max_hole_diameter_mm = max_hole_diameter_mm;
  DenoiseOptions dn;
  dn.iterations = denoise_iterations;
  DecimateOptions dc;
  dc.target_vertices = target_vertices;
  return rc.Check() && tb.Check() && fh.Check() && dn.Check() && dc.Check() &&
         min_result_faces >= 1;
}

namespace {

void RequireFaces(const Mesh& mesh, const CleanReport& report, const char* step) {
  if (mesh.num_faces() > 0) return;
  throw InvalidInput(std::string("no faces left after ") + step + " (input had " +
                     std::to_string(report.faces_before) +
                     " faces), clean; the input is not a surface scan (e.g. only fins or "
                     "degenerate faces)");
}

}  // namespace

CleanReport CleanMesh(Mesh& mesh, const CleanOptions& options) {
  if (!options.Check()) {
    throw InvalidInput(
        "invalid CleanOptions, clean; see capture/clean_mesh.h for the ranges "
        "(min_component_fraction in [0,1), spike_threshold 0 or > 1, max_hole_edges in "
        "[3,1000], max_hole_diameter_mm >= 0, denoise_iterations in [0,100], target_vertices >= "
        "0)");
  }
  if (mesh.num_vertices() == 0) {
    throw InvalidInput("mesh has no vertices, clean input; give a non-empty scan");
  }
  if (mesh.num_faces() == 0) {
    throw InvalidInput("mesh has " + std::to_string(mesh.num_vertices()) +
                       " vertices but no faces, clean input; mesh the point cloud first "
                       "(facerig capture --points)");
  }
  ValidateMesh(mesh, "clean input");
  const bool had_normals = mesh.has_normals();

  CleanReport report;
  auto tick = std::chrono::steady_clock::now();
  auto lap = [&](const char* step) {
    const auto now = std::chrono::steady_clock::now();
    report.step_seconds.push_back({step, std::chrono::duration<double>(now - tick).count()});
    tick = now;
  };
  report.before = ComputeTopologyStats(mesh);
  lap("input_stats");
  report.vertices_before = mesh.num_vertices();
  report.faces_before = mesh.num_faces();
  const int nv0 = mesh.num_vertices();
  // Input index of each current vertex (-1 for created ones); primary = not a split copy.
  std::vector<int> source(nv0);
  std::iota(source.begin(), source.end(), 0);
  std::vector<char> primary(nv0, 1);
  auto append_split = [&](const std::vector<int>& split_from) {
    for (int from : split_from) {
      source.push_back(source[from]);
      primary.push_back(0);
    }
  };

  std::vector<int> merged_into;
  const DegenerateFacesResult deg = RemoveDegenerateFaces(mesh, 1e-12, &merged_into);
  report.degenerate_faces_removed = deg.degenerate_faces_removed;
  report.duplicate_faces_removed = deg.duplicate_faces_removed;
  report.vertices_merged = deg.vertices_merged;
  RequireFaces(mesh, report, "removing degenerate faces");
  lap("degenerate");

  std::vector<int> split_from;
  const NonManifoldResult nm = FixNonManifold(mesh, &split_from);
  append_split(split_from);
  report.nonmanifold_edges_fixed = nm.nonmanifold_edges;
  report.nonmanifold_faces_removed = nm.faces_removed;
  report.nonmanifold_vertices_fixed = nm.nonmanifold_vertices;
  report.vertices_split = nm.vertices_added;
  report.faces_flipped = nm.faces_flipped;
  RequireFaces(mesh, report, "fixing non-manifold edges");
  lap("nonmanifold");

  RemoveComponentsOptions comp_options;
  comp_options.min_component_fraction = options.min_component_fraction;
  comp_options.keep = options.keep_component;
  auto remove_components = [&]() {
    const RemoveComponentsResult comp = RemoveComponents(mesh, comp_options);
    if (report.components_before == 0) report.components_before = comp.components;
    report.islands_removed += comp.islands_removed;
    report.island_faces_removed += comp.island_faces_removed;
    report.large_components_removed += comp.large_components_removed;
    report.large_component_faces_removed += comp.large_component_faces_removed;
  };
  // Islands go before the border is looked at (their rims would look like spikes).
  remove_components();
  lap("components");

  TrimBordersOptions trim_options;
  trim_options.border_width_mm = options.border_trim_width_mm;
  trim_options.spike_threshold = options.spike_threshold;
  trim_options.spike_passes = options.spike_passes;
  const TrimBordersResult trim = TrimBorders(mesh, trim_options);
  report.border_faces_trimmed = trim.border_faces_removed;
  report.border_spikes_trimmed = trim.spikes;
  report.spike_faces_removed = trim.spike_faces_removed;
  RequireFaces(mesh, report, "trimming the border");
  lap("trim_borders");
  if (trim.border_faces_removed + trim.spike_faces_removed > 0) {
    // Removing faces can pinch the border into bow-ties.
    split_from.clear();
    report.nonmanifold_vertices_fixed +=
        SplitNonManifoldVertices(mesh, &split_from, &report.vertices_split);
    append_split(split_from);
    // ... and cut pieces off: they are islands too.
    remove_components();
  }

  if (options.fill_holes) {
    FillHolesOptions fill_options;
    fill_options.max_hole_edges = options.max_hole_edges;
    fill_options.max_hole_diameter_mm = options.max_hole_diameter_mm;
    fill_options.fairing = options.hole_fairing;
    const FillHolesResult fill = FillHoles(mesh, fill_options);
    report.holes_found = fill.holes_found;
    report.holes_filled = fill.holes_filled;
    report.holes_left_too_large = fill.holes_too_large;
    report.holes_left_failed = fill.holes_failed;
    report.hole_vertices_added = fill.vertices_added;
    report.hole_faces_added = fill.faces_added;
    source.resize(mesh.num_vertices(), -1);
    primary.resize(mesh.num_vertices(), 1);
  }
  lap("fill_holes");

  DenoiseOptions denoise_options;
  denoise_options.iterations = options.denoise_iterations;
  const DenoiseResult denoise = Denoise(mesh, denoise_options);
  report.denoise_iterations = denoise.iterations;
  report.denoise_mean_displacement_mm = denoise.mean_displacement_mm;
  lap("denoise");

  // Compact (order-preserving), then decimate; compose the index maps.
  const int before_compact = mesh.num_vertices();
  std::vector<int> map = RemoveUnreferencedVertices(mesh);
  report.unreferenced_vertices_removed = before_compact - mesh.num_vertices();
  if (options.target_vertices > 0) {
    DecimateOptions dec_options;
    dec_options.target_vertices = options.target_vertices;
    std::vector<int> dec_map;
    const DecimateResult dec = Decimate(mesh, dec_options, &dec_map);
    report.decimated_vertices_removed = dec.vertices_removed;
    for (int& m : map)
      if (m >= 0) m = dec_map[m];
  }
  lap("compact_decimate");
  std::vector<int> final_source(mesh.num_vertices(), -1);
  std::vector<char> final_primary(mesh.num_vertices(), 1);
  for (int v = 0; v < static_cast<int>(map.size()); ++v) {
    if (map[v] < 0) continue;
    final_source[map[v]] = source[v];
    final_primary[map[v]] = primary[v];
  }
  report.new_from_old.assign(nv0, -1);
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    const int s = final_source[v];
    if (s < 0) {
      report.filled_vertices.push_back(v);
    } else if (final_primary[v] || report.new_from_old[s] < 0) {
      report.new_from_old[s] = v;
    }
  }
  for (int v = 0; v < nv0; ++v)
    if (report.new_from_old[v] < 0 && merged_into[v] >= 0)
      report.new_from_old[v] = report.new_from_old[merged_into[v]];

  if (mesh.num_faces() < options.min_result_faces) {
    throw InvalidInput(
        "only " + std::to_string(mesh.num_faces()) + " of " + std::to_string(report.faces_before) +
        " faces are left after cleaning (" + std::to_string(report.nonmanifold_faces_removed) +
        " removed at non-manifold edges, " + std::to_string(report.degenerate_faces_removed) +
        " degenerate), clean; the input is not a surface scan");
  }
  if (had_normals) UpdateNormals(mesh);
  report.vertices_after = mesh.num_vertices();
  report.faces_after = mesh.num_faces();
  report.after = ComputeTopologyStats(mesh);
  lap("final_stats");
  return report;
}

nlohmann::json ToJson(const CleanReport& r) {
  nlohmann::json j;
  j["vertices_before"] = r.vertices_before;
  j["faces_before"] = r.faces_before;
  j["vertices_after"] = r.vertices_after;
  j["faces_after"] = r.faces_after;
  j["degenerate_faces_removed"] = r.degenerate_faces_removed;
  j["duplicate_faces_removed"] = r.duplicate_faces_removed;
  j["vertices_merged"] = r.vertices_merged;
  j["nonmanifold_edges_fixed"] = r.nonmanifold_edges_fixed;
  j["nonmanifold_faces_removed"] = r.nonmanifold_faces_removed;
  j["nonmanifold_vertices_fixed"] = r.nonmanifold_vertices_fixed;
  j["vertices_split"] = r.vertices_split;
  j["faces_flipped"] = r.faces_flipped;
  j["border_faces_trimmed"] = r.border_faces_trimmed;
  j["border_spikes_trimmed"] = r.border_spikes_trimmed;
  j["spike_faces_removed"] = r.spike_faces_removed;
  j["components_before"] = r.components_before;
  j["islands_removed"] = r.islands_removed;
  j["island_faces_removed"] = r.island_faces_removed;
  j["large_components_removed"] = r.large_components_removed;
  j["large_component_faces_removed"] = r.large_component_faces_removed;
  j["holes_found"] = r.holes_found;
  j["holes_filled"] = r.holes_filled;
  j["holes_left_too_large"] = r.holes_left_too_large;
  j["holes_left_failed"] = r.holes_left_failed;
  j["hole_vertices_added"] = r.hole_vertices_added;
  j["hole_faces_added"] = r.hole_faces_added;
  j["denoise_iterations"] = r.denoise_iterations;
  j["denoise_mean_displacement_mm"] = r.denoise_mean_displacement_mm;
  j["decimated_vertices_removed"] = r.decimated_vertices_removed;
  j["unreferenced_vertices_removed"] = r.unreferenced_vertices_removed;
  j["before"] = ToJson(r.before);
  j["after"] = ToJson(r.after);
  return j;
}

}  // namespace facerig
