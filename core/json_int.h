// Integers read from facerig's JSON documents (landmarks, features, segments, rig headers,
// motion), checked.
//
// nlohmann's get<int>() static_casts whatever number it finds: 1e88 is undefined behaviour
// (a fuzzer found it in a features file) and 4294967301 silently wraps to 5, which would then
// be used as a vertex index. These accept only numbers with an integer value (3 or 3.0) that
// fit in an int, and otherwise throw nlohmann::json::type_error (id 302, what nlohmann throws
// for a value of the wrong type), which every reader already turns into its one-line
// InvalidInput naming the file.
#pragma once

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace facerig {

namespace json_int_detail {
// Whether `v` is a number with an integer value in [lo, hi]; the value in `out`.
inline bool Get(const nlohmann::json& v, long long lo, long long hi, long long* out) {
  if (v.is_number_unsigned()) {
    const unsigned long long x = v.get<unsigned long long>();
    if (hi < 0 || x > static_cast<unsigned long long>(hi)) return false;
    *out = static_cast<long long>(x);
  } else if (v.is_number_integer()) {
    *out = v.get<long long>();
  } else if (v.is_number_float()) {
    const double x = v.get<double>();
    // Compared as doubles: lo and hi are within +-2^62, so the casts are exact enough and a
    // value that passes converts without overflow.
    if (!std::isfinite(x) || x != std::floor(x) || x < static_cast<double>(lo) ||
        x > static_cast<double>(hi))
      return false;
    *out = static_cast<long long>(x);
  } else {
    return false;
  }
  return *out >= lo && *out <= hi;
}

[[noreturn]] inline void Fail(const nlohmann::json& v, long long lo, long long hi) {
  throw nlohmann::json::type_error::create(
      302, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
               "], got " + v.dump(),
      &v);
}
}  // namespace json_int_detail

/// The int held by `v`; throws nlohmann::json::type_error when `v` is not a number with an
/// integer value within int's range.
inline int JsonInt(const nlohmann::json& v) {
  constexpr long long kLo = std::numeric_limits<int>::min(), kHi = std::numeric_limits<int>::max();
  long long x = 0;
  if (!json_int_detail::Get(v, kLo, kHi, &x)) json_int_detail::Fail(v, kLo, kHi);
  return static_cast<int>(x);
}

/// A 64-bit count, size or offset held by `v`, within [0, 2^53] (a JSON number's exact
/// range); throws nlohmann::json::type_error otherwise.
inline long long JsonSize(const nlohmann::json& v) {
  constexpr long long kHi = 1LL << 53;
  long long x = 0;
  if (!json_int_detail::Get(v, 0, kHi, &x)) json_int_detail::Fail(v, 0, kHi);
  return x;
}

/// An array of such ints; throws nlohmann::json::type_error when `v` is not an array or an
/// element is not such an int.
inline std::vector<int> JsonIntVector(const nlohmann::json& v) {
  if (!v.is_array())
    throw nlohmann::json::type_error::create(302, "expected an array of integers, got " +
                                                      std::string(v.type_name()),
                                             &v);
  std::vector<int> out;
  out.reserve(v.size());
  for (const nlohmann::json& e : v) out.push_back(JsonInt(e));
  return out;
}

/// Like nlohmann's obj.value(key, fallback) for an int: `fallback` when `obj` has no `key`,
/// else the checked int.
inline int JsonIntValue(const nlohmann::json& obj, const char* key, int fallback) {
  const auto it = obj.find(key);
  return it == obj.end() ? fallback : JsonInt(*it);
}

}  // namespace facerig
