#pragma once
// The one rule of the 1 kHz streams' QoS (docs/dds.md, "Light stream QoS"): spec, the topic's
// cdhd.stream profiles with the deadline as DDS QoS; light, the cdhd.stream.light profiles
// (no DDS deadline or liveliness) with the deadline counted by the reader layer
// (ReaderOptions::deadline = topics::kStreamDeadline). Every node, the master, the bench and
// the examples take their profiles from here. --stream-qos: common/dds_cli.hpp.

#include <chrono>
#include <string_view>

#include "cdhd/common/dds.hpp"
#include "cdhd/common/topics.hpp"

namespace cdhd::common {

/// The QoS of one 1 kHz stream (docs/dds.md, "Light stream QoS"): the specified profiles carry
/// the deadline as DDS QoS; the light ones carry none, and the reader counts the deadline
/// itself (ReaderOptions::deadline). The one place of that rule.
struct StreamQos {
  std::string_view writer_profile;
  std::string_view reader_profile;
  std::chrono::nanoseconds reader_deadline{0};  // 0: the profile's DDS deadline

  /// The reader options of this QoS (the light profiles' deadline set).
  template <typename Wire>
  [[nodiscard]] ReaderOptions<Wire> reader_options(ReaderOptions<Wire> o = {}) const {
    if (reader_deadline.count() > 0) o.deadline = reader_deadline;
    return o;
  }
};

/// The stream QoS of `topic`: light (the cdhd.stream.light profiles and the reader-layer
/// deadline topics::kStreamDeadline) or the topic's specified profiles.
[[nodiscard]] inline StreamQos stream_qos(bool light, const topics::TopicSpec& topic) {
  if (light) {
    return {topics::kLightStreamWriterProfile, topics::kLightStreamReaderProfile,
            topics::kStreamDeadline};
  }
  return {topic.writer_profile, topic.reader_profile, std::chrono::nanoseconds{0}};
}

}  // namespace cdhd::common
