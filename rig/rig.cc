#include "rig/rig.h"

#include <cmath>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/json_int.h"
#include "core/sha256.h"

namespace facerig {

RowMatrixX3d Rig::FeatureRestPositions() const {
  RowMatrixX3d p(num_features(), 3);
  for (int f = 0; f < num_features(); ++f) p.row(f) = rest.V.row(feature_vertices[f]);
  return p;
}

RowMatrixX3d Rig::Apply(const RowMatrixX3d& disp) const {
  if (disp.rows() != num_features()) {
    throw InvalidInput("motion has " + std::to_string(disp.rows()) + " feature displacements, " +
                       "the rig has " + std::to_string(num_features()) +
                       " features, reconstruct; use motion for this rig's features");
  }
  RowMatrixX3d out(num_vertices(), 3);
  ApplyInto(disp.data(), out.data());
  return out;
}

RigEvaluator::RigEvaluator(const Rig& rig) : rig_(rig), packed_(PackWeights(rig.weights)) {}

RowMatrixX3d RigEvaluator::Apply(const RowMatrixX3d& disp) const {
  if (disp.rows() != rig_.num_features()) {
    throw InvalidInput("motion has " + std::to_string(disp.rows()) + " feature displacements, " +
                       "the rig has " + std::to_string(rig_.num_features()) +
                       " features, reconstruct; use motion for this rig's features");
  }
  if (!disp.allFinite())
    throw InvalidInput("motion has non-finite feature displacements, reconstruct; give finite "
                       "motion");
  RowMatrixX3d out(rig_.num_vertices(), 3);
  ApplyInto(disp.data(), out.data());
  return out;
}

void RigEvaluator::ApplyInto(const double* disp, double* out) const {
  ApplyPackedWeights(packed_, rig_.rest.V.data(), disp, out);
}

void Rig::ApplyInto(const double* disp, double* out) const {
  const int* outer = weights.outerIndexPtr();
  const int* inner = weights.innerIndexPtr();
  const double* value = weights.valuePtr();
  const double* rest_v = rest.V.data();
  const int nv = num_vertices();
  for (int v = 0; v < nv; ++v) {
    double x = rest_v[3 * v], y = rest_v[3 * v + 1], z = rest_v[3 * v + 2];
    for (int k = outer[v]; k < outer[v + 1]; ++k) {
      const double w = value[k];
      const double* d = disp + 3 * inner[k];
      x += w * d[0];
      y += w * d[1];
      z += w * d[2];
    }
    out[3 * v] = x;
    out[3 * v + 1] = y;
    out[3 * v + 2] = z;
  }
}

void Rig::Validate(const std::string& where) const {
  const int nv = num_vertices();
  const int nf = num_features();
  auto fail = [&](const std::string& what) {
    throw InvalidInput(what + ", " + where + "; the rig is inconsistent, fit it again");
  };
  if (nv == 0) fail("rig has no vertices");
  ValidateMesh(rest, where);
  if (static_cast<int>(feature_ids.size()) != nf) fail("feature ids and vertices differ in count");
  for (int f = 0; f < nf; ++f)
    if (feature_vertices[f] < 0 || feature_vertices[f] >= nv)
      fail("feature " + std::to_string(f) + " vertex " + std::to_string(feature_vertices[f]) +
           " out of range");
  for (int s = 0; s < segments.rows(); ++s)
    for (int k = 0; k < 3; ++k)
      if (segments(s, k) < 0 || segments(s, k) >= nf)
        fail("segment " + std::to_string(s) + " feature index out of range");
  if (!vertex_segment.empty() && static_cast<int>(vertex_segment.size()) != nv)
    fail("vertex_segment size differs from the vertex count");
  for (int v = 0; v < static_cast<int>(vertex_segment.size()); ++v)
    if (vertex_segment[v] < -1 || vertex_segment[v] >= segments.rows())
      fail("vertex " + std::to_string(v) + " segment out of range");
  if (weights.rows() != nv || weights.cols() != nf)
    fail("weights are " + std::to_string(weights.rows()) + " by " + std::to_string(weights.cols()) +
         ", expected " + std::to_string(nv) + " by " + std::to_string(nf));
  if (!weights.isCompressed()) fail("weights are not compressed");
  for (int k = 0; k < weights.nonZeros(); ++k)
    if (!std::isfinite(weights.valuePtr()[k])) fail("non-finite weight");
}

namespace {

constexpr char kMagic[] = "facerig.rig 1\n";

struct ArrayOut {
  std::string name, dtype;
  long long rows, cols;
  const void* data;
  long long bytes;
};

template <typename T>
void Take(const std::string& blob, long long offset, long long bytes, T* out) {
  std::memcpy(out, blob.data() + offset, bytes);
}

}  // namespace

std::string RigToBytes(const Rig& rig) {
  rig.Validate("writing rig");
  std::vector<ArrayOut> arrays;
  auto add = [&](const std::string& name, const std::string& dtype, long long rows, long long cols,
                 const void* data, int elem) {
    arrays.push_back({name, dtype, rows, cols, data, rows * cols * elem});
  };
  const Mesh& m = rig.rest;
  add("V", "f64", m.V.rows(), 3, m.V.data(), 8);
  add("F", "i32", m.F.rows(), 3, m.F.data(), 4);
  if (m.has_uvs()) {
    add("UV", "f64", m.UV.rows(), 2, m.UV.data(), 8);
    add("FUV", "i32", m.FUV.rows(), 3, m.FUV.data(), 4);
  }
  if (m.has_colors()) add("C", "u8", m.C.rows(), 3, m.C.data(), 1);
  add("segments", "i32", rig.segments.rows(), 3, rig.segments.data(), 4);
  std::vector<int> vseg = rig.vertex_segment;
  if (vseg.empty()) vseg.assign(m.num_vertices(), -1);
  add("vertex_segment", "i32", static_cast<long long>(vseg.size()), 1, vseg.data(), 4);
  const WeightMatrix& w = rig.weights;
  add("w_outer", "i32", w.rows() + 1, 1, w.outerIndexPtr(), 4);
  add("w_inner", "i32", w.nonZeros(), 1, w.innerIndexPtr(), 4);
  add("w_value", "f64", w.nonZeros(), 1, w.valuePtr(), 8);
  std::string blob;
  nlohmann::json arr = nlohmann::json::array();
  for (const ArrayOut& a : arrays) {
    arr.push_back({{"name", a.name},
                   {"dtype", a.dtype},
                   {"rows", a.rows},
                   {"cols", a.cols},
                   {"offset", static_cast<long long>(blob.size())},
                   {"bytes", a.bytes}});
    blob.append(static_cast<const char*>(a.data), a.bytes);
  }
  nlohmann::json h;
  h["format"] = "facerig.rig";
  h["version"] = 1;
  h["units"] = "mm";
  h["method"] = rig.method;
  h["mesh"] = {{"vertices", m.num_vertices()},
               {"faces", m.num_faces()},
               {"sha256", MeshChecksum(m)},
               {"uvs", m.has_uvs()},
               {"colors", m.has_colors()}};
  h["features"] = {
      {"count", rig.num_features()}, {"ids", rig.feature_ids}, {"vertices", rig.feature_vertices}};
  h["segments"] = rig.segments.rows();
  h["weights"] = {{"rows", w.rows()}, {"cols", w.cols()}, {"nnz", w.nonZeros()}};
  nlohmann::json report = nlohmann::json::parse(rig.report_json, nullptr, false);
  h["report"] = report.is_discarded() ? nlohmann::json::object() : report;
  h["arrays"] = arr;
  h["blob"] = {{"bytes", static_cast<long long>(blob.size())}, {"sha256", Sha256Hex(blob)}};
  const std::string header = h.dump();
  return std::string(kMagic) + std::to_string(header.size()) + "\n" + header + blob;
}

Rig RigFromBytes(const std::string& bytes, const std::string& where) {
  auto bad = [&](const std::string& what) {
    return InvalidInput(what + ", " + where + "; the file is not a valid facerig rig (version 1)");
  };
  const size_t magic_len = sizeof(kMagic) - 1;
  if (bytes.compare(0, 12, "facerig.rig ") != 0) throw bad("not a facerig rig (bad magic)");
  if (bytes.size() < magic_len || bytes.compare(0, magic_len, kMagic) != 0)
    throw bad("unsupported rig version");
  const size_t nl = bytes.find('\n', magic_len);
  if (nl == std::string::npos || nl - magic_len > 12) throw bad("missing header length");
  long long hlen = -1;
  try {
    hlen = std::stoll(bytes.substr(magic_len, nl - magic_len));
  } catch (...) {
    throw bad("bad header length");
  }
  if (hlen <= 0 || static_cast<size_t>(hlen) > bytes.size() - nl - 1) throw bad("truncated header");
  nlohmann::json h = nlohmann::json::parse(bytes.substr(nl + 1, hlen), nullptr, false);
  if (h.is_discarded() || !h.is_object()) throw bad("header is not JSON");
  if (h.value("format", std::string()) != "facerig.rig")
    throw bad("header format is not facerig.rig");
  if (!h.contains("version") || !h["version"].is_number_integer() || h["version"] != 1)
    throw bad("unsupported rig version");
  const std::string blob = bytes.substr(nl + 1 + hlen);
  Rig rig;
  try {
    if (JsonSize(h.at("blob").at("bytes")) != static_cast<long long>(blob.size()))
      throw bad("blob size differs from the header (truncated file?)");
    if (h["blob"].at("sha256").get<std::string>() != Sha256Hex(blob))
      throw bad("blob checksum mismatch (corrupted file)");
    rig.method = h.at("method").get<std::string>();
    rig.feature_ids = JsonIntVector(h.at("features").at("ids"));
    rig.feature_vertices = JsonIntVector(h["features"].at("vertices"));
    if (h.contains("report")) rig.report_json = h["report"].dump();
    struct ArrayIn {
      std::string dtype;
      long long rows, cols, offset, bytes;
    };
    std::map<std::string, ArrayIn> arrays;
    for (const auto& a : h.at("arrays")) {
      ArrayIn in{a.at("dtype").get<std::string>(), JsonSize(a.at("rows")),
                 JsonSize(a.at("cols")), JsonSize(a.at("offset")), JsonSize(a.at("bytes"))};
      const int elem = in.dtype == "f64" ? 8 : in.dtype == "i32" ? 4 : in.dtype == "u8" ? 1 : 0;
      // Sizes are in [0, 2^53]; rows is bounded by the blob before the product, so it
      // cannot overflow.
      const long long blob_bytes = static_cast<long long>(blob.size());
      if (elem == 0 || in.cols > 16 || in.rows > blob_bytes || in.offset > blob_bytes ||
          in.bytes != in.rows * in.cols * elem || in.offset + in.bytes > blob_bytes)
        throw bad("array " + a.at("name").get<std::string>() + " is out of the blob");
      arrays[a.at("name").get<std::string>()] = in;
    }
    auto need = [&](const std::string& name, const std::string& dtype, long long cols) {
      auto it = arrays.find(name);
      if (it == arrays.end() || it->second.dtype != dtype || it->second.cols != cols)
        throw bad("array " + name + " missing or of the wrong type");
      return it->second;
    };
    const ArrayIn aV = need("V", "f64", 3), aF = need("F", "i32", 3);
    rig.rest.V.resize(aV.rows, 3);
    Take(blob, aV.offset, aV.bytes, rig.rest.V.data());
    rig.rest.F.resize(aF.rows, 3);
    Take(blob, aF.offset, aF.bytes, rig.rest.F.data());
    if (arrays.count("UV")) {
      const ArrayIn aUV = need("UV", "f64", 2), aFUV = need("FUV", "i32", 3);
      rig.rest.UV.resize(aUV.rows, 2);
      Take(blob, aUV.offset, aUV.bytes, rig.rest.UV.data());
      rig.rest.FUV.resize(aFUV.rows, 3);
      Take(blob, aFUV.offset, aFUV.bytes, rig.rest.FUV.data());
      for (int i = 0; i < rig.rest.FUV.size(); ++i)
        if (rig.rest.FUV.data()[i] < 0 || rig.rest.FUV.data()[i] >= rig.rest.UV.rows())
          throw bad("UV index out of range");
      if (rig.rest.FUV.rows() != rig.rest.F.rows()) throw bad("FUV rows differ from faces");
    }
    if (arrays.count("C")) {
      const ArrayIn aC = need("C", "u8", 3);
      rig.rest.C.resize(aC.rows, 3);
      Take(blob, aC.offset, aC.bytes, rig.rest.C.data());
    }
    const ArrayIn aS = need("segments", "i32", 3);
    rig.segments.resize(aS.rows, 3);
    Take(blob, aS.offset, aS.bytes, rig.segments.data());
    const ArrayIn aVS = need("vertex_segment", "i32", 1);
    rig.vertex_segment.resize(aVS.rows);
    Take(blob, aVS.offset, aVS.bytes, rig.vertex_segment.data());
    const ArrayIn aO = need("w_outer", "i32", 1), aI = need("w_inner", "i32", 1),
                  aW = need("w_value", "f64", 1);
    const long long nv = aV.rows, nf = static_cast<long long>(rig.feature_vertices.size());
    if (aO.rows != nv + 1 || aI.rows != aW.rows) throw bad("weight arrays have inconsistent sizes");
    std::vector<int> outer(aO.rows), inner(aI.rows);
    std::vector<double> value(aW.rows);
    Take(blob, aO.offset, aO.bytes, outer.data());
    Take(blob, aI.offset, aI.bytes, inner.data());
    Take(blob, aW.offset, aW.bytes, value.data());
    if (outer[0] != 0 || outer[nv] != aI.rows) throw bad("weight row pointers are inconsistent");
    std::vector<WeightTriplet> trip;
    trip.reserve(value.size());
    for (long long r = 0; r < nv; ++r) {
      if (outer[r + 1] < outer[r]) throw bad("weight row pointers decrease");
      for (int k = outer[r]; k < outer[r + 1]; ++k) {
        if (inner[k] < 0 || inner[k] >= nf)
          throw bad("weight of vertex " + std::to_string(r) + " names feature " +
                    std::to_string(inner[k]) + " out of range");
        trip.emplace_back(static_cast<int>(r), inner[k], value[k]);
      }
    }
    rig.weights = WeightsFromTriplets(static_cast<int>(nv), static_cast<int>(nf), trip);
  } catch (const nlohmann::json::exception& e) {
    throw bad(std::string("malformed header (") + e.what() + ")");
  }
  for (int i = 0; i < rig.rest.F.size(); ++i)
    if (rig.rest.F.data()[i] < 0 || rig.rest.F.data()[i] >= rig.rest.V.rows())
      throw bad("face index out of range");
  rig.rest_sha256 = MeshChecksum(rig.rest);
  const auto mesh_it = h.find("mesh");
  if (mesh_it == h.end() || !mesh_it->is_object() || !mesh_it->contains("sha256") ||
      !(*mesh_it)["sha256"].is_string() ||
      rig.rest_sha256 != (*mesh_it)["sha256"].get<std::string>())
    throw bad("rest mesh checksum mismatch");
  rig.Validate(where);
  return rig;
}

void WriteRig(const std::string& path, const Rig& rig) {
  const std::string bytes = RigToBytes(rig);
  WriteFileAtomically(path, [&](std::ostream& os) { os.write(bytes.data(), bytes.size()); });
}

Rig ReadRig(const std::string& path) { return RigFromBytes(ReadFileToString(path), path); }

}  // namespace facerig
