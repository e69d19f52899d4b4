#pragma once
// Helpers of the DDS tests: loopback participants on a test domain, topic prefixes unique
// per test (several test binaries may run at once on this host).

#include <unistd.h>

#include <atomic>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/topics.hpp>
#include <chrono>
#include <functional>
#include <string>
#include <thread>
#include <tuple>
#include <utility>

namespace cdhd::test {

inline constexpr std::uint32_t kTestDomain = 77;

inline common::ParticipantOptions loopback_options(const std::string& name, bool udp_only = false) {
  common::ParticipantOptions o;
  o.profile = udp_only ? "cdhd.participant.loopback.udp" : "cdhd.participant.loopback";
  o.domain_id = kTestDomain;
  o.name = name;
  return o;
}

/// "t<pid>_<n>": a device prefix no other test (or test process) uses.
inline std::string unique_prefix() {
  static std::atomic<int> counter{0};
  std::string prefix = "t";  // appended piecewise: GCC 12 warns (-Wrestrict) on "t" + ...
  prefix += std::to_string(::getpid());
  prefix += '_';
  prefix += std::to_string(counter.fetch_add(1));
  return prefix;
}

/// The two ends of one topic: a writer and a reader in two participants on loopback.
template <typename Wire>
struct Link {
  explicit Link(const common::topics::TopicSpec& spec, common::WriterOptions wopt = {},
                common::ReaderOptions<Wire> ropt = {}, bool udp_only = false)
      : name(common::topics::topic_name(unique_prefix(), spec)),
        a(loopback_options(name + "-writer", udp_only)),
        b(loopback_options(name + "-reader", udp_only)),
        writer(a, name, spec.writer_profile, std::move(wopt)),
        reader(b, name, spec.reader_profile, std::move(ropt)) {}
  /// Waits (up to 5 s) for discovery on both ends.
  [[nodiscard]] bool matched() {
    return writer.wait_for_matched(1, std::chrono::seconds(5)) &&
           reader.wait_for_matched(1, std::chrono::seconds(5));
  }
  std::string name;
  common::Participant a, b;
  common::Writer<Wire> writer;
  common::Reader<Wire> reader;
};

/// Polls `done` every millisecond until it holds or `timeout` passes.
inline bool eventually(const std::function<bool()>& done,
                       std::chrono::milliseconds timeout = std::chrono::seconds(3)) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

}  // namespace cdhd::test
