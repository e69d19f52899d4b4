// Malformed samples from the wire: the generated PubSubTypes throw fastcdr's
// BadParamException on an unknown encapsulation kind (they catch only NotEnoughMemory), which
// would std::terminate a process from inside DataReader::take on a DDS thread. The layer
// registers CheckedPubSub, whose deserialize rejects such bytes instead (found by tests/fuzz).
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "cdhd/common/dds.hpp"

namespace cdhd::common {
namespace {

template <typename PubSub, typename Wire>
std::vector<unsigned char> serialized(Wire& sample) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&sample)());
  EXPECT_TRUE(type.serialize(&sample, &payload));
  return {payload.data, payload.data + payload.length};
}

template <typename PubSub, typename Wire>
bool deserialize(PubSub& type, const std::vector<unsigned char>& bytes, Wire& out) {
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(bytes.size()));
  std::memcpy(payload.data, bytes.data(), bytes.size());
  payload.length = static_cast<std::uint32_t>(bytes.size());
  return type.deserialize(&payload, &out);
}

template <typename Wire>
void check_malformed_rejected() {
  using PubSub = typename WireTraits<Wire>::PubSub;
  Wire sample;
  std::vector<unsigned char> bytes = serialized<PubSub>(sample);
  ASSERT_GE(bytes.size(), 4u);
  CheckedPubSub<PubSub> checked;
  Wire out;
  EXPECT_TRUE(deserialize(checked, bytes, out)) << "a valid sample still deserialises";
  bytes[1] = 0x29;  // encapsulation kind 0x0029: not a CDR kind
  PubSub raw;
  EXPECT_ANY_THROW((void)deserialize(raw, bytes, out)) << "the generated code throws";
  EXPECT_FALSE(deserialize(checked, bytes, out)) << "the layer's type rejects instead";
  bytes.resize(2);  // truncated inside the encapsulation header
  EXPECT_FALSE(deserialize(checked, bytes, out));
}

TEST(DdsMalformedSample, UnknownEncapsulationIsRejectedNotThrown) {
  check_malformed_rejected<::cdhd::PoseGrasp>();
  check_malformed_rejected<::cdhd::ForceCommand>();
  check_malformed_rejected<::cdhd::OperatingStateCommand>();
  check_malformed_rejected<::cdhd::DeviceStatus>();
}

}  // namespace
}  // namespace cdhd::common
