#pragma once
// Shared helpers of the libFuzzer targets (tests/fuzz/fuzz_*.cpp; tests/tool/check_fuzz.sh).

#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "cdhd/common/dds.hpp"

namespace cdhd::fuzz {

/// A failed invariant: print it and abort (libFuzzer keeps the input as a crash).
[[noreturn]] inline void fail(const char* what) {
  std::fprintf(stderr, "fuzz invariant violated: %s\n", what);
  std::abort();
}

inline void require(bool ok, const char* what) {
  if (!ok) fail(what);
}

/// Arbitrary bytes as one received DDS sample: deserialised with the type the DDS layer
/// registers (common::CheckedPubSub over the generated PubSubType), exactly as Fast DDS
/// does for a DataReader (encapsulation header + CDR). False: rejected (truncated, an
/// unknown encapsulation, ...). An exception escaping here would terminate a real reader.
template <typename PubSub, typename Wire>
bool deserialize(const std::uint8_t* data, std::size_t size, Wire& out) {
  if (size > 1u << 20) return false;
  cdhd::common::CheckedPubSub<PubSub> type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(size));
  if (size > 0) std::memcpy(payload.data, data, size);
  payload.length = static_cast<std::uint32_t>(size);
  return type.deserialize(&payload, &out);
}

/// A sample serialised as Fast DDS sends it (for the seeds).
template <typename PubSub, typename Wire>
std::string serialize(Wire& sample) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&sample)());
  if (!type.serialize(&sample, &payload)) fail("cannot serialise a seed");
  return std::string(reinterpret_cast<const char*>(payload.data), payload.length);
}

}  // namespace cdhd::fuzz
