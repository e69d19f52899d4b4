// Every member of every topic type, walked generically from its field list (msg_fields.hpp):
// filled with a distinct non-default value, then plain -> wire -> plain (dds_types.cpp) and
// plain -> JSON text -> plain (msg_json.hpp) must give the sample back. A member added to a
// list is covered without editing this file; a member a converter drops comes back at its
// default and fails the comparison (the first test proves that this comparison would see it).
#include <gtest/gtest.h>

#include <array>
#include <cdhd/common/dds_types.hpp>
#include <cdhd/common/errors.hpp>
#include <cdhd/common/msg_json.hpp>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

namespace cdhd::test {
namespace {

namespace msg = common::msg;
namespace msg_json = common::msg_json;
using common::WireTraits;

template <typename T>
concept Message = requires {
  msg::Fields<T>::kName;
};
template <typename T>
struct IsArray : std::false_type {};
template <typename T, std::size_t N>
struct IsArray<std::array<T, N>> : std::true_type {};
template <typename T>
constexpr bool is_message_array() {
  if constexpr (IsArray<T>::value) {
    return Message<typename T::value_type>;
  } else {
    return false;
  }
}

// The last named value of an enum: never a member's default in the lists (asserted below by
// the dropped-member test, which fails for a member left at its default).
template <typename E>
E last_enum_value() {
  using U = std::underlying_type_t<E>;
  const std::string_view fallback = msg::to_string(static_cast<E>(std::numeric_limits<U>::max()));
  U v = 0;
  while (msg::to_string(static_cast<E>(v + 1)) != fallback) ++v;
  return static_cast<E>(v);
}

// Fills every member: integers 1, 2, 3, ...; doubles 1.5, 2.5, ...; counted arrays full.
struct Filler {
  std::uint64_t next = 0;

  template <typename T>
  void fill(T& v) {
    if constexpr (Message<T>) {
      msg::Fields<T>::each(v, *this);
    } else if constexpr (std::is_same_v<T, msg::ReasonText>) {
      const std::string text = "reason " + std::to_string(++next);
      v = {};
      std::memcpy(v.data(), text.data(), text.size());
    } else if constexpr (IsArray<T>::value) {
      for (auto& x : v) fill(x);
    } else if constexpr (std::is_enum_v<T>) {
      v = last_enum_value<T>();
    } else if constexpr (std::is_same_v<T, bool>) {
      v = true;
    } else if constexpr (std::is_floating_point_v<T>) {
      v = static_cast<double>(++next) + 0.5;
    } else {
      v = static_cast<T>(++next);
    }
  }
  template <typename T, typename Unit>
  void field(std::string_view, Unit, T& v) {
    fill(v);
  }
  template <typename T, std::size_t N, typename Unit>
  void counted(std::string_view, Unit, std::array<T, N>& a, std::uint32_t& count) {
    fill(a);
    count = static_cast<std::uint32_t>(N);
  }
};

// The leaves (members not themselves messages) of a sample, each with its path and its
// place in the sample, so that a copy can have exactly one leaf set back to its default.
struct Leaf {
  std::string path;
  std::size_t offset = 0, size = 0;
};
struct LeafLister {
  const char* base;
  std::string prefix;
  std::vector<Leaf>* leaves;

  template <typename T>
  void add(const std::string& path, const T& v) {
    if constexpr (Message<T>) {
      msg::Fields<T>::each(v, LeafLister{base, path + ".", leaves});
    } else if constexpr (is_message_array<T>()) {
      for (std::size_t i = 0; i < v.size(); ++i) add(path + "[" + std::to_string(i) + "]", v[i]);
    } else {
      leaves->push_back(
          {path, static_cast<std::size_t>(reinterpret_cast<const char*>(&v) - base), sizeof(T)});
    }
  }
  template <typename T, typename Unit>
  void field(std::string_view name, Unit, const T& v) {
    add(prefix + std::string(name), v);
  }
  template <typename T, std::size_t N, typename Unit>
  void counted(std::string_view name, Unit, const std::array<T, N>& a, std::uint32_t) {
    add(prefix + std::string(name), a);
  }
};

template <typename T>
T filled() {
  T s{};
  Filler f;
  f.fill(s);
  return s;
}

template <typename T>
std::vector<Leaf> leaves_of(const T& s) {
  std::vector<Leaf> leaves;
  LeafLister{reinterpret_cast<const char*>(&s), std::string(msg::Fields<T>::kName) + ".", &leaves}
      .add(std::string(msg::Fields<T>::kName), s);
  return leaves;
}

template <typename Wire>
class MessageFields : public ::testing::Test {};
using TopicTypes =
    ::testing::Types<cdhd::PoseGrasp, cdhd::ForceCommand, cdhd::ContactSet, cdhd::RobotPose,
                     cdhd::RobotWrench, cdhd::DeviceStatus, cdhd::OperatingState,
                     cdhd::OperatingStateCommand, cdhd::NodeStatus>;
TYPED_TEST_SUITE(MessageFields, TopicTypes);

TYPED_TEST(MessageFields, EveryMemberDiffersFromItsDefaultWhenFilled) {
  using Plain = typename WireTraits<TypeParam>::Plain;
  const Plain sample = filled<Plain>();
  const Plain defaults{};
  const std::vector<Leaf> leaves = leaves_of(sample);
  ASSERT_GT(leaves.size(), 2u);
  for (const Leaf& leaf : leaves) {
    // The sample with this one member as a converter that forgot it would leave it.
    Plain dropped = sample;
    std::memcpy(reinterpret_cast<char*>(&dropped) + leaf.offset,
                reinterpret_cast<const char*>(&defaults) + leaf.offset, leaf.size);
    EXPECT_FALSE(dropped == sample) << leaf.path << " is filled with its default value";
  }
}

TYPED_TEST(MessageFields, PlainToWireAndBackKeepsEveryMember) {
  using Traits = WireTraits<TypeParam>;
  const typename Traits::Plain sample = filled<typename Traits::Plain>();
  TypeParam wire;
  Traits::to_wire(sample, wire);
  typename Traits::Plain back{};
  Traits::from_wire(wire, back);
  EXPECT_TRUE(back == sample) << msg_json::to_json(back).dump() << "\n  sent\n"
                              << msg_json::to_json(sample).dump();
}

TYPED_TEST(MessageFields, PlainToJsonTextAndBackKeepsEveryMember) {
  using Plain = typename WireTraits<TypeParam>::Plain;
  const Plain sample = filled<Plain>();
  const std::string text = msg_json::to_json(sample).dump();
  Plain back{};
  msg_json::from_json(msg_json::Json::parse(text), back);
  EXPECT_TRUE(back == sample) << "read back " << msg_json::to_json(back).dump() << "\n  from "
                              << text;
}

// Through the wire and JSON in one chain, as `cdhd topic echo` sees a sample.
TYPED_TEST(MessageFields, WireToJsonAndBackKeepsEveryMember) {
  using Traits = WireTraits<TypeParam>;
  using Plain = typename Traits::Plain;
  const Plain sample = filled<Plain>();
  TypeParam wire;
  Traits::to_wire(sample, wire);
  Plain received{};
  Traits::from_wire(wire, received);
  Plain back{};
  msg_json::from_json(msg_json::Json::parse(msg_json::to_json(received).dump()), back);
  TypeParam wire_again;
  Traits::to_wire(back, wire_again);
  EXPECT_TRUE(wire_again == wire);
}

TEST(MessageJson, KeysCarryTheUnitOfTheIdlComment) {
  // The unit column of the lists against the units written in idl/*.idl, for the members
  // whose unit is not in their name.
  const msg_json::Json pose = msg_json::to_json(msg::PoseGrasp{});
  for (const char* k : {"position_m", "orientation_wxyz", "linear_velocity_m_s",
                        "angular_velocity_rad_s", "grasp_rad", "grasp_rate_rad_s", "stamp_ns"}) {
    EXPECT_TRUE(pose.contains(k)) << k;
  }
  const msg_json::Json force = msg_json::to_json(msg::ForceCommand{});
  for (const char* k : {"force_n", "torque_nm", "grasp_moment_nm"}) {
    EXPECT_TRUE(force.contains(k)) << k;
  }
  const msg_json::Json status = msg_json::to_json(msg::DeviceStatus{});
  for (const char* k : {"cable_lengths_m", "tensions_n", "dpk_residual_m"}) {
    EXPECT_TRUE(status.contains(k)) << k;
  }
  EXPECT_TRUE(status["wrench"].contains("moment_nm"));
  EXPECT_TRUE(msg_json::to_json(msg::RobotWrench{}).contains("jaw_effort_nm"));
  EXPECT_TRUE(msg_json::to_json(msg::RobotPose{}).contains("jaw_rad"));
}

TEST(MessageJson, ReadingNamesTheBadKey) {
  msg_json::Json j = msg_json::to_json(filled<msg::DeviceStatus>());
  msg::DeviceStatus s;
  auto error_of = [&](const msg_json::Json& bad) -> std::string {
    try {
      msg_json::from_json(bad, s);
    } catch (const common::ConfigError& e) {
      return e.what();
    }
    return "no error";
  };
  msg_json::Json missing = j;
  missing["timing"].erase("cycles");
  EXPECT_EQ(error_of(missing), "DeviceStatus.timing.cycles: missing");
  msg_json::Json negative = j;
  negative["sources"][1]["lost"] = -1;
  EXPECT_EQ(error_of(negative), "DeviceStatus.sources[1].lost: not an unsigned integer of 64 bits");
  msg_json::Json narrow = j;
  narrow["device_id"] = std::uint64_t{1} << 32;
  EXPECT_EQ(error_of(narrow), "DeviceStatus.device_id: not an unsigned integer of 32 bits");
  msg_json::Json unknown = j;
  unknown["state"] = "ON";
  EXPECT_EQ(error_of(unknown), "DeviceStatus.state: not a name of the enum: \"ON\"");
  msg_json::Json too_many = j;
  too_many["sources"].push_back(too_many["sources"][0]);
  EXPECT_EQ(error_of(too_many), "DeviceStatus.sources: more than 8 entries");
  msg_json::Json short_array = j;
  short_array["tensions_n"].erase(0);
  EXPECT_EQ(error_of(short_array), "DeviceStatus.tensions_n: not an array of 18");
}

}  // namespace
}  // namespace cdhd::test
