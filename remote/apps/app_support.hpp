#pragma once
// Shared pieces of the remote-side executables: DDS command-line options and signal
// handling (SIGINT / SIGTERM blocked in every thread, taken synchronously by main).

#include <signal.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include <cdhd/common/dds.hpp>

namespace cdhd::apps {

struct DdsCli {
  std::string profiles_file = common::default_profiles_file();
  std::string profile = "cdhd.participant";
  std::optional<std::uint32_t> domain;
};

inline void add_dds_options(CLI::App& app, DdsCli& cli) {
  app.add_option("--profiles-file", cli.profiles_file, "Fast DDS XML profiles file")
      ->check(CLI::ExistingFile)
      ->capture_default_str();
  app.add_option("--profile", cli.profile,
                 "participant profile: cdhd.participant, cdhd.participant.udp, "
                 "cdhd.participant.loopback, cdhd.participant.loopback.udp")
      ->capture_default_str();
  app.add_option("--domain", cli.domain, "DDS domain id (default: the profile's)")
      ->check(CLI::Range(0, 232));
}

inline common::ParticipantOptions participant_options(const DdsCli& cli, std::string name) {
  common::ParticipantOptions o;
  o.profiles_file = cli.profiles_file;
  o.profile = cli.profile;
  o.domain_id = cli.domain;
  o.name = std::move(name);
  return o;
}

/// Blocks SIGINT and SIGTERM for this thread and every thread it creates afterwards
/// (call first in main, before any DDS participant exists).
inline sigset_t block_termination_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  return set;
}

/// Waits up to `timeout` for SIGINT / SIGTERM; returns the signal or 0.
inline int wait_termination_signal(const sigset_t& set, std::chrono::milliseconds timeout) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout.count() / 1000);
  ts.tv_nsec = static_cast<long>((timeout.count() % 1000) * 1000000);
  const int sig = sigtimedwait(&set, nullptr, &ts);
  return sig > 0 ? sig : 0;
}

}  // namespace cdhd::apps
