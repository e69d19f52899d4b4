// `cdhd-topic`: topic tools and the state console for a running stack (docs/tools.md).
//   cdhd-topic topic list | echo TOPIC | hz TOPIC | info TOPIC
//   cdhd-topic state enable|disable|pause|resume|home|clear-fault --device NAME
// `cdhd topic ...` and `cdhd state ...` run this binary (the model tool itself links no DDS).
//
// Discovery uses the built-in topics: a participant of its own with a listener collects every
// participant, writer and reader of the domain with its topic, type name and QoS. Samples are
// read through the project's typed readers (common/dds) with a reader profile that matches
// either stream QoS set (spec and light), and printed as JSON lines with units.
#include <fastdds/rtps/builtin/data/ParticipantProxyData.h>
#include <fastdds/rtps/builtin/data/ReaderProxyData.h>
#include <fastdds/rtps/builtin/data/WriterProxyData.h>
#include <fastdds/rtps/participant/ParticipantDiscoveryInfo.h>
#include <fastdds/rtps/reader/ReaderDiscoveryInfo.h>
#include <fastdds/rtps/writer/WriterDiscoveryInfo.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cdhd/common/cli_checks.hpp>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/signals.hpp>
#include <cdhd/common/state_client.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/common/version.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <iostream>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "cdhd/common/msg_json.hpp"

namespace {

namespace cc = cdhd::common;
namespace topics = cdhd::common::topics;
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using cdhd::common::msg_json::Json;
using Clock = std::chrono::steady_clock;

constexpr int kExitOk = 0;
constexpr int kExitError = 1;    // bad input, no writer, nothing received
constexpr int kExitRefused = 5;  // state: the master refused the command (common::Exit)
constexpr int kExitTimeout = 3;  // state: no answer in time

// ------------------------------------------------------------------------------------------
// Discovery

struct Endpoint {
  bool writer = false;
  std::string topic;
  std::string type;
  std::string participant;  // its participant's name
  std::string guid;
  rtps::GuidPrefix_t prefix;
  std::string reliability;  // "reliable" | "best_effort"
  std::string durability;   // "volatile" | "transient_local" | "transient" | "persistent"
  double deadline_s = std::numeric_limits<double>::infinity();
  std::string liveliness;  // "automatic" | "manual_by_participant" | "manual_by_topic"
  double lease_s = std::numeric_limits<double>::infinity();
  std::string ownership;  // "shared" | "exclusive"
};

double seconds(const eprosima::fastrtps::Duration_t& d) {
  if (d == eprosima::fastrtps::c_TimeInfinite) return std::numeric_limits<double>::infinity();
  return static_cast<double>(d.seconds) + 1e-9 * static_cast<double>(d.nanosec);
}

std::string name_of(fdds::ReliabilityQosPolicyKind k) {
  return k == fdds::RELIABLE_RELIABILITY_QOS ? "reliable" : "best_effort";
}
std::string name_of(fdds::DurabilityQosPolicyKind k) {
  switch (k) {
    case fdds::VOLATILE_DURABILITY_QOS:
      return "volatile";
    case fdds::TRANSIENT_LOCAL_DURABILITY_QOS:
      return "transient_local";
    case fdds::TRANSIENT_DURABILITY_QOS:
      return "transient";
    default:
      return "persistent";
  }
}
std::string name_of(fdds::LivelinessQosPolicyKind k) {
  switch (k) {
    case fdds::AUTOMATIC_LIVELINESS_QOS:
      return "automatic";
    case fdds::MANUAL_BY_PARTICIPANT_LIVELINESS_QOS:
      return "manual_by_participant";
    default:
      return "manual_by_topic";
  }
}
int rank_durability(const std::string& d) {
  return d == "volatile" ? 0 : d == "transient_local" ? 1 : d == "transient" ? 2 : 3;
}
int rank_liveliness(const std::string& l) {
  return l == "automatic" ? 0 : l == "manual_by_participant" ? 1 : 2;
}

/// DDS name of a QoS policy id (the policy Fast DDS reports as incompatible).
std::string policy_name(std::uint32_t id) {
  switch (id) {
    case fdds::DURABILITY_QOS_POLICY_ID:
      return "DURABILITY";
    case fdds::PRESENTATION_QOS_POLICY_ID:
      return "PRESENTATION";
    case fdds::DEADLINE_QOS_POLICY_ID:
      return "DEADLINE";
    case fdds::LATENCYBUDGET_QOS_POLICY_ID:
      return "LATENCY_BUDGET";
    case fdds::OWNERSHIP_QOS_POLICY_ID:
      return "OWNERSHIP";
    case fdds::LIVELINESS_QOS_POLICY_ID:
      return "LIVELINESS";
    case fdds::RELIABILITY_QOS_POLICY_ID:
      return "RELIABILITY";
    case fdds::DESTINATIONORDER_QOS_POLICY_ID:
      return "DESTINATION_ORDER";
    case fdds::DATAREPRESENTATION_QOS_POLICY_ID:
      return "DATA_REPRESENTATION";
    default:
      return "policy " + std::to_string(id);
  }
}

/// Why a writer and a reader of one topic do not match (DDS request/offered rules); empty if
/// they do. Each reason names the policy and both values.
std::vector<std::string> mismatch(const Endpoint& w, const Endpoint& r) {
  std::vector<std::string> why;
  if (w.type != r.type)
    why.push_back("type name: writer '" + w.type + "', reader '" + r.type + "'");
  if (r.reliability == "reliable" && w.reliability != "reliable")
    why.push_back("RELIABILITY: reader requests reliable, writer offers best_effort");
  if (rank_durability(r.durability) > rank_durability(w.durability))
    why.push_back("DURABILITY: reader requests " + r.durability + ", writer offers " +
                  w.durability);
  if (r.deadline_s < w.deadline_s) {
    std::ostringstream s;
    s << "DEADLINE: reader requests " << r.deadline_s << " s, writer offers " << w.deadline_s
      << " s";
    why.push_back(s.str());
  }
  if (rank_liveliness(r.liveliness) > rank_liveliness(w.liveliness) || r.lease_s < w.lease_s) {
    std::ostringstream s;
    s << "LIVELINESS: reader requests " << r.liveliness << " (lease " << r.lease_s
      << " s), writer offers " << w.liveliness << " (lease " << w.lease_s << " s)";
    why.push_back(s.str());
  }
  if (r.ownership != w.ownership)
    why.push_back("OWNERSHIP: reader " + r.ownership + ", writer " + w.ownership);
  return why;
}

template <typename Qos>
void fill_qos(Endpoint& e, const Qos& q) {
  e.reliability = name_of(q.m_reliability.kind);
  e.durability = name_of(q.m_durability.kind);
  e.deadline_s = seconds(q.m_deadline.period);
  e.liveliness = name_of(q.m_liveliness.kind);
  e.lease_s = seconds(q.m_liveliness.lease_duration);
  e.ownership = q.m_ownership.kind == fdds::EXCLUSIVE_OWNERSHIP_QOS ? "exclusive" : "shared";
}

std::string guid_text(const rtps::GUID_t& g) {
  std::ostringstream s;
  s << g;
  return s.str();
}

/// Collects the domain's participants, writers and readers from the built-in topics.
class Discovery : public fdds::DomainParticipantListener {
 public:
  void on_participant_discovery(fdds::DomainParticipant*,
                                rtps::ParticipantDiscoveryInfo&& info) override {
    std::lock_guard<std::mutex> lock(mutex_);
    const rtps::GuidPrefix_t prefix = info.info.m_guid.guidPrefix;
    if (info.status == rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT ||
        info.status == rtps::ParticipantDiscoveryInfo::CHANGED_QOS_PARTICIPANT) {
      participants_[prefix] = info.info.m_participantName.to_string();
    } else {
      participants_.erase(prefix);
      for (auto it = endpoints_.begin(); it != endpoints_.end();) {
        it = it->second.prefix == prefix ? endpoints_.erase(it) : std::next(it);
      }
    }
  }
  void on_subscriber_discovery(fdds::DomainParticipant*,
                               rtps::ReaderDiscoveryInfo&& info) override {
    Endpoint e;
    e.writer = false;
    e.topic = info.info.topicName().to_string();
    e.type = info.info.typeName().to_string();
    fill_qos(e, info.info.m_qos);
    update(info.info.guid(), std::move(e),
           info.status == rtps::ReaderDiscoveryInfo::REMOVED_READER);
  }
  void on_publisher_discovery(fdds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    Endpoint e;
    e.writer = true;
    e.topic = info.info.topicName().to_string();
    e.type = info.info.typeName().to_string();
    fill_qos(e, info.info.m_qos);
    update(info.info.guid(), std::move(e),
           info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER);
  }

  /// Every endpoint seen, except those of participants named "cdhd-topic*" (this tool).
  std::vector<Endpoint> endpoints() const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<Endpoint> out;
    for (const auto& [guid, e] : endpoints_) {
      Endpoint copy = e;
      const auto p = participants_.find(e.prefix);
      copy.participant = p != participants_.end() ? p->second : "?";
      if (copy.participant.rfind("cdhd-topic", 0) == 0) continue;
      out.push_back(std::move(copy));
    }
    return out;
  }

 private:
  void update(const rtps::GUID_t& guid, Endpoint e, bool removed) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (removed) {
      endpoints_.erase(guid);
      return;
    }
    e.guid = guid_text(guid);
    e.prefix = guid.guidPrefix;
    endpoints_[guid] = std::move(e);
  }

  mutable std::mutex mutex_;
  std::map<rtps::GUID_t, Endpoint> endpoints_;
  std::map<rtps::GuidPrefix_t, std::string> participants_;
};

/// A participant used only to listen to discovery (its own, so no event is missed before a
/// listener could be attached), on the profile and domain of the command line.
class DiscoveryParticipant {
 public:
  explicit DiscoveryParticipant(const cc::DdsCli& cli) {
    cc::load_dds_profiles(cli.profiles_file);
    auto* factory = fdds::DomainParticipantFactory::get_instance();
    fdds::DomainParticipantQos qos;
    if (factory->get_participant_qos_from_profile(cli.profile, qos) !=
        eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      throw cc::DdsError("DDS participant profile '" + cli.profile + "'",
                         "not found in '" + cli.profiles_file + "'");
    }
    qos.name("cdhd-topic-discovery");
    std::uint32_t domain = 0;
    if (cli.domain) {
      domain = *cli.domain;
    } else {
      eprosima::fastrtps::ParticipantAttributes attr;
      if (eprosima::fastrtps::xmlparser::XMLProfileManager::fillParticipantAttributes(
              cli.profile, attr) == eprosima::fastrtps::xmlparser::XMLP_ret::XML_OK) {
        domain = attr.domainId;
      }
    }
    domain_ = domain;
    participant_ = factory->create_participant(domain, qos, &discovery_, fdds::StatusMask::none());
    if (participant_ == nullptr)
      throw cc::DdsError("DDS participant 'cdhd-topic-discovery'", "cannot create it");
  }
  ~DiscoveryParticipant() {
    participant_->set_listener(nullptr);
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  DiscoveryParticipant(const DiscoveryParticipant&) = delete;
  DiscoveryParticipant& operator=(const DiscoveryParticipant&) = delete;

  [[nodiscard]] const Discovery& discovery() const noexcept { return discovery_; }
  [[nodiscard]] std::uint32_t domain() const noexcept { return domain_; }

 private:
  Discovery discovery_;
  fdds::DomainParticipant* participant_ = nullptr;
  std::uint32_t domain_ = 0;
};

std::vector<Endpoint> on_topic(const std::vector<Endpoint>& all, const std::string& topic,
                               bool writers) {
  std::vector<Endpoint> out;
  for (const Endpoint& e : all)
    if (e.topic == topic && e.writer == writers) out.push_back(e);
  return out;
}

/// Waits up to `wait` for a writer on `topic`; returns the endpoints seen by then.
std::vector<Endpoint> wait_for_writer(const DiscoveryParticipant& dp, const std::string& topic,
                                      std::chrono::duration<double> wait) {
  const auto until = Clock::now() + wait;
  while (Clock::now() < until) {
    if (!on_topic(dp.discovery().endpoints(), topic, true).empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return dp.discovery().endpoints();
}

Json endpoint_json(const Endpoint& e) {
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json("infinite"); };
  return Json{{"participant", e.participant},
              {"type", e.type},
              {"reliability", e.reliability},
              {"durability", e.durability},
              {"deadline_s", num(e.deadline_s)},
              {"liveliness", e.liveliness},
              {"lease_s", num(e.lease_s)},
              {"ownership", e.ownership},
              {"guid", e.guid}};
}

/// The suffix after the last '/' ("cdhd/measured_cp" -> "measured_cp").
std::string suffix_of(const std::string& topic) {
  const auto slash = topic.rfind('/');
  return slash == std::string::npos ? topic : topic.substr(slash + 1);
}

/// Why nobody writes `topic`, with the topics of the same suffix seen on the domain (the usual
/// cause: another device name, i.e. topic prefix).
std::string no_writer_reason(const std::vector<Endpoint>& all, const std::string& topic,
                             std::uint32_t domain) {
  std::set<std::string> similar;
  for (const Endpoint& e : all)
    if (e.writer && e.topic != topic && suffix_of(e.topic) == suffix_of(topic))
      similar.insert(e.topic);
  std::string s = "no writer on '" + topic + "' (domain " + std::to_string(domain) + ")";
  if (!similar.empty()) {
    s += "; written on this domain:";
    for (const auto& t : similar) s += " '" + t + "'";
    s += " (another device name?)";
  } else {
    s += "; check the device name, the domain (--domain) and the profile (--profile)";
  }
  return s;
}

// ------------------------------------------------------------------------------------------
// Types

template <typename W>
struct Tag {
  using Wire = W;
};

template <typename W>
std::string type_name() {
  typename cc::WireTraits<W>::PubSub ts;
  return ts.getName();
}

/// Calls f(Tag<Wire>{}) for the project type of that DDS type name; false if none.
template <typename F>
bool with_type(const std::string& name, F&& f) {
  bool found = false;
  auto one = [&](auto tag) {
    using W = typename decltype(tag)::Wire;
    if (!found && name == type_name<W>()) {
      found = true;
      f(tag);
    }
  };
  one(Tag<cdhd::PoseGrasp>{});
  one(Tag<cdhd::ForceCommand>{});
  one(Tag<cdhd::ContactSet>{});
  one(Tag<cdhd::RobotPose>{});
  one(Tag<cdhd::RobotWrench>{});
  one(Tag<cdhd::DeviceStatus>{});
  one(Tag<cdhd::OperatingState>{});
  one(Tag<cdhd::OperatingStateCommand>{});
  one(Tag<cdhd::NodeStatus>{});
  return found;
}

/// The reader profile the tools read a type with: for the 1 kHz streams the light profile
/// (best effort, no deadline or liveliness request: matches writers of both stream sets).
template <typename W>
std::string_view tool_reader_profile() {
  if constexpr (std::is_same_v<W, cdhd::DeviceStatus> || std::is_same_v<W, cdhd::NodeStatus>)
    return topics::kStatus.reader_profile;
  else if constexpr (std::is_same_v<W, cdhd::OperatingState>)
    return topics::kOperatingState.reader_profile;
  else if constexpr (std::is_same_v<W, cdhd::OperatingStateCommand>)
    return topics::kStateCommand.reader_profile;
  else
    return topics::kLightStreamReaderProfile;
}

/// The type of the writers on `topic`; an error message when there is none or several.
std::optional<std::string> writer_type(const std::vector<Endpoint>& writers, std::string& error) {
  std::set<std::string> types;
  for (const Endpoint& w : writers) types.insert(w.type);
  if (types.size() > 1) {
    error = "the writers on this topic publish different types:";
    for (const auto& t : types) error += " '" + t + "'";
    return std::nullopt;
  }
  if (types.empty()) return std::nullopt;
  return *types.begin();
}

// ------------------------------------------------------------------------------------------
// Commands

struct Common {
  cc::DdsCli dds;
  double wait_s = 3.0;  // discovery wait
};

void print_line(const Json& j) {
  std::printf("%s\n", j.dump().c_str());
  std::fflush(stdout);
}

int cmd_list(const Common& c, bool all, bool json) {
  DiscoveryParticipant dp(c.dds);
  std::this_thread::sleep_for(std::chrono::duration<double>(c.wait_s));
  struct Row {
    std::set<std::string> types;
    std::set<std::string> writers, readers;
  };
  std::map<std::string, Row> rows;
  for (const Endpoint& e : dp.discovery().endpoints()) {
    const bool ours = with_type(e.type, [](auto) {});
    if (!all && !ours) continue;
    Row& r = rows[e.topic];
    r.types.insert(e.type);
    (e.writer ? r.writers : r.readers).insert(e.participant + " " + e.guid);
  }
  for (const auto& [topic, r] : rows) {
    std::string types;
    for (const auto& t : r.types) types += (types.empty() ? "" : ",") + t;
    if (json) {
      print_line(Json{{"topic", topic},
                      {"type", types},
                      {"writers", r.writers.size()},
                      {"readers", r.readers.size()}});
    } else {
      std::printf("%-32s %-28s writers %zu, readers %zu\n", topic.c_str(), types.c_str(),
                  r.writers.size(), r.readers.size());
    }
  }
  if (rows.empty()) {
    std::fprintf(stderr, "cdhd-topic: no %stopic seen on domain %u within %.1f s (profile %s)\n",
                 all ? "" : "cdhd ", dp.domain(), c.wait_s, c.dds.profile.c_str());
    return kExitError;
  }
  return kExitOk;
}

/// Reads `topic` with the type its writers publish; calls on_sample(json, slot, seq) on a
/// Fast DDS thread for each sample until `done()` or `duration` elapsed. Returns the reader's
/// stats and whether a reader was made (else `error` says why).
struct ReadResult {
  bool ok = false;
  std::string error;
  cc::ReaderStats stats;
  std::string type;
};

template <typename OnSample, typename Tick>
ReadResult read_topic(const Common& c, const std::string& topic, double duration_s,
                      OnSample on_sample, Tick tick) {
  ReadResult result;
  DiscoveryParticipant dp(c.dds);
  const auto all = wait_for_writer(dp, topic, std::chrono::duration<double>(c.wait_s));
  const auto writers = on_topic(all, topic, true);
  if (writers.empty()) {
    result.error = no_writer_reason(all, topic, dp.domain());
    return result;
  }
  const auto type = writer_type(writers, result.error);
  if (!type) return result;
  result.type = *type;
  cc::Participant participant(cc::participant_options(c.dds, "cdhd-topic"));
  const bool known = with_type(*type, [&](auto tag) {
    using W = typename decltype(tag)::Wire;
    cc::ReaderOptions<W> options;
    options.on_sample = [&](const typename cc::WireTraits<W>::Plain& s, std::size_t slot) {
      on_sample(cdhd::common::msg_json::to_json(s), slot, s.header.seq);
    };
    cc::Reader<W> reader(participant, topic, tool_reader_profile<W>(), options);
    const auto start = Clock::now();
    while (duration_s <= 0.0 || Clock::now() - start < std::chrono::duration<double>(duration_s)) {
      if (!tick()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    result.stats = reader.stats();
  });
  if (!known) {
    result.error = "'" + topic + "' carries type '" + *type + "', not a type of this project";
    return result;
  }
  result.ok = true;
  return result;
}

std::atomic<bool> g_stop{false};

int cmd_echo(const Common& c, const std::string& topic, double duration_s, std::uint64_t count,
             std::uint64_t every) {
  std::atomic<std::uint64_t> seen{0}, printed{0};
  std::mutex out;
  const ReadResult r = read_topic(
      c, topic, duration_s,
      [&](Json j, std::size_t, std::uint64_t) {
        const std::uint64_t n = seen.fetch_add(1);
        if (n % every != 0 || (count > 0 && printed.load() >= count)) return;
        std::lock_guard<std::mutex> lock(out);
        Json line{{"topic", topic}};
        line.update(j);
        print_line(line);
        printed.fetch_add(1);
      },
      [&] { return !g_stop.load() && (count == 0 || printed.load() < count); });
  if (!r.ok) {
    std::fprintf(stderr, "cdhd-topic echo: %s\n", r.error.c_str());
    return kExitError;
  }
  if (r.stats.received == 0) {
    std::fprintf(
        stderr, "cdhd-topic echo: no sample on '%s' (%s)%s\n", topic.c_str(), r.type.c_str(),
        r.stats.incompatible_qos > 0 ? ": the writer's QoS is incompatible (see `info`)" : "");
    return kExitError;
  }
  return kExitOk;
}

int cmd_hz(const Common& c, const std::string& topic, double duration_s, double window_s) {
  constexpr std::size_t kSlots = cdhd::common::msg::kMaxForceSources;
  std::mutex m;
  std::array<std::uint64_t, kSlots> last_seq{};
  std::uint64_t window_samples = 0, total = 0, gaps = 0, lost = 0, window_gaps = 0, window_lost = 0;
  std::int64_t last_rx = 0;
  double max_dt_s = 0.0, total_max_dt_s = 0.0;
  auto window_start = Clock::now();
  const auto start = window_start;
  auto report = [&](bool final) {
    const double span =
        std::chrono::duration<double>(Clock::now() - (final ? start : window_start)).count();
    Json j{{"topic", topic}};
    if (final) j["version"] = cc::version();
    j["samples"] = final ? total : window_samples;
    j["rate_hz"] = span > 0 ? static_cast<double>(final ? total : window_samples) / span : 0.0;
    j["gaps"] = final ? gaps : window_gaps;
    j["lost"] = final ? lost : window_lost;
    j["max_interval_ms"] = 1e3 * (final ? total_max_dt_s : max_dt_s);
    if (final) j["duration_s"] = span;
    print_line(j);
  };
  const ReadResult r = read_topic(
      c, topic, duration_s,
      [&](Json, std::size_t slot, std::uint64_t seq) {
        std::lock_guard<std::mutex> lock(m);
        const std::int64_t now = cc::monotonic_ns();
        if (last_rx != 0) {
          max_dt_s = std::max(max_dt_s, 1e-9 * static_cast<double>(now - last_rx));
          total_max_dt_s = std::max(total_max_dt_s, max_dt_s);
        }
        last_rx = now;
        if (slot < kSlots) {
          const std::uint64_t prev = last_seq[slot];
          if (prev != 0 && seq > prev + 1) {
            ++gaps;
            ++window_gaps;
            lost += seq - prev - 1;
            window_lost += seq - prev - 1;
          }
          last_seq[slot] = seq;
        }
        ++total;
        ++window_samples;
      },
      [&] {
        if (g_stop.load()) return false;
        std::lock_guard<std::mutex> lock(m);
        if (Clock::now() - window_start >= std::chrono::duration<double>(window_s)) {
          report(false);
          window_samples = window_gaps = window_lost = 0;
          max_dt_s = 0.0;
          window_start = Clock::now();
        }
        return true;
      });
  if (!r.ok) {
    std::fprintf(stderr, "cdhd-topic hz: %s\n", r.error.c_str());
    return kExitError;
  }
  {
    std::lock_guard<std::mutex> lock(m);
    report(true);
  }
  return total > 0 ? kExitOk : kExitError;
}

/// A DataReader with a listener of its own that records the incompatible policies it is told.
class ProbeListener : public fdds::DataReaderListener {
 public:
  void on_requested_incompatible_qos(fdds::DataReader*,
                                     const fdds::RequestedIncompatibleQosStatus& s) override {
    std::lock_guard<std::mutex> lock(m_);
    for (const auto& p : s.policies)
      if (p.count > 0) policies_.insert(policy_name(p.policy_id));
    policies_.insert(policy_name(s.last_policy_id));
  }
  void on_subscription_matched(fdds::DataReader*,
                               const fdds::SubscriptionMatchedStatus& s) override {
    matched_.store(s.current_count);
  }
  std::set<std::string> policies() const {
    std::lock_guard<std::mutex> lock(m_);
    return policies_;
  }
  int matched() const { return matched_.load(); }

 private:
  mutable std::mutex m_;
  std::set<std::string> policies_;
  std::atomic<int> matched_{0};
};

int cmd_info(const Common& c, const std::string& topic, std::string reader_profile) {
  DiscoveryParticipant dp(c.dds);
  const auto all = wait_for_writer(dp, topic, std::chrono::duration<double>(c.wait_s));
  // A little longer for the readers (discovered in the same exchange, usually).
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto endpoints = dp.discovery().endpoints();
  const auto writers = on_topic(endpoints, topic, true);
  const auto readers = on_topic(endpoints, topic, false);
  Json j{{"topic", topic}, {"domain", dp.domain()}, {"version", cc::version()}};
  Json jw = Json::array(), jr = Json::array(), problems = Json::array();
  for (const auto& w : writers) jw.push_back(endpoint_json(w));
  for (const auto& r : readers) jr.push_back(endpoint_json(r));
  j["writers"] = jw;
  j["readers"] = jr;
  if (writers.empty()) problems.push_back(no_writer_reason(endpoints, topic, dp.domain()));
  if (readers.empty() && !writers.empty()) problems.push_back("no reader on '" + topic + "'");
  for (const auto& w : writers) {
    for (const auto& r : readers) {
      for (const auto& why : mismatch(w, r)) {
        problems.push_back("writer of " + w.participant + " and reader of " + r.participant +
                           " do not match: " + why);
      }
    }
  }
  // A probe reader with the project's profile: what Fast DDS itself reports.
  std::string error;
  const auto type = writer_type(writers, error);
  if (!error.empty()) problems.push_back(error);
  if (type) {
    cc::Participant participant(cc::participant_options(c.dds, "cdhd-topic"));
    ProbeListener listener;
    const bool known = with_type(*type, [&](auto tag) {
      using W = typename decltype(tag)::Wire;
      if (reader_profile.empty()) reader_profile = std::string(tool_reader_profile<W>());
      auto& t = participant.topic<W>(topic);
      fdds::DataReaderQos qos;
      if (participant.subscriber().get_datareader_qos_from_profile(reader_profile, qos) !=
          eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        problems.push_back("reader profile '" + reader_profile + "' not found");
        return;
      }
      fdds::DataReader* reader =
          participant.subscriber().create_datareader(&t, qos, &listener, fdds::StatusMask::all());
      if (reader == nullptr) return;
      const auto until = Clock::now() + std::chrono::duration<double>(std::max(1.0, c.wait_s));
      while (Clock::now() < until && listener.matched() < static_cast<int>(writers.size()) &&
             listener.policies().empty()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      reader->set_listener(nullptr);
      participant.subscriber().delete_datareader(reader);
    });
    Json probe{{"reader_profile", reader_profile}, {"matched_writers", listener.matched()}};
    Json pol = Json::array();
    for (const auto& p : listener.policies()) pol.push_back(p);
    probe["incompatible_policies"] = pol;
    if (!pol.empty()) {
      std::string names;
      for (const auto& p : listener.policies()) names += (names.empty() ? "" : ", ") + p;
      problems.push_back("a reader with profile '" + reader_profile +
                         "' is refused by a writer: incompatible " + names);
    }
    if (!known) problems.push_back("type '" + *type + "' is not a type of this project");
    j["probe"] = probe;
  }
  j["problems"] = problems;
  j["status"] = problems.empty() ? "ok" : "problems";
  std::printf("%s\n", j.dump(2).c_str());
  return problems.empty() ? kExitOk : kExitError;
}

// ------------------------------------------------------------------------------------------
// state

using cc::msg::OperatingCommandKind;
using cc::msg::OperatingStateKind;

/// Why the master refuses `command` in state `s` (the supervisor's rules, for the message).
std::string refusal_hint(OperatingCommandKind command, const cc::msg::OperatingState& s) {
  using K = OperatingStateKind;
  switch (command) {
    case OperatingCommandKind::kEnable:
    case OperatingCommandKind::kResume:
      if (s.state == K::kFault) return "the master is in FAULT: clear-fault first";
      if (command == OperatingCommandKind::kResume && s.state != K::kPaused)
        return "resume needs PAUSED";
      return "no valid pose, operator not present, a device fault, another master, or the "
             "drives busy";
    case OperatingCommandKind::kPause:
      return "pause needs ENABLED";
    case OperatingCommandKind::kDisable:
      return "a fault is cleared, not disabled away";
    case OperatingCommandKind::kHome:
      return "home needs DISABLED and idle drives";
    case OperatingCommandKind::kClearFault:
      return "the drives are busy or the encoders invalid";
  }
  return "";
}

int cmd_state(const Common& c, OperatingCommandKind command, const std::string& device,
              double timeout_s) {
  cc::Participant participant(cc::participant_options(c.dds, "cdhd-topic-state"));
  cc::StateClient client(participant, device);
  const auto timeout = std::chrono::duration<double>(timeout_s);
  const std::string name(cc::msg::to_string(command));
  if (!client.wait_for_master(timeout)) {
    std::fprintf(stderr,
                 "cdhd state %s: no master of device '%s' on domain %u within %.1f s "
                 "(operating_state %s, status %s, state_command reader %s)\n",
                 name.c_str(), device.c_str(), participant.domain_id(), timeout_s,
                 client.have_state ? "seen" : "not seen", client.have_status ? "seen" : "not seen",
                 client.matched() ? "matched" : "not matched");
    return kExitTimeout;
  }
  cc::msg::OperatingState& s = client.state;
  cc::msg::DeviceStatus& st = client.status;
  const OperatingStateKind before = s.state;
  const std::uint64_t transitions_before = s.transitions;
  const std::uint64_t refused_before = st.counters.commands_refused;
  const std::uint64_t commands_before = st.counters.commands;
  if (!client.send(command, static_cast<std::uint32_t>(::getpid()))) {
    std::fprintf(stderr, "cdhd state %s: the command could not be written\n", name.c_str());
    return kExitError;
  }
  const OperatingStateKind want = cc::target_state(command);
  const auto answer_until = Clock::now() + timeout;
  bool received = false;
  while (Clock::now() < answer_until) {
    client.read();
    received |= st.counters.commands > commands_before;
    bool done = false, refused = false;
    if (command == OperatingCommandKind::kHome) {
      done = s.transitions > transitions_before && s.reason_code == cc::msg::StateReason::kHomed;
      refused = s.transitions > transitions_before &&
                s.reason_code == cc::msg::StateReason::kHomingFailed;
    } else if (command == OperatingCommandKind::kClearFault) {
      done = s.state != OperatingStateKind::kFault;
    } else {
      done = s.state == want;
    }
    refused |= st.counters.commands_refused > refused_before;
    if (!done && s.state == OperatingStateKind::kFault && before != OperatingStateKind::kFault &&
        command != OperatingCommandKind::kClearFault)
      refused = true;  // faulted meanwhile
    if (done || refused) {
      Json j{{"command", name},
             {"result", done ? "confirmed" : "refused"},
             {"device", device},
             {"state", cc::msg::to_string(s.state)},
             {"homed", s.homed},
             {"reason_code", cc::msg::to_string(s.reason_code)},
             {"reason", std::string(s.reason_view())}};
      if (!done) j["why"] = refusal_hint(command, s);
      if (done && s.transitions == transitions_before) j["note"] = "already in that state";
      print_line(j);
      return done ? kExitOk : kExitRefused;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::fprintf(stderr,
               "cdhd state %s: no answer within %.1f s (the master %s the command; state %s)\n",
               name.c_str(), timeout_s, received ? "received" : "did not report receiving",
               std::string(cc::msg::to_string(s.state)).c_str());
  return kExitTimeout;
}

}  // namespace

int main(int argc, char** argv) {
  const sigset_t signals = cc::block_termination_signals();
  std::thread signal_waiter([&] {
    while (!g_stop.load()) {
      if (cc::wait_termination_signal(signals, std::chrono::milliseconds(100)) != 0)
        g_stop.store(true);
    }
  });
  struct Join {
    std::thread& t;
    ~Join() {
      g_stop.store(true);
      t.join();
    }
  } join{signal_waiter};

  cc::App start(
      "cdhd-topic",
      "cdhd-topic: topic tools and the state console of a running cdhd stack (also run as "
      "`cdhd topic ...` and `cdhd state ...`). Samples print as JSON lines, SI units in the "
      "keys");
  CLI::App& app = start.cli();
  app.require_subcommand(1);
  Common c;
  auto add_common = [&](CLI::App* sub) {
    cc::add_dds_options(start, c.dds, sub);
    sub->add_option("--wait", c.wait_s, "discovery wait [s]")
        ->check(cc::finite_in(0.0, 60.0))
        ->capture_default_str();
  };
  int rc = kExitOk;

  CLI::App* topic = app.add_subcommand("topic", "discover, print and measure the topics");
  topic->require_subcommand(1);
  bool all = false, json = false;
  CLI::App* list =
      topic->add_subcommand("list", "the topics on the domain, with writer/reader counts");
  add_common(list);
  list->add_flag("--all", all, "also topics of types not of this project");
  list->add_flag("--json", json, "one JSON object per line");
  list->callback([&] { rc = cmd_list(c, all, json); });

  std::string name;
  double duration_s = 0.0, window_s = 1.0;
  std::uint64_t count = 0, every = 1;
  CLI::App* echo = topic->add_subcommand("echo", "print the samples of TOPIC as JSON lines");
  add_common(echo);
  echo->add_option("topic", name, "topic name, e.g. cdhd/measured_cp")->required();
  echo->add_option("--count", count, "stop after printing this many samples (0: no limit)");
  echo->add_option("--every", every, "print every n-th sample")->check(CLI::PositiveNumber);
  cc::App::add_duration_to(*echo, duration_s, "stop after this long [s] (default: until a signal)");
  echo->callback([&] { rc = cmd_echo(c, name, duration_s, count, every); });

  CLI::App* hz = topic->add_subcommand("hz", "rate, intervals and sequence gaps of TOPIC");
  add_common(hz);
  hz->add_option("topic", name, "topic name")->required();
  hz->add_option("--window", window_s, "report every [s]")
      ->check(cc::finite_in(0.05, 3600.0))
      ->capture_default_str();
  cc::App::add_duration_to(*hz, duration_s, "stop after this long [s] (default: until a signal)");
  hz->callback([&] { rc = cmd_hz(c, name, duration_s, window_s); });

  std::string reader_profile;
  CLI::App* info = topic->add_subcommand(
      "info", "writers and readers of TOPIC with their QoS, and why they do not match");
  add_common(info);
  info->add_option("topic", name, "topic name")->required();
  info->add_option("--reader-profile", reader_profile,
                   "probe with this reader profile (default: the tools' own, which matches both "
                   "stream QoS sets; cdhd.stream.reader checks the spec set)");
  info->callback([&] { rc = cmd_info(c, name, reader_profile); });

  CLI::App* state = app.add_subcommand(
      "state", "send a state command to a master and wait for operating_state to answer");
  const std::map<std::string, OperatingCommandKind>& commands = cc::state_command_names();
  OperatingCommandKind command = OperatingCommandKind::kDisable;
  std::string command_name;
  std::string device(topics::kDefaultDevice);
  double timeout_s = 5.0;
  state->add_option("command", command_name, "enable, disable, pause, resume, home, clear-fault")
      ->required()
      ->check(CLI::IsMember(commands));
  cc::add_device_name(start, device, "device name (the master's --device-name, topic prefix)",
                      state)
      ->capture_default_str();
  state->add_option("--timeout", timeout_s, "wait this long for the master, then its answer [s]")
      ->check(cc::finite_in(0.1, 600.0))
      ->capture_default_str();
  cc::add_dds_options(start, c.dds, state);
  state->callback([&] {
    command = commands.at(command_name);
    rc = cmd_state(c, command, device, timeout_s);
  });
  state->footer(
      "state: 0 confirmed (JSON line), 5 refused by the master (with the state and why), 3 no "
      "master or no answer in time, 1 error.");

  // The commands run during the parse (callbacks): their errors are run()'s.
  return start.run([&] {
    if (const int parsed = start.parse(argc, argv); parsed >= 0) return parsed;
    return rc;
  });
}
