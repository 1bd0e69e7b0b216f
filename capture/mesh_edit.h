// Small editing helpers shared by the clean steps (capture/clean_mesh.h).
//
// The clean steps never renumber vertices while they work: removing faces leaves the
// vertices in place (unreferenced), new vertices are appended. Only the final
// RemoveUnreferencedVertices() compacts, keeping the order of the survivors, so an
// old -> new index map falls out at the end.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "core/adjacency.h"
#include "core/mesh.h"

namespace facerig {

/// Undirected edge key (order-independent).
inline std::uint64_t EdgeKey(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) |
         static_cast<std::uint32_t>(b);
}

/// Removes the faces flagged true (flags: #F) with their FUV rows; vertices stay in place.
/// Returns the number removed.
int RemoveFaces(Mesh& mesh, const std::vector<bool>& remove);

/// Appends a copy of vertex v (position, colour, normal rows); returns the new index.
int DuplicateVertex(Mesh& mesh, int v);

/// Drops vertices that no face uses, keeping the order of the others (UV rows untouched).
/// Returns new_from_old: #V (before) entries, -1 for dropped vertices.
std::vector<int> RemoveUnreferencedVertices(Mesh& mesh);

/// Median edge length over the faces (mm); 0 for a mesh without faces.
double MedianEdgeLength(const Mesh& mesh);

/// Unit normal of the triangle (a, b, c) in this order, zero if degenerate.
Eigen::Vector3d TriangleNormal(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c);

/// Flags of vertices on a boundary edge (an edge with exactly one face). #V entries.
std::vector<char> BoundaryVertices(const Mesh& mesh);

}  // namespace facerig
