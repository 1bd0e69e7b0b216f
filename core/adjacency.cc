#include "core/adjacency.h"

#include <algorithm>

namespace facerig {

Adjacency VertexFaces(const Mesh& mesh) {
  Adjacency adj;
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  adj.offsets.assign(nv + 1, 0);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) ++adj.offsets[mesh.F(f, k) + 1];
  for (int v = 0; v < nv; ++v) adj.offsets[v + 1] += adj.offsets[v];
  adj.items.resize(adj.offsets[nv]);
  std::vector<int> fill(adj.offsets.begin(), adj.offsets.end() - 1);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) adj.items[fill[mesh.F(f, k)]++] = f;
  return adj;
}

Adjacency VertexNeighbors(const Mesh& mesh) {
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  Adjacency raw;
  raw.offsets.assign(nv + 1, 0);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) raw.offsets[mesh.F(f, k) + 1] += 2;
  for (int v = 0; v < nv; ++v) raw.offsets[v + 1] += raw.offsets[v];
  raw.items.resize(raw.offsets[nv]);
  std::vector<int> fill(raw.offsets.begin(), raw.offsets.end() - 1);
  for (int f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.F(f, k);
      raw.items[fill[v]++] = mesh.F(f, (k + 1) % 3);
      raw.items[fill[v]++] = mesh.F(f, (k + 2) % 3);
    }
  }
  Adjacency adj;
  adj.offsets.assign(nv + 1, 0);
  adj.items.reserve(raw.items.size() / 2 + 16);
  for (int v = 0; v < nv; ++v) {
    int* b = raw.items.data() + raw.offsets[v];
    int* e = raw.items.data() + raw.offsets[v + 1];
    std::sort(b, e);
    e = std::unique(b, e);
    for (int* p = b; p != e; ++p)
      if (*p != v) adj.items.push_back(*p);
    adj.offsets[v + 1] = static_cast<int>(adj.items.size());
  }
  return adj;
}

}  // namespace facerig
