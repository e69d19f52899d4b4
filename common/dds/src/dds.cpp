// DDS layer: profiles, participant, futex hand-off helpers.
#include "cdhd/common/dds.hpp"

#include <fastrtps/attributes/ParticipantAttributes.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <linux/futex.h>
#include <pthread.h>
#include <sched.h>
#include <spdlog/spdlog.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <filesystem>
#include <set>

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

void load_dds_profiles(const std::string& path) {
  static std::mutex mutex;
  static std::set<std::string> loaded;
  std::error_code ec;
  const std::filesystem::path canonical = std::filesystem::weakly_canonical(path, ec);
  const std::string key = ec ? path : canonical.string();
  std::lock_guard<std::mutex> lock(mutex);
  if (loaded.count(key) != 0) return;
  if (!std::filesystem::is_regular_file(key)) {
    throw DdsError("DDS profiles file '" + path + "': not found");
  }
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(key) !=
      ReturnCode_t::RETCODE_OK) {
    throw DdsError("DDS profiles file '" + path + "': Fast DDS could not parse it");
  }
  loaded.insert(key);
}

Participant::Participant(const ParticipantOptions& options) {
  load_dds_profiles(options.profiles_file);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(options.profile, qos) != ReturnCode_t::RETCODE_OK) {
    throw DdsError("DDS participant profile '" + options.profile + "' not found in '" +
                   options.profiles_file + "'");
  }
  if (!options.name.empty()) qos.name(options.name);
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
    throw DdsError("DDS domain id " + std::to_string(domain) + ": out of range [0, 232]");
  }
  domain_id_ = domain;
  participant_ = factory->create_participant(domain, qos, nullptr, fdds::StatusMask::none());
  if (participant_ == nullptr) {
    throw DdsError("cannot create DDS participant from profile '" + options.profile +
                   "' on domain " + std::to_string(domain));
  }
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT, nullptr,
                                              fdds::StatusMask::none());
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT, nullptr,
                                                fdds::StatusMask::none());
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    participant_->delete_contained_entities();
    factory->delete_participant(participant_);
    throw DdsError("cannot create DDS publisher/subscriber on profile '" + options.profile + "'");
  }
}

Participant::~Participant() {
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

fdds::Topic& Participant::topic(const std::string& name, fdds::TypeSupport type) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (participant_->find_type(type.get_type_name()).empty()) {
    if (type.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      throw DdsError("cannot register DDS type '" + type.get_type_name() + "'");
    }
  }
  if (auto* desc = participant_->lookup_topicdescription(name); desc != nullptr) {
    auto* existing = dynamic_cast<fdds::Topic*>(desc);
    if (existing == nullptr || existing->get_type_name() != type.get_type_name()) {
      throw DdsError("DDS topic '" + name + "' already exists with type '" + desc->get_type_name() +
                     "', not '" + type.get_type_name() + "'");
    }
    return *existing;
  }
  fdds::Topic* topic =
      participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) throw DdsError("cannot create DDS topic '" + name + "'");
  return *topic;
}

namespace detail {

void futex_wake(std::atomic<std::uint32_t>& word) noexcept {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word), FUTEX_WAKE_PRIVATE, 1, nullptr,
          nullptr, 0);
}

void futex_wait(std::atomic<std::uint32_t>& word, std::uint32_t expected,
                std::chrono::nanoseconds timeout) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout.count() / 1000000000);
  ts.tv_nsec = static_cast<long>(timeout.count() % 1000000000);
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word), FUTEX_WAIT_PRIVATE, expected, &ts,
          nullptr, 0);
}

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
         "' (profile missing from the loaded XML, or QoS inconsistent)";
}

void warn_incompatible_qos(const char* side, const std::string& topic, std::uint32_t policy_id) {
  spdlog::warn("DDS {} on '{}': incompatible QoS with a remote endpoint (policy id {})", side,
               topic, policy_id);
}

}  // namespace detail
}  // namespace cdhd::common
