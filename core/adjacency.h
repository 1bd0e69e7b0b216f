// Vertex adjacency of a triangle mesh in compressed form: the faces around each vertex and
// each vertex's neighbours, for the stages that walk the mesh without a halfedge structure.
#pragma once

#include <vector>

#include "core/mesh.h"

namespace facerig {

/// Compressed adjacency: items of element i are items[offsets[i] .. offsets[i+1]).
struct Adjacency {
  std::vector<int> offsets;
  std::vector<int> items;
  int size(int i) const { return offsets[i + 1] - offsets[i]; }
  const int* begin(int i) const { return items.data() + offsets[i]; }
  const int* end(int i) const { return items.data() + offsets[i + 1]; }
  /// The items of element i, for range-for.
  struct Items {
    const int *first, *last;
    const int* begin() const { return first; }
    const int* end() const { return last; }
  };
  Items operator[](int i) const { return {begin(i), end(i)}; }
  bool empty() const { return offsets.empty(); }
};

/// #V lists of incident faces.
Adjacency VertexFaces(const Mesh& mesh);

/// #V lists of neighbouring vertices (sorted, unique) over the faces.
Adjacency VertexNeighbors(const Mesh& mesh);

}  // namespace facerig
