// DDS layer: profiles, participant, publisher-thread helpers.
#include "cdhd/common/dds.hpp"

#include <fastdds/rtps/common/Locator.h>
#include <fastdds/rtps/participant/ParticipantDiscoveryInfo.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/test_UDPv4TransportDescriptor.h>
#include <fastrtps/attributes/ParticipantAttributes.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <pthread.h>
#include <sched.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/topic/IContentFilterFactory.hpp>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "cdhd/common/deploy_paths.hpp"
#include "cdhd/common/realtime.hpp"

namespace cdhd::common {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

std::string default_profiles_file() {
  if (const char* env = std::getenv("CDHD_DDS_PROFILES"); env != nullptr && *env != '\0') {
    return env;
  }
  return deploy_file("dds/cdhd_profiles.xml");
}

namespace {
// Participants of one process talk through their transports, never by Fast DDS's
// intraprocess delivery (its default, and settable in an XML's <library_settings>): that
// runs the reader's listener on the writing thread with the writer's mutex held, and the
// remote nodes' callbacks run a cycle that writes (CyclicTask::run_cycle_here): two such
// nodes in one process (tests, an SDK user's composition) would then call into each other's
// listeners recursively and deadlock. Set again after every XML load.
void no_intraprocess_delivery() {
  eprosima::fastrtps::LibrarySettingsAttributes settings =
      eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings();
  settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(settings);
}
}  // namespace

void load_dds_profiles(const std::string& path) {
  static std::mutex mutex;
  static std::set<std::string> loaded;
  std::error_code ec;
  const std::filesystem::path canonical = std::filesystem::weakly_canonical(path, ec);
  const std::string key = ec ? path : canonical.string();
  std::lock_guard<std::mutex> lock(mutex);
  // Fast DDS's own default files first (FASTRTPS_DEFAULT_PROFILES_FILE, a
  // DEFAULT_FASTRTPS_PROFILES.xml in the working directory; SKIP_DEFAULT_XML=1 skips them):
  // create_participant would load them too, but only after the profile lookup below, so a
  // participant profile defined there (deploy/security's secure_profiles.xml) was not found.
  static const bool defaults_loaded = [] {
    (void)fdds::DomainParticipantFactory::get_instance()->load_profiles();
    no_intraprocess_delivery();
    return true;
  }();
  (void)defaults_loaded;
  if (loaded.count(key) != 0) return;
  if (!std::filesystem::is_regular_file(key)) {
    throw DdsError("DDS profiles file '" + path + "'", "not found");
  }
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(key) !=
      ReturnCode_t::RETCODE_OK) {
    throw DdsError("DDS profiles file '" + path + "'", "Fast DDS could not parse it");
  }
  loaded.insert(key);
  no_intraprocess_delivery();
}

std::vector<std::pair<std::string, std::string>> security_properties(const std::string& dir) {
  namespace fs = std::filesystem;
  const auto file = [&](const char* name) {
    std::error_code ec;
    const fs::path p = fs::absolute(fs::path(dir) / name, ec);
    if (ec || !fs::is_regular_file(p)) {
      throw DdsError(
          "DDS Security directory '" + dir + "'",
          std::string("no ") + name + " (make one with deploy/security/make_security.sh)");
    }
    return "file://" + p.string();
  };
  const std::string auth = "dds.sec.auth.builtin.PKI-DH.";
  const std::string access = "dds.sec.access.builtin.Access-Permissions.";
  return {
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {auth + "identity_ca", file("identity_ca.pem")},
      {auth + "identity_certificate", file("cert.pem")},
      {auth + "private_key", file("key.pem")},
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {access + "permissions_ca", file("permissions_ca.pem")},
      {access + "governance", file("governance.p7s")},
      {access + "permissions", file("permissions.p7s")},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"},
  };
}

/// Participant listener of a secure participant: authentication events, and the subjects
/// that the discovered (so authenticated) participants announce (StatusMask none: no entity
/// status reaches it, so the per-entity listeners stay the only ones).
class Participant::Listener final : public fdds::DomainParticipantListener {
 public:
  explicit Listener(std::string name) : name_(std::move(name)) {}

  void on_participant_discovery(
      fdds::DomainParticipant*,
      eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    using Info = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo;
    const auto prefix = info.info.m_guid.guidPrefix;
    std::lock_guard<std::mutex> lock(mutex_);
    if (info.status == Info::REMOVED_PARTICIPANT || info.status == Info::DROPPED_PARTICIPANT) {
      subjects_.erase(prefix);
      return;
    }
    for (const auto& p : info.info.identity_token_.properties()) {
      // Bounded: participants come and go (removed above); a table this full is a flood.
      if (p.name() == "dds.cert.sn" &&
          (subjects_.size() < kMaxSubjects || subjects_.count(prefix) != 0))
        subjects_[prefix] = p.value();
    }
  }

  std::string subject_of(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = subjects_.find(prefix);
    return it == subjects_.end() ? std::string() : it->second;
  }

  void onParticipantAuthentication(
      fdds::DomainParticipant*,
      eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override {
    std::ostringstream guid;
    guid << info.guid;
    std::lock_guard<std::mutex> lock(mutex_);
    if (info.status ==
        eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::AUTHORIZED_PARTICIPANT) {
      ++stats_.authorized;
      spdlog::info("DDS security ({}): participant {} authenticated", name_, guid.str());
      return;
    }
    ++stats_.unauthorized;
    // A rejected participant keeps announcing itself: log each one once.
    const std::string prefix = guid.str().substr(0, guid.str().find('|'));
    if (rejected_.insert(prefix).second) {
      ++stats_.rejected_participants;
      spdlog::error(
          "DDS security ({}): participant {} REJECTED: authentication failed (no or invalid "
          "credentials, untrusted or expired certificate, or permissions not signed by the "
          "permissions CA); it can neither read nor write this participant's topics",
          name_, guid.str());
    }
  }

  AuthenticationStats stats() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stats_;
  }

 private:
  std::string name_;
  mutable std::mutex mutex_;
  AuthenticationStats stats_;
  std::set<std::string> rejected_;
  static constexpr std::size_t kMaxSubjects = 1024;
  std::map<eprosima::fastrtps::rtps::GuidPrefix_t, std::string> subjects_;
};

std::string Participant::subject_of(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) const {
  return listener_ ? listener_->subject_of(prefix) : std::string();
}

std::string Participant::common_name(const std::string& subject) {
  // "CN=echo,O=cdhd" (RFC 2253) or "/O=cdhd/CN=echo" (OpenSSL's one-line form).
  for (std::size_t at = subject.find("CN="); at != std::string::npos;
       at = subject.find("CN=", at + 1)) {
    if (at != 0 && subject[at - 1] != ',' && subject[at - 1] != '/' && subject[at - 1] != ' ')
      continue;
    const std::size_t begin = at + 3;
    const std::size_t end = subject.find_first_of(",/", begin);
    return subject.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
  }
  return {};
}

AuthenticationStats Participant::authentication() const noexcept {
  return listener_ ? listener_->stats() : AuthenticationStats{};
}

Participant::Participant(const ParticipantOptions& options) {
  load_dds_profiles(options.profiles_file);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(options.profile, qos) != ReturnCode_t::RETCODE_OK) {
    throw DdsError("DDS participant profile '" + options.profile + "'",
                   "not found in '" + options.profiles_file + "'");
  }
  if (!options.name.empty()) qos.name(options.name);
  if (!options.security_dir.empty()) {
    for (auto& [name, value] : security_properties(options.security_dir)) {
      auto& props = qos.properties().properties();
      bool replaced = false;
      for (auto& p : props) {
        if (p.name() == name) {
          p.value() = value;
          replaced = true;
        }
      }
      if (!replaced) props.emplace_back(name, value);
    }
  }
  if (options.test_drop_percent < 0 || options.test_drop_percent > 100) {
    throw DdsError("ParticipantOptions::test_drop_percent",
                   std::to_string(options.test_drop_percent) + " out of range [0, 100]");
  }
  if (options.test_drop_percent > 0) {
    // The test transport with the settings of the profile's UDP transport; nothing else.
    namespace rtps = eprosima::fastdds::rtps;
    auto t = std::make_shared<rtps::test_UDPv4TransportDescriptor>();
    for (const auto& d : qos.transport().user_transports) {
      if (const auto* udp = dynamic_cast<const rtps::UDPv4TransportDescriptor*>(d.get())) {
        // Its interfaces, buffers, TTL and initial-peer range (loopback discovery).
        static_cast<rtps::SocketTransportDescriptor&>(*t) = *udp;
      }
    }
    // Only user DATA (the topics' samples) are dropped, every (100 / N)th exactly: Fast DDS
    // 2.9's own percentage also drops the built-in discovery DATA, which left a participant
    // undiscovered for a whole run now and then. The filter sees the message at a DATA
    // submessage (its header read or not, depending on the version): the writer's entity
    // kind tells a built-in writer (0xC?) from a user one.
    const auto percent = static_cast<std::uint64_t>(options.test_drop_percent);
    auto counter = std::make_shared<std::atomic<std::uint64_t>>(0);
    t->dropDataMessagesPercentage = 0;
    t->drop_data_messages_filter_ = [percent,
                                     counter](eprosima::fastrtps::rtps::CDRMessage_t& msg) {
      constexpr std::uint8_t kData = 0x15;
      std::uint32_t body = msg.pos;
      if (body < msg.length && msg.buffer[body] == kData) body += 4;  // at the header
      const std::uint32_t kind_at = body + 8 + 3;  // extraFlags, octetsToInlineQos, readerId
      if (kind_at >= msg.length || (msg.buffer[kind_at] & 0xC0) == 0xC0) return false;
      const std::uint64_t n = counter->fetch_add(1, std::memory_order_relaxed);
      return (n + 1) * percent / 100 > n * percent / 100;
    };
    qos.transport().use_builtin_transports = false;
    qos.transport().user_transports.clear();
    qos.transport().user_transports.push_back(t);
    spdlog::warn(
        "TEST ONLY ({}): the DDS participant drops {} % of its outgoing data messages (Fast "
        "DDS test UDPv4 transport, --test-drop-percent); never use this outside tests",
        qos.name().to_string(), options.test_drop_percent);
  }
  for (const auto& p : qos.properties().properties()) {
    if (p.name() == "dds.sec.auth.plugin") secure_ = true;
  }
  if (secure_) {
    listener_ = std::make_unique<Listener>(qos.name().to_string());
  }
  // Domain id: explicit option, else the profile's <domainId>.
  std::uint32_t domain = 0;
  if (options.domain_id) {
    domain = *options.domain_id;
  } else {
    eprosima::fastrtps::ParticipantAttributes attr;
    if (eprosima::fastrtps::xmlparser::XMLProfileManager::fillParticipantAttributes(
            options.profile, attr) == eprosima::fastrtps::xmlparser::XMLP_ret::XML_OK) {
      domain = attr.domainId;
    }
  }
  if (domain > 232) {
    throw DdsError("DDS domain id", std::to_string(domain) + " out of range [0, 232]");
  }
  domain_id_ = domain;
  if (options.test_drop_percent > 0) {
    // The test transport expands the initial peer 127.0.0.1 over the default 4 participant
    // ids only (not the profile's maxInitialPeersRange): two participants with ids >= 4 never
    // discovered each other. List the metatraffic unicast ports of ids 0..63 explicitly.
    auto& peers = qos.wire_protocol().builtin.initialPeersList;
    for (std::uint32_t id = 0; id < 64; ++id) {
      eprosima::fastrtps::rtps::Locator_t l;
      eprosima::fastrtps::rtps::IPLocator::setIPv4(l, 127, 0, 0, 1);
      l.port = 7400 + 250 * domain + 10 + 2 * id;  // PB + DG domain + d1 + PG id
      peers.push_back(l);
    }
  }
  participant_ =
      factory->create_participant(domain, qos, listener_.get(), fdds::StatusMask::none());
  if (participant_ == nullptr) {
    throw DdsError("DDS participant profile '" + options.profile + "'",
                   "cannot create the participant on domain " + std::to_string(domain) +
                       (secure_ ? " with DDS Security (check the certificate, its dates and the "
                                  "signed governance and permissions; Fast DDS logged the reason)"
                                : ""));
  }
  if (secure_) {
    spdlog::info("DDS security ({}): PKI-DH authentication, Access-Permissions, AES-GCM-GMAC{}",
                 qos.name().to_string(),
                 options.security_dir.empty() ? " (from the profile)"
                                              : " (credentials " + options.security_dir + ")");
  }
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT, nullptr,
                                              fdds::StatusMask::none());
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT, nullptr,
                                                fdds::StatusMask::none());
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    participant_->delete_contained_entities();
    factory->delete_participant(participant_);
    throw DdsError("DDS participant profile '" + options.profile + "'",
                   "cannot create the publisher/subscriber");
  }
}

std::chrono::nanoseconds Participant::lease() const {
  const eprosima::fastrtps::Duration_t& d =
      participant_->get_qos().wire_protocol().builtin.discovery_config.leaseDuration;
  if (d == eprosima::fastrtps::c_TimeInfinite) return std::chrono::nanoseconds::max();
  return std::chrono::seconds(d.seconds) + std::chrono::nanoseconds(d.nanosec);
}

Participant::~Participant() {
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  if (listener_) {
    const AuthenticationStats a = listener_->stats();
    spdlog::info(
        "DDS security: {} remote participant(s) authenticated, {} rejected ({} failed "
        "authentication events)",
        a.authorized, a.rejected_participants, a.unauthorized);
  }
}

fdds::Topic& Participant::topic(const std::string& name, fdds::TypeSupport type) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (participant_->find_type(type.get_type_name()).empty()) {
    if (type.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      throw DdsError("DDS type '" + type.get_type_name() + "'", "cannot register it");
    }
  }
  if (auto* desc = participant_->lookup_topicdescription(name); desc != nullptr) {
    auto* existing = dynamic_cast<fdds::Topic*>(desc);
    if (existing == nullptr || existing->get_type_name() != type.get_type_name()) {
      throw DdsError("DDS topic '" + name + "'", "already exists with type '" +
                                                     desc->get_type_name() + "', not '" +
                                                     type.get_type_name() + "'");
    }
    return *existing;
  }
  fdds::Topic* topic =
      participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) throw DdsError("DDS topic '" + name + "'", "cannot create it");
  return *topic;
}

namespace detail {

void raise_publisher_priority(int priority, const std::string& what) {
  const int rc = set_fifo_priority(priority);
  if (rc != 0) {
    spdlog::warn("DDS publisher thread of '{}': SCHED_FIFO {} refused ({}); normal priority", what,
                 priority, std::strerror(rc));
  }
}

bool wait_until_count(const std::atomic<std::int32_t>& count, std::int32_t at_least,
                      std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (count.load(std::memory_order_relaxed) < at_least) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

std::string describe(const char* what, const std::string& topic, std::string_view profile) {
  return std::string(what) + " for topic '" + topic + "' with profile '" + std::string(profile) +
         "' (profile missing from the loaded XML, QoS inconsistent, or not permitted by the "
         "participant's DDS Security permissions)";
}

void warn_incompatible_qos(const char* side, const std::string& topic, std::uint32_t policy_id) {
  spdlog::warn("DDS {} on '{}': incompatible QoS with a remote endpoint (policy id {})", side,
               topic, policy_id);
}

}  // namespace detail
}  // namespace cdhd::common

namespace cdhd::common::detail {

void bound_instances(fdds::DataReaderQos& qos, std::int32_t instances) noexcept {
  fdds::ResourceLimitsQosPolicy& limits = qos.resource_limits();
  const std::int32_t depth =
      qos.history().kind == fdds::KEEP_LAST_HISTORY_QOS ? std::max(qos.history().depth, 1) : 1;
  limits.max_instances = std::max(instances, 1);
  limits.max_samples_per_instance = depth;
  limits.max_samples = limits.max_instances * depth;
  limits.allocated_samples = std::min(limits.allocated_samples, limits.max_samples);
  limits.extra_samples = std::min(limits.extra_samples, 1);
}

std::string guid_string(const eprosima::fastrtps::rtps::InstanceHandle_t& handle) {
  std::ostringstream out;
  out << eprosima::fastrtps::rtps::iHandle2GUID(handle);
  return out.str();
}

namespace {
// One filter per KeyFilter (its factory makes exactly one); the counters live in the factory.
struct KeyCounters {
  std::atomic<std::uint64_t> refused{0};
  std::atomic<std::uint32_t> last{0};
  std::function<void(std::uint32_t)> on_refused;
};

class KeyContentFilter final : public fdds::IContentFilter {
 public:
  KeyContentFilter(std::vector<std::uint32_t> keys, KeyCounters& counters)
      : keys_(std::move(keys)), counters_(counters) {}
  bool evaluate(const SerializedPayload& payload, const FilterSampleInfo&,
                const GUID_t&) const override {
    std::uint32_t key = 0;
    if (KeyFilter::admits(payload, keys_, key)) return true;
    counters_.last.store(key, std::memory_order_relaxed);
    counters_.refused.fetch_add(1, std::memory_order_relaxed);
    if (counters_.on_refused) counters_.on_refused(key);
    return false;
  }

 private:
  std::vector<std::uint32_t> keys_;
  KeyCounters& counters_;
};
}  // namespace

class KeyFilter::Factory final : public fdds::IContentFilterFactory {
 public:
  explicit Factory(std::vector<std::uint32_t> keys) : keys_(std::move(keys)) {}
  ReturnCode_t create_content_filter(const char*, const char*, const fdds::TopicDataType*,
                                     const char*, const ParameterSeq&,
                                     fdds::IContentFilter*& filter) override {
    // Created once (the expression and the parameters never change), updated never.
    if (filter == nullptr) filter = new KeyContentFilter(keys_, counters);
    return ReturnCode_t::RETCODE_OK;
  }
  ReturnCode_t delete_content_filter(const char*, fdds::IContentFilter* filter) override {
    delete static_cast<KeyContentFilter*>(filter);
    return ReturnCode_t::RETCODE_OK;
  }
  KeyCounters counters;

 private:
  std::vector<std::uint32_t> keys_;
};

bool KeyFilter::admits(const eprosima::fastrtps::rtps::SerializedPayload_t& payload,
                       const std::vector<std::uint32_t>& keys, std::uint32_t& key) noexcept {
  // Encapsulation: 2 bytes of representation id (0x0000 CDR big endian, 0x0001 little
  // endian), 2 of options; then the first member, 4-aligned from the body's start.
  if (payload.data == nullptr || payload.length < 8 || payload.data[0] != 0 ||
      payload.data[1] > 1) {
    key = 0;
    return false;
  }
  const unsigned char* b = payload.data + 4;
  key = payload.data[1] == 1 ? (std::uint32_t{b[0]} | std::uint32_t{b[1]} << 8 |
                                std::uint32_t{b[2]} << 16 | std::uint32_t{b[3]} << 24)
                             : (std::uint32_t{b[3]} | std::uint32_t{b[2]} << 8 |
                                std::uint32_t{b[1]} << 16 | std::uint32_t{b[0]} << 24);
  return std::find(keys.begin(), keys.end(), key) != keys.end();
}

KeyFilter::KeyFilter(Participant& participant, fdds::Topic& related,
                     const std::vector<std::uint32_t>& keys,
                     std::function<void(std::uint32_t)> on_refused)
    : participant_(participant), factory_(std::make_unique<Factory>(keys)) {
  static std::atomic<std::uint64_t> serial{0};
  const std::uint64_t n = serial.fetch_add(1);
  class_name_ = "cdhd.key_filter." + std::to_string(n);
  factory_->counters.on_refused = std::move(on_refused);
  fdds::DomainParticipant& dp = participant_.native();
  if (dp.register_content_filter_factory(class_name_.c_str(), factory_.get()) !=
      ReturnCode_t::RETCODE_OK) {
    throw DdsError("DDS topic '" + related.get_name() + "'", "cannot register its key filter");
  }
  // The expression documents the filter (the factory ignores it; it must not be empty, or
  // Fast DDS would not filter at all).
  std::string expression = "source_id IN (";
  std::vector<std::string> parameters;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    expression += (i > 0 ? ", %" : "%") + std::to_string(i);
    parameters.push_back(std::to_string(keys[i]));
  }
  expression += ")";
  topic_ = dp.create_contentfilteredtopic(related.get_name() + "#keys." + std::to_string(n),
                                          &related, expression, parameters, class_name_.c_str());
  if (topic_ == nullptr) {
    (void)dp.unregister_content_filter_factory(class_name_.c_str());
    throw DdsError("DDS topic '" + related.get_name() + "'", "cannot create its key filter");
  }
}

KeyFilter::~KeyFilter() {
  fdds::DomainParticipant& dp = participant_.native();
  (void)dp.delete_contentfilteredtopic(topic_);
  (void)dp.unregister_content_filter_factory(class_name_.c_str());
}

fdds::TopicDescription& KeyFilter::topic() noexcept {
  return *topic_;
}
std::uint64_t KeyFilter::refused() const noexcept {
  return factory_->counters.refused.load(std::memory_order_relaxed);
}
std::uint32_t KeyFilter::last_refused() const noexcept {
  return factory_->counters.last.load(std::memory_order_relaxed);
}

}  // namespace cdhd::common::detail
