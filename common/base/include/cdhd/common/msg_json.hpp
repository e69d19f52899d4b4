#pragma once
// The plain messages (cdhd/common/messages.hpp) as JSON and back, generically from their field
// lists (msg_fields.hpp): one object per message, one key per IDL member, the key the
// member's name followed by its unit (SI: "position_m", "force_n", "torque_nm", "grasp_rad";
// names that already say their unit keep it: "stamp_ns", "round_trip_us", "rate_hz").
// The header's members sit in the message's object ("stamp_ns", "seq"); enums print as their
// names; a bounded sequence or counted array prints its valid entries only. What
// `cdhd topic echo` prints, one line per sample, and what the monitor's stream carries for
// each message (docs/dds.md, "JSON form"). Not real-time: JSON allocates. Header-only: the
// includer links nlohmann_json.

#include <algorithm>
#include <array>
#include <cdhd/common/errors.hpp>
#include <cdhd/common/messages.hpp>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

namespace cdhd::common::msg_json {

using Json = nlohmann::ordered_json;
namespace msg = cdhd::common::msg;

namespace detail {

template <typename T>
concept Message = requires {
  msg::Fields<T>::kName;
};

template <typename T>
struct IsArray : std::false_type {};
template <typename T, std::size_t N>
struct IsArray<std::array<T, N>> : std::true_type {};

inline std::string key(std::string_view name, std::string_view suffix) {
  std::string k(name);
  k += suffix;
  return k;
}

// A wrench7's parts: F (N), M (N*m), the grasp moment (N*m).
inline constexpr const char* kWrenchForce = "force_n";
inline constexpr const char* kWrenchMoment = "moment_nm";
inline constexpr const char* kWrenchGrasp = "grasp_moment_nm";

/// The name of an enum value (msg::to_string) back to the value: the enums count from 0 and
/// to_string answers one fallback name past the last value.
template <typename E>
bool enum_from_string(std::string_view name, E& out) {
  using U = std::underlying_type_t<E>;
  const std::string_view fallback = msg::to_string(static_cast<E>(std::numeric_limits<U>::max()));
  for (U v = 0; v < 256; ++v) {
    const std::string_view n = msg::to_string(static_cast<E>(v));
    if (n == fallback) break;
    if (n == name) {
      out = static_cast<E>(v);
      return true;
    }
  }
  return false;
}

template <typename T, typename Unit>
Json value(const T& v, Unit unit);

struct Writer {
  Json& j;
  template <typename T, typename Unit>
  void field(std::string_view name, Unit unit, const T& v) const {
    if constexpr (std::is_same_v<Unit, msg::unit::flat>) {
      msg::Fields<T>::each(v, Writer{j});
    } else {
      j[key(name, Unit::suffix)] = value(v, unit);
    }
  }
  template <typename T, std::size_t N, typename Unit>
  void counted(std::string_view name, Unit unit, const std::array<T, N>& a,
               std::uint32_t count) const {
    Json items = Json::array();
    for (std::size_t i = 0; i < std::min<std::size_t>(count, N); ++i) {
      items.push_back(value(a[i], unit));
    }
    j[key(name, Unit::suffix)] = std::move(items);
  }
};

template <typename T, typename Unit>
Json value(const T& v, Unit unit) {
  if constexpr (Message<T>) {
    Json j = Json::object();
    msg::Fields<T>::each(v, Writer{j});
    return j;
  } else if constexpr (std::is_enum_v<T>) {
    return std::string(msg::to_string(v));
  } else if constexpr (std::is_same_v<T, msg::ReasonText>) {
    return std::string(v.data(), ::strnlen(v.data(), v.size()));
  } else if constexpr (std::is_same_v<Unit, msg::unit::wrench>) {
    static_assert(std::is_same_v<T, msg::Wrench7>);
    return Json{{kWrenchForce, Json::array({v[0], v[1], v[2]})},
                {kWrenchMoment, Json::array({v[3], v[4], v[5]})},
                {kWrenchGrasp, v[6]}};
  } else if constexpr (IsArray<T>::value) {
    Json a = Json::array();
    for (const auto& x : v) a.push_back(value(x, unit));
    return a;
  } else {
    static_assert(std::is_arithmetic_v<T>);
    return v;  // a non-finite double prints as null
  }
}

[[noreturn]] inline void fail(const std::string& path, const std::string& why) {
  throw ConfigError(path, why);
}

inline const Json& at(const Json& j, const std::string& k, const std::string& path) {
  if (!j.is_object()) fail(path, "not an object");
  const auto it = j.find(k);
  if (it == j.end()) fail(path + k, "missing");
  return *it;
}

template <typename T, typename Unit>
void read(const Json& x, T& out, Unit unit, const std::string& path);

struct Reader {
  const Json& j;
  std::string path;  // "DeviceStatus.timing." ...
  template <typename T, typename Unit>
  void field(std::string_view name, Unit unit, T& v) const {
    if constexpr (std::is_same_v<Unit, msg::unit::flat>) {
      msg::Fields<T>::each(v, Reader{j, path});
    } else {
      const std::string k = key(name, Unit::suffix);
      read(at(j, k, path), v, unit, path + k);
    }
  }
  template <typename T, std::size_t N, typename Unit>
  void counted(std::string_view name, Unit unit, std::array<T, N>& a, std::uint32_t& count) const {
    const std::string k = key(name, Unit::suffix);
    const Json& items = at(j, k, path);
    if (!items.is_array()) fail(path + k, "not an array");
    if (items.size() > N) fail(path + k, "more than " + std::to_string(N) + " entries");
    count = static_cast<std::uint32_t>(items.size());
    for (std::size_t i = 0; i < N; ++i) {
      a[i] = T{};
      if (i < items.size()) read(items[i], a[i], unit, path + k + "[" + std::to_string(i) + "]");
    }
  }
};

template <typename T, typename Unit>
void read(const Json& x, T& out, Unit unit, const std::string& path) {
  if constexpr (Message<T>) {
    msg::Fields<T>::each(out, Reader{x, path + "."});
  } else if constexpr (std::is_enum_v<T>) {
    if (!x.is_string() || !enum_from_string(x.get<std::string>(), out)) {
      fail(path, "not a name of the enum: " + x.dump());
    }
  } else if constexpr (std::is_same_v<T, msg::ReasonText>) {
    if (!x.is_string()) fail(path, "not a string");
    const std::string s = x.get<std::string>();
    if (s.size() > msg::kReasonLength) fail(path, "longer than the IDL bound");
    out = {};
    std::memcpy(out.data(), s.data(), s.size());
  } else if constexpr (std::is_same_v<Unit, msg::unit::wrench>) {
    msg::Vec3 f{}, m{};
    read(at(x, kWrenchForce, path + "."), f, msg::unit::n{}, path + "." + kWrenchForce);
    read(at(x, kWrenchMoment, path + "."), m, msg::unit::nm{}, path + "." + kWrenchMoment);
    read(at(x, kWrenchGrasp, path + "."), out[6], msg::unit::nm{}, path + "." + kWrenchGrasp);
    std::copy(f.begin(), f.end(), out.begin());
    std::copy(m.begin(), m.end(), out.begin() + 3);
  } else if constexpr (IsArray<T>::value) {
    if (!x.is_array() || x.size() != out.size()) {
      fail(path, "not an array of " + std::to_string(out.size()));
    }
    for (std::size_t i = 0; i < out.size(); ++i) {
      read(x[i], out[i], unit, path + "[" + std::to_string(i) + "]");
    }
  } else if constexpr (std::is_same_v<T, bool>) {
    if (!x.is_boolean()) fail(path, "not true or false");
    out = x.get<bool>();
  } else if constexpr (std::is_floating_point_v<T>) {
    if (x.is_null()) {
      out = std::numeric_limits<T>::quiet_NaN();  // how a non-finite value prints
    } else if (x.is_number()) {
      out = x.get<T>();
    } else {
      fail(path, "not a number");
    }
  } else {
    static_assert(std::is_unsigned_v<T>);
    if (!x.is_number_unsigned() || x.get<std::uint64_t>() > std::numeric_limits<T>::max()) {
      fail(path, "not an unsigned integer of " + std::to_string(8 * sizeof(T)) + " bits");
    }
    out = static_cast<T>(x.get<std::uint64_t>());
  }
}

}  // namespace detail

/// Names of the NodeStatus::flags bits set in `flags` ("following", "clutched", ...), in bit
/// order; a bit without a name as "bit<N>".
inline Json node_flag_names(std::uint32_t flags) {
  static constexpr std::pair<std::uint32_t, const char*> kNames[] = {
      {msg::kNodeFollowing, "following"}, {msg::kNodeClutched, "clutched"},
      {msg::kNodeAligning, "aligning"},   {msg::kNodeInContact, "in_contact"},
      {msg::kNodeGrasping, "grasping"},   {msg::kNodeMasterLost, "master_lost"},
      {msg::kNodePeerLost, "peer_lost"},
  };
  Json names = Json::array();
  for (std::uint32_t bit = 0; bit < 32; ++bit) {
    const std::uint32_t mask = std::uint32_t{1} << bit;
    if ((flags & mask) == 0) continue;
    const char* name = nullptr;
    for (const auto& [b, n] : kNames) {
      if (b == mask) name = n;
    }
    names.push_back(name != nullptr ? std::string(name) : "bit" + std::to_string(bit));
  }
  return names;
}

/// A message as one JSON object.
template <detail::Message T>
Json to_json(const T& m) {
  return detail::value(m, msg::unit::none{});
}

/// NodeStatus also names its flags: `flags` the raw bits, `flag_names` the same bits by name.
inline Json to_json(const msg::NodeStatus& s) {
  Json j = detail::value(s, msg::unit::none{});
  j["flag_names"] = node_flag_names(s.flags);
  return j;
}

/// A message from its JSON object (to_json's form; keys it does not know are ignored).
/// Throws ConfigError naming the key (its path) and the reason for a missing key, a value of
/// the wrong type or out of the member's range, an unknown enum name or too many entries.
template <detail::Message T>
void from_json(const Json& j, T& out) {
  detail::read(j, out, msg::unit::none{}, std::string(msg::Fields<T>::kName));
}

}  // namespace cdhd::common::msg_json
