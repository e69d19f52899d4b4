#pragma once
// The DDS command-line options every executable of the stack shares (--profiles-file,
// --profile, --domain, --security: one spelling everywhere), header-only over CLI11.

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "cdhd/common/dds.hpp"

namespace cdhd::common {

struct DdsCli {
  std::string profiles_file = default_profiles_file();
  std::string profile = "cdhd.participant";
  std::optional<std::uint32_t> domain;
  std::string security_dir;   // empty: no DDS Security (unless the profile has dds.sec.*)
  int test_drop_percent = 0;  // TEST ONLY: drop this share of the outgoing data messages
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
  app.add_option("--security", cli.security_dir,
                 "DDS Security: this node's directory made by deploy/security/make_security.sh "
                 "(PKI-DH, Access-Permissions, AES-GCM-GMAC; docs/security.md)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--test-drop-percent", cli.test_drop_percent,
                 "TEST ONLY: drop this percentage of the outgoing DDS data messages (Fast DDS "
                 "test UDPv4 transport, every Nth; packet-loss tests, docs/system.md)")
      ->check(CLI::Range(0, 100))
      ->capture_default_str();
}

inline ParticipantOptions participant_options(const DdsCli& cli, std::string name) {
  ParticipantOptions o;
  o.profiles_file = cli.profiles_file;
  o.profile = cli.profile;
  o.domain_id = cli.domain;
  o.name = std::move(name);
  o.security_dir = cli.security_dir;
  o.test_drop_percent = cli.test_drop_percent;
  return o;
}

}  // namespace cdhd::common
