// PLY reader and writer (ASCII, binary little and big endian).
//
// Reader: any scalar type for any property; vertex x y z, optional nx ny nz, red green
// blue (integer 0..255 or float 0..1; alpha ignored), optional per-vertex u v (also s t,
// texture_u texture_v); face list vertex_indices or vertex_index (any count/index types),
// optional per-face list texcoord (2 floats per corner). N-gons are fan-triangulated.
// Unknown elements and properties are skipped (binary: by size; lists: by their count).
// "comment TextureFile <name>" (MeshLab) loads the texture when the mesh has UVs.
// The whole file is in memory and parsed by pointer; every binary read is bounds-checked
// and element/list counts are checked against the bytes left before anything is allocated.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <type_traits>
#include <vector>

#include "core/atomic_file.h"
#include "core/io_detail.h"
#include "core/safe_path.h"

namespace facerig {
namespace io_detail {
namespace {

enum class PType { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

std::size_t SizeOf(PType t) {
  switch (t) {
    case PType::kInt8:
    case PType::kUInt8:
      return 1;
    case PType::kInt16:
    case PType::kUInt16:
      return 2;
    case PType::kInt32:
    case PType::kUInt32:
    case PType::kFloat32:
      return 4;
    case PType::kFloat64:
      return 8;
  }
  return 1;
}

bool IsFloat(PType t) { return t == PType::kFloat32 || t == PType::kFloat64; }

bool ParseType(std::string_view s, PType* t) {
  if (s == "char" || s == "int8")
    *t = PType::kInt8;
  else if (s == "uchar" || s == "uint8")
    *t = PType::kUInt8;
  else if (s == "short" || s == "int16")
    *t = PType::kInt16;
  else if (s == "ushort" || s == "uint16")
    *t = PType::kUInt16;
  else if (s == "int" || s == "int32")
    *t = PType::kInt32;
  else if (s == "uint" || s == "uint32")
    *t = PType::kUInt32;
  else if (s == "float" || s == "float32")
    *t = PType::kFloat32;
  else if (s == "double" || s == "float64")
    *t = PType::kFloat64;
  else
    return false;
  return true;
}

enum Role {
  kSkip,
  kX,
  kY,
  kZ,
  kNX,
  kNY,
  kNZ,
  kRed,
  kGreen,
  kBlue,
  kU,
  kV,
  kIndices,
  kTexcoord,
};

struct Property {
  std::string name;
  bool is_list = false;
  PType count_type = PType::kUInt8;
  PType type = PType::kFloat32;
  Role role = kSkip;
};

struct Element {
  std::string name;
  long long count = 0;
  long line = 0;
  std::vector<Property> props;
};

enum class Encoding { kAscii, kLittle, kBig };

constexpr bool kHostLittle = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;

template <typename U>
U ByteSwap(U u) {
  if constexpr (sizeof(U) == 2) return static_cast<U>(__builtin_bswap16(u));
  if constexpr (sizeof(U) == 4) return static_cast<U>(__builtin_bswap32(u));
  if constexpr (sizeof(U) == 8) return static_cast<U>(__builtin_bswap64(u));
  return u;
}

template <typename T, typename U>
T Load(const unsigned char* p, bool swap) {
  U u;
  std::memcpy(&u, p, sizeof(U));
  if (swap) u = ByteSwap(u);
  T t;
  std::memcpy(&t, &u, sizeof(T));
  return t;
}

inline __attribute__((always_inline)) double LoadScalar(PType t, const unsigned char* p,
                                                        bool swap) {
  switch (t) {
    case PType::kInt8:
      return static_cast<std::int8_t>(p[0]);
    case PType::kUInt8:
      return p[0];
    case PType::kInt16:
      return Load<std::int16_t, std::uint16_t>(p, swap);
    case PType::kUInt16:
      return Load<std::uint16_t, std::uint16_t>(p, swap);
    case PType::kInt32:
      return Load<std::int32_t, std::uint32_t>(p, swap);
    case PType::kUInt32:
      return Load<std::uint32_t, std::uint32_t>(p, swap);
    case PType::kFloat32:
      return Load<float, std::uint32_t>(p, swap);
    case PType::kFloat64:
      return Load<double, std::uint64_t>(p, swap);
  }
  return 0.0;
}

// Binary data source. Read() returns false at the end of the data.
class BinarySource {
 public:
  BinarySource(std::string_view data, std::size_t offset, bool swap, const std::string& path)
      : begin_(reinterpret_cast<const unsigned char*>(data.data())),
        p_(begin_ + offset),
        end_(begin_ + data.size()),
        swap_(swap),
        path_(path) {}
  inline __attribute__((always_inline)) bool Read(PType t, double* v) {
    const std::size_t n = SizeOf(t);
    if (static_cast<std::size_t>(end_ - p_) < n) return false;
    *v = LoadScalar(t, p_, swap_);
    last_ = p_;
    p_ += n;
    return true;
  }
  bool Skip(PType t, long long n) {
    const std::size_t bytes = SizeOf(t) * static_cast<std::size_t>(n);
    if (static_cast<std::size_t>(end_ - p_) < bytes) return false;
    p_ += bytes;
    return true;
  }
  static std::size_t MinBytes(PType t) { return SizeOf(t); }
  std::size_t Remaining() const { return static_cast<std::size_t>(end_ - p_); }
  /// Offset of the first byte after the data that is not whitespace, or npos.
  std::size_t TrailingData() const {
    for (const unsigned char* q = p_; q < end_; ++q) {
      if (!IsBlank(static_cast<char>(*q)) && *q != '\n' && *q != 0) {
        return static_cast<std::size_t>(q - begin_);
      }
    }
    return std::string::npos;
  }
  std::string Here() const { return AtByte(path_, static_cast<std::size_t>(p_ - begin_)); }
  /// Where the value last read starts.
  std::string Last() const { return AtByte(path_, static_cast<std::size_t>(last_ - begin_)); }

 private:
  const unsigned char* begin_;
  const unsigned char* p_;
  const unsigned char* last_ = nullptr;
  const unsigned char* end_;
  bool swap_;
  const std::string& path_;
};

// ASCII data source: whitespace-separated numbers across lines, line numbers counted.
class AsciiSource {
 public:
  AsciiSource(std::string_view data, std::size_t offset, long line, const std::string& path)
      : begin_(data.data()),
        p_(data.data() + offset),
        end_(data.data() + data.size()),
        line_(line),
        path_(path) {}
  bool Read(PType, double* v) {
    std::string_view tok;
    if (!NextToken(&tok)) return false;
    if (!ParseDouble(tok, v)) {
      Fail("'" + std::string(tok.substr(0, 40)) + "' is not a number", Here());
    }
    return true;
  }
  bool Skip(PType t, long long n) {
    double v;
    for (long long i = 0; i < n; ++i) {
      if (!Read(t, &v)) return false;
    }
    return true;
  }
  // A number needs at least one character and one separator.
  static std::size_t MinBytes(PType) { return 2; }
  std::size_t Remaining() const { return static_cast<std::size_t>(end_ - p_) + 1; }
  std::string Here() const { return AtLine(path_, line_); }
  std::string Last() const { return AtLine(path_, line_); }
  /// Line of the first non-blank character after the data, or -1.
  long TrailingLine() {
    std::string_view tok;
    return NextToken(&tok) ? line_ : -1;
  }

 private:
  bool NextToken(std::string_view* tok) {
    while (p_ < end_ && (IsBlank(*p_) || *p_ == '\n')) {
      if (*p_ == '\n') ++line_;
      ++p_;
    }
    if (p_ == end_) return false;
    const char* s = p_;
    while (p_ < end_ && !IsBlank(*p_) && *p_ != '\n') ++p_;
    *tok = std::string_view(s, p_ - s);
    return true;
  }

  const char* begin_;
  const char* p_;
  const char* end_;
  long line_;
  const std::string& path_;
};

// A value for a message: integers without decimals.
std::string NumStr(double v) {
  if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 1e15) {
    return std::to_string(static_cast<long long>(v));
  }
  std::string s;
  AppendNumber(s, v);
  return s;
}

std::uint8_t ColorChannel(PType t, double v) {
  if (IsFloat(t)) return UnitToByte(v);
  if (t == PType::kInt16 || t == PType::kUInt16) v /= 257.0;
  if (!(v > 0.0)) return 0;
  if (v >= 255.0) return 255;
  return static_cast<std::uint8_t>(std::lround(v));
}

struct Header {
  Encoding encoding = Encoding::kAscii;
  bool has_format = false;
  std::vector<Element> elements;
  std::string texture_file;
  std::size_t data_offset = 0;
  long data_line = 0;
};

Header ParseHeader(std::string_view data, const std::string& path) {
  Header h;
  LineReader lines(data.data(), data.data() + data.size());
  std::string_view line;
  if (!lines.Next(&line) || Tokens(line).Rest() != "ply") {
    Fail("not a PLY file (the first line must be 'ply')", AtLine(path, 1),
         "give a PLY file or use the right extension");
  }
  bool ended = false;
  while (lines.Next(&line)) {
    Tokens tok(line);
    std::string_view key;
    if (!tok.Next(&key)) continue;
    const long ln = lines.line();
    if (key == "end_header") {
      ended = true;
      break;
    } else if (key == "comment") {
      std::string_view word;
      if (tok.Next(&word) && (word == "TextureFile" || word == "texturefile")) {
        h.texture_file = std::string(tok.Rest());
      }
    } else if (key == "obj_info") {
      continue;
    } else if (key == "format") {
      std::string_view enc, version;
      if (!tok.Next(&enc) || !tok.Next(&version)) {
        Fail("PLY format line needs an encoding and a version", AtLine(path, ln));
      }
      if (enc == "ascii")
        h.encoding = Encoding::kAscii;
      else if (enc == "binary_little_endian")
        h.encoding = Encoding::kLittle;
      else if (enc == "binary_big_endian")
        h.encoding = Encoding::kBig;
      else
        Fail("unknown PLY encoding '" + std::string(enc) + "'", AtLine(path, ln));
      if (version != "1.0" && version != "1") {
        Fail("unsupported PLY version '" + std::string(version) + "'", AtLine(path, ln));
      }
      h.has_format = true;
    } else if (key == "element") {
      std::string_view name, count;
      Element e;
      if (!tok.Next(&name) || !tok.Next(&count) || !ParseInt(count, &e.count) || e.count < 0) {
        Fail("PLY element line needs a name and a non-negative count", AtLine(path, ln));
      }
      e.name = std::string(name);
      e.line = ln;
      h.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (h.elements.empty()) Fail("PLY property before any element", AtLine(path, ln));
      Property p;
      std::string_view a, b, c;
      if (!tok.Next(&a)) Fail("PLY property line is empty", AtLine(path, ln));
      if (a == "list") {
        p.is_list = true;
        if (!tok.Next(&a) || !tok.Next(&b) || !tok.Next(&c)) {
          Fail("PLY list property needs a count type, an item type and a name", AtLine(path, ln));
        }
        if (!ParseType(a, &p.count_type) || !ParseType(b, &p.type)) {
          Fail("unknown PLY property type in '" + std::string(line) + "'", AtLine(path, ln));
        }
        if (IsFloat(p.count_type)) {
          Fail("PLY list count type must be an integer type", AtLine(path, ln));
        }
        p.name = std::string(c);
      } else {
        if (!tok.Next(&b)) Fail("PLY property needs a type and a name", AtLine(path, ln));
        if (!ParseType(a, &p.type)) {
          Fail("unknown PLY property type '" + std::string(a) + "'", AtLine(path, ln));
        }
        p.name = std::string(b);
      }
      h.elements.back().props.push_back(std::move(p));
    } else {
      Fail("unknown PLY header line '" + std::string(line.substr(0, 60)) + "'", AtLine(path, ln));
    }
  }
  if (!ended) {
    Fail("PLY header has no end_header line (truncated or not a PLY file)",
         AtLine(path, lines.line()));
  }
  if (!h.has_format) Fail("PLY header has no format line", AtLine(path, lines.line()));
  h.data_offset = lines.offset();
  h.data_line = lines.line() + 1;
  return h;
}

void AssignRoles(Element& e) {
  if (e.name == "vertex") {
    for (Property& p : e.props) {
      if (p.is_list) continue;
      const std::string& n = p.name;
      if (n == "x")
        p.role = kX;
      else if (n == "y")
        p.role = kY;
      else if (n == "z")
        p.role = kZ;
      else if (n == "nx")
        p.role = kNX;
      else if (n == "ny")
        p.role = kNY;
      else if (n == "nz")
        p.role = kNZ;
      else if (n == "red" || n == "r" || n == "diffuse_red")
        p.role = kRed;
      else if (n == "green" || n == "g" || n == "diffuse_green")
        p.role = kGreen;
      else if (n == "blue" || n == "b" || n == "diffuse_blue")
        p.role = kBlue;
      else if (n == "u" || n == "s" || n == "texture_u" || n == "texture_s")
        p.role = kU;
      else if (n == "v" || n == "t" || n == "texture_v" || n == "texture_t")
        p.role = kV;
    }
  } else if (e.name == "face") {
    for (Property& p : e.props) {
      if (!p.is_list) continue;
      if (p.name == "vertex_indices" || p.name == "vertex_index") {
        p.role = kIndices;  // float index types are accepted when the values are integers
      } else if (p.name == "texcoord" || p.name == "texcoords") {
        p.role = kTexcoord;
      }
    }
  }
}

// Triangles written straight into the mesh's F (no copy), grown when n-gons appear.
class TriangleBuffer {
 public:
  explicit TriangleBuffer(RowMatrixX3i* f) : f_(f) { f_->resize(0, 3); }
  long long size() const { return n_; }
  void Reserve(long long rows) {
    if (rows > f_->rows()) f_->conservativeResize(rows, 3);
  }
  void Push(int a, int b, int c) {
    if (n_ == f_->rows()) f_->conservativeResize(std::max<long long>(16, 2 * n_), 3);
    int* row = f_->data() + 3 * n_;
    row[0] = a;
    row[1] = b;
    row[2] = c;
    ++n_;
  }
  void Finish() {
    if (n_ != f_->rows()) f_->conservativeResize(n_, 3);
  }

 private:
  RowMatrixX3i* f_;
  long long n_ = 0;
};

// Parses the body's elements into a mesh, one element at a time: the vertices, the faces (and
// their texcoord lists), anything else skipped; Finish() checks what only the whole file shows.
template <typename Source>
class BodyParser {
 public:
  BodyParser(Source& src, const std::string& path, Mesh& mesh)
      : src_(src), path_(path), mesh_(mesh), tris_(&mesh.F) {}

  void Parse(Element& e) {
    if (!CheckCount(e)) return;
    if (e.name == "vertex" && !have_vertex_) {
      ParseVertices(e);
    } else if (e.name == "face") {
      ParseFaces(e);
    } else {
      SkipElement(e);  // any other element, or a second vertex element
    }
  }

  void Finish();

 private:
  // Rejects counts the remaining data cannot hold before allocating anything; false for an
  // element without data.
  bool CheckCount(const Element& e) {
    std::size_t min_bytes = 0;
    for (const Property& p : e.props) {
      min_bytes += p.is_list ? Source::MinBytes(p.count_type) : Source::MinBytes(p.type);
    }
    if (min_bytes == 0 || e.count == 0) {
      if (e.name == "vertex") {
        have_vertex_ = true;
        num_vertices_ = 0;
      }
      return false;
    }
    if (static_cast<unsigned long long>(e.count) > src_.Remaining() / min_bytes) {
      Fail("PLY element '" + e.name + "' declares " + std::to_string(e.count) +
               " entries but only " + std::to_string(src_.Remaining()) + " bytes of data remain",
           AtLine(path_, e.line),
           "the file is truncated or its header is wrong; " + std::string(kFixFile));
    }
    return true;
  }

  [[noreturn]] void Truncated(const Element& e, long long i) {
    Fail("file ends inside PLY element '" + e.name + "' (entry " + std::to_string(i) + " of " +
             std::to_string(e.count) + ")",
         src_.Here(), "the file is truncated; " + std::string(kFixFile));
  }

  long long ReadListCount(const Element& e, const Property& p, long long i) {
    double c;
    if (!src_.Read(p.count_type, &c)) Truncated(e, i);
    if (!(c >= 0 && c <= static_cast<double>(src_.Remaining() / Source::MinBytes(p.type))) ||
        static_cast<double>(static_cast<long long>(c)) != c) {
      Fail("PLY list '" + p.name + "' of " + e.name + " " + std::to_string(i) +
               " has an impossible length " + NumStr(c),
           src_.Last());
    }
    return static_cast<long long>(c);
  }

  // Keeps the per-triangle UV bookkeeping as long as the triangle list.
  void PadUv() {
    tri_uv_start_.resize(tris_.size(), -1);
    tri_corner_.resize(tris_.size(), {0, 1, 2});
  }

  void ParseVertices(const Element& e);
  void ParseFaces(const Element& e);
  // Reads one face's vertex list (and texcoords into tc_); returns whether it had texcoords.
  bool ReadFace(const Element& e, long long i, double index_limit);
  void SkipElement(const Element& e);

  Source& src_;
  const std::string& path_;
  Mesh& mesh_;
  long long num_vertices_ = -1;  // known once the vertex element is read
  bool have_vertex_ = false;
  TriangleBuffer tris_;
  std::vector<int> tri_uv_start_;  // per triangle: first UV of its face or -1 (corner order below)
  std::vector<std::array<int, 3>> tri_corner_;  // per triangle: corner numbers within its face
  std::vector<double> uvs_;                     // 2 per face corner with texcoords
  bool any_face_uv_ = false;
  bool vertex_uv_ = false;
  std::vector<int> poly_;
  std::vector<double> tc_;
};

template <typename Source>
void BodyParser<Source>::ParseVertices(const Element& e) {
  Mesh& mesh = mesh_;
  have_vertex_ = true;
  bool has[kV + 1] = {};
  for (const Property& p : e.props) has[p.role] = true;
  if (!has[kX] || !has[kY] || !has[kZ]) {
    Fail("PLY vertex element has no x, y and z properties", AtLine(path_, e.line));
  }
  const bool normals = has[kNX] && has[kNY] && has[kNZ];
  const bool colors = has[kRed] && has[kGreen] && has[kBlue];
  vertex_uv_ = has[kU] && has[kV];
  const bool vertex_uv = vertex_uv_;
  mesh.V.resize(e.count, 3);
  if (normals) mesh.N.resize(e.count, 3);
  if (colors) mesh.C.resize(e.count, 3);
  if (vertex_uv) mesh.UV.resize(e.count, 2);
  for (long long i = 0; i < e.count; ++i) {
    double xyz[3] = {0, 0, 0};
    for (const Property& p : e.props) {
      if (p.is_list) {
        const long long n = ReadListCount(e, p, i);
        if (!src_.Skip(p.type, n)) Truncated(e, i);
        continue;
      }
      double v;
      if (!src_.Read(p.type, &v)) Truncated(e, i);
      switch (p.role) {
        case kX:
          xyz[0] = v;
          break;
        case kY:
          xyz[1] = v;
          break;
        case kZ:
          xyz[2] = v;
          break;
        case kNX:
          if (normals) mesh.N(i, 0) = v;
          break;
        case kNY:
          if (normals) mesh.N(i, 1) = v;
          break;
        case kNZ:
          if (normals) mesh.N(i, 2) = v;
          break;
        case kRed:
          if (colors) mesh.C(i, 0) = ColorChannel(p.type, v);
          break;
        case kGreen:
          if (colors) mesh.C(i, 1) = ColorChannel(p.type, v);
          break;
        case kBlue:
          if (colors) mesh.C(i, 2) = ColorChannel(p.type, v);
          break;
        case kU:
          if (vertex_uv) mesh.UV(i, 0) = v;
          break;
        case kV:
          if (vertex_uv) mesh.UV(i, 1) = v;
          break;
        default:
          break;
      }
    }
    if (!std::isfinite(xyz[0]) || !std::isfinite(xyz[1]) || !std::isfinite(xyz[2])) {
      Fail("vertex " + std::to_string(i) + " has a non-finite coordinate (NaN or Inf)",
           src_.Last());
    }
    mesh.V(i, 0) = xyz[0];
    mesh.V(i, 1) = xyz[1];
    mesh.V(i, 2) = xyz[2];
  }
  num_vertices_ = e.count;
}

template <typename Source>
bool BodyParser<Source>::ReadFace(const Element& e, long long i, double index_limit) {
  poly_.clear();
  tc_.clear();
  bool face_has_tc = false;
  for (const Property& p : e.props) {
    if (!p.is_list) {
      double v;
      if (!src_.Read(p.type, &v)) Truncated(e, i);
      continue;
    }
    const long long n = ReadListCount(e, p, i);
    if (p.role == kIndices) {
      if (n < 3) {
        Fail("face " + std::to_string(i) + " has " + std::to_string(n) +
                 " vertices, a face needs at least 3",
             src_.Last());
      }
      for (long long k = 0; k < n; ++k) {
        double v;
        if (!src_.Read(p.type, &v)) Truncated(e, i);
        // (No std::floor: it is a library call on baseline x86-64.)
        if (!(v >= 0 && v < index_limit) || static_cast<double>(static_cast<long long>(v)) != v) {
          Fail("face " + std::to_string(i) + " refers to vertex " + NumStr(v) +
                   (num_vertices_ >= 0
                        ? ", out of range [0, " + std::to_string(num_vertices_ - 1) + "]"
                        : std::string(", not a valid index")),
               src_.Last());
        }
        poly_.push_back(static_cast<int>(v));
      }
    } else if (p.role == kTexcoord) {
      face_has_tc = n > 0;
      for (long long k = 0; k < n; ++k) {
        double v;
        if (!src_.Read(p.type, &v)) Truncated(e, i);
        tc_.push_back(v);
      }
    } else {
      if (!src_.Skip(p.type, n)) Truncated(e, i);
    }
  }
  return face_has_tc;
}

template <typename Source>
void BodyParser<Source>::ParseFaces(const Element& e) {
  bool has_indices = false, has_texcoord = false;
  for (const Property& p : e.props) {
    has_indices |= p.role == kIndices;
    has_texcoord |= p.role == kTexcoord;
  }
  // The count was checked against the data size above, so this is bounded by the file.
  tris_.Reserve(tris_.size() + e.count);
  if (has_texcoord) PadUv();
  const double index_limit = num_vertices_ >= 0 ? static_cast<double>(num_vertices_) : 2147483647.0;
  const bool track_uv = has_texcoord || !tri_uv_start_.empty();
  if (!has_indices) {
    Fail("PLY face element has no vertex_indices list", AtLine(path_, e.line));
  }
  for (long long i = 0; i < e.count; ++i) {
    const bool face_has_tc = ReadFace(e, i, index_limit);
    int uv_start = -1;
    if (face_has_tc) {
      if (tc_.size() != 2 * poly_.size()) {
        Fail("face " + std::to_string(i) + " has " + std::to_string(tc_.size()) +
                 " texcoord values, expected 2 per corner (" + std::to_string(2 * poly_.size()) + ")",
             src_.Here());
      }
      for (double v : tc_) {
        if (!std::isfinite(v)) {
          Fail("face " + std::to_string(i) + " has a non-finite texcoord", src_.Here());
        }
      }
      uv_start = static_cast<int>(uvs_.size() / 2);
      uvs_.insert(uvs_.end(), tc_.begin(), tc_.end());
      any_face_uv_ = true;
    }
    for (std::size_t k = 1; k + 1 < poly_.size(); ++k) {
      tris_.Push(poly_[0], poly_[k], poly_[k + 1]);
      if (track_uv) {
        tri_uv_start_.push_back(uv_start);
        tri_corner_.push_back({0, static_cast<int>(k), static_cast<int>(k + 1)});
      }
    }
  }
}

template <typename Source>
void BodyParser<Source>::SkipElement(const Element& e) {
  bool all_scalar = true;
  std::size_t fixed = 0;
  for (const Property& p : e.props) {
    all_scalar &= !p.is_list;
    fixed += SizeOf(p.type);
  }
  if (all_scalar && std::is_same_v<Source, BinarySource>) {
    // count * fixed <= remaining was checked above.
    if (!src_.Skip(PType::kUInt8, e.count * static_cast<long long>(fixed))) Truncated(e, 0);
    return;
  }
  for (long long i = 0; i < e.count; ++i) {
    for (const Property& p : e.props) {
      long long n = 1;
      PType t = p.type;
      if (p.is_list) n = ReadListCount(e, p, i);
      if (!src_.Skip(t, n)) Truncated(e, i);
    }
  }
}

template <typename Source>
void BodyParser<Source>::Finish() {
  Mesh& mesh = mesh_;
  const std::string& path = path_;
  Source& src = src_;
  const long long num_vertices = num_vertices_;
  if (!have_vertex_) Fail("PLY file has no 'vertex' element", AtLine(path, 1));
  if constexpr (std::is_same_v<Source, AsciiSource>) {
    const long line = src.TrailingLine();
    if (line > 0) {
      Fail("data continues after the last element declared in the header", AtLine(path, line),
           "the element counts in the header are wrong; " + std::string(kFixFile));
    }
  } else {
    const std::size_t at = src.TrailingData();
    if (at != std::string::npos) {
      Fail("data continues after the last element declared in the header", AtByte(path, at),
           "the element counts in the header are wrong; " + std::string(kFixFile));
    }
  }
  tris_.Finish();
  const long long nt = mesh.F.rows();
  // Faces read before the vertex element: check their indices now.
  for (long long t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      if (mesh.F(t, k) >= num_vertices) {
        Fail("a face refers to vertex " + std::to_string(mesh.F(t, k)) + " but the file has " +
                 std::to_string(num_vertices) + " vertices",
             path);
      }
    }
  }
  if (any_face_uv_) {
    PadUv();
    // Corner UVs from the per-face texcoord lists; faces without get one shared (0, 0).
    long long num_uv = static_cast<long long>(uvs_.size() / 2);
    bool need_dummy = false;
    for (int s : tri_uv_start_) need_dummy |= s < 0;
    mesh.UV.resize(num_uv + (need_dummy ? 1 : 0), 2);
    for (long long i = 0; i < num_uv; ++i) {
      mesh.UV(i, 0) = uvs_[2 * i];
      mesh.UV(i, 1) = uvs_[2 * i + 1];
    }
    if (need_dummy) mesh.UV.row(num_uv).setZero();
    mesh.FUV.resize(nt, 3);
    for (long long t = 0; t < nt; ++t) {
      for (int k = 0; k < 3; ++k) {
        mesh.FUV(t, k) =
            tri_uv_start_[t] < 0 ? static_cast<int>(num_uv) : tri_uv_start_[t] + tri_corner_[t][k];
      }
    }
  } else if (vertex_uv_) {
    mesh.FUV = mesh.F;
  }
}

// Parses every element of the body into `mesh`.
template <typename Source>
void ParseBody(Source& src, std::vector<Element>& elements, const std::string& path, Mesh& mesh) {
  BodyParser<Source> parser(src, path, mesh);
  for (Element& e : elements) parser.Parse(e);
  parser.Finish();
}

void PutLE(std::string& out, const void* p, std::size_t n) {
  const char* c = static_cast<const char*>(p);
  if (kHostLittle) {
    out.append(c, n);
  } else {
    for (std::size_t i = 0; i < n; ++i) out.push_back(c[n - 1 - i]);
  }
}
void PutF(std::string& out, double v) {
  const float f = static_cast<float>(v);
  PutLE(out, &f, 4);
}

}  // namespace

Mesh ReadPly(std::string_view data, const std::string& path, const ReadMeshOptions& options) {
  Header h = ParseHeader(data, path);
  for (Element& e : h.elements) AssignRoles(e);
  Mesh mesh;
  if (h.encoding == Encoding::kAscii) {
    AsciiSource src(data, h.data_offset, h.data_line, path);
    ParseBody(src, h.elements, path, mesh);
  } else {
    const bool swap = (h.encoding == Encoding::kLittle) != kHostLittle;
    BinarySource src(data, h.data_offset, swap, path);
    ParseBody(src, h.elements, path, mesh);
  }
  if (options.load_texture && !h.texture_file.empty() && mesh.has_uvs()) {
    const std::string tex = FileNamedIn(DirName(path), h.texture_file);
    // A missing texture is not an error (the vertex colours remain); do not ask OpenCV.
    std::error_code ec;
    cv::Mat image;
    if (std::filesystem::is_regular_file(tex, ec)) image = cv::imread(tex, cv::IMREAD_COLOR);
    if (!image.empty()) {
      mesh.texture = image;
      mesh.texture_path = tex;
    }
  }
  return mesh;
}

void WritePly(const std::string& path, const Mesh& mesh, const WriteMeshOptions& options) {
  const bool normals = options.normals && mesh.has_normals();
  const bool colors = options.colors && mesh.has_colors();
  const bool uvs = mesh.has_uvs();
  std::string texture_name;
  if (mesh.has_texture()) {
    texture_name = StemName(path) + ".png";
    WriteImageAtomically((std::filesystem::path(DirName(path)) / texture_name).string(),
                         mesh.texture);
  }
  const long long nv = mesh.V.rows(), nf = mesh.F.rows();
  std::string out;
  out.reserve(256 + static_cast<std::size_t>(nv) * (options.binary ? 27 : 60) +
              static_cast<std::size_t>(nf) * (options.binary ? 13 + (uvs ? 25 : 0) : 40));
  out += "ply\nformat ";
  out += options.binary ? "binary_little_endian 1.0\n" : "ascii 1.0\n";
  out += "comment written by facerig " FACERIG_VERSION "\n";
  if (!texture_name.empty()) out += "comment TextureFile " + texture_name + "\n";
  out += "element vertex " + std::to_string(nv) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  if (normals) out += "property float nx\nproperty float ny\nproperty float nz\n";
  if (colors) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out += "element face " + std::to_string(nf) + "\n";
  out += "property list uchar int vertex_indices\n";
  if (uvs) out += "property list uchar float texcoord\n";
  out += "end_header\n";
  if (options.binary) {
    for (long long i = 0; i < nv; ++i) {
      for (int k = 0; k < 3; ++k) PutF(out, mesh.V(i, k));
      if (normals) {
        for (int k = 0; k < 3; ++k) PutF(out, mesh.N(i, k));
      }
      if (colors) {
        for (int k = 0; k < 3; ++k) out.push_back(static_cast<char>(mesh.C(i, k)));
      }
    }
    for (long long f = 0; f < nf; ++f) {
      out.push_back(3);
      for (int k = 0; k < 3; ++k) {
        const std::int32_t idx = mesh.F(f, k);
        PutLE(out, &idx, 4);
      }
      if (uvs) {
        out.push_back(6);
        for (int k = 0; k < 3; ++k) {
          PutF(out, mesh.UV(mesh.FUV(f, k), 0));
          PutF(out, mesh.UV(mesh.FUV(f, k), 1));
        }
      }
    }
  } else {
    for (long long i = 0; i < nv; ++i) {
      for (int k = 0; k < 3; ++k) {
        if (k) out.push_back(' ');
        AppendNumber(out, static_cast<float>(mesh.V(i, k)));
      }
      if (normals) {
        for (int k = 0; k < 3; ++k) {
          out.push_back(' ');
          AppendNumber(out, static_cast<float>(mesh.N(i, k)));
        }
      }
      if (colors) {
        for (int k = 0; k < 3; ++k) {
          out.push_back(' ');
          AppendNumber(out, static_cast<long long>(mesh.C(i, k)));
        }
      }
      out.push_back('\n');
    }
    for (long long f = 0; f < nf; ++f) {
      out += "3";
      for (int k = 0; k < 3; ++k) {
        out.push_back(' ');
        AppendNumber(out, static_cast<long long>(mesh.F(f, k)));
      }
      if (uvs) {
        out += " 6";
        for (int k = 0; k < 3; ++k) {
          for (int c = 0; c < 2; ++c) {
            out.push_back(' ');
            AppendNumber(out, static_cast<float>(mesh.UV(mesh.FUV(f, k), c)));
          }
        }
      }
      out.push_back('\n');
    }
  }
  WriteTextFileAtomically(path, out);
}

}  // namespace io_detail
}  // namespace facerig
