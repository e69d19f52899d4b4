#pragma once
// The DDS command-line options every executable of the stack shares, one spelling and one
// meaning each (docs/config.md, "Command line"): --profiles-file, --profile, --domain,
// --security, and for the nodes --device-name (topic prefix), --stream-qos, --dds-priority.
// CDHD_DOMAIN / CDHD_PROFILE are the defaults of --domain / --profile for every node (as
// ROS_DOMAIN_ID is for ROS users): a command-line value wins; an invalid value in the variable
// is a config error naming the variable (exit 2). Header-only over CLI11.

#include <CLI/CLI.hpp>
#include <cctype>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cdhd/common/app.hpp"
#include "cdhd/common/config_error.hpp"
#include "cdhd/common/dds.hpp"
#include "cdhd/common/stream_qos.hpp"
#include "cdhd/common/topics.hpp"

namespace cdhd::common {

/// The largest DDS domain id (the RTPS port mapping's, Fast DDS refuses above).
inline constexpr std::uint32_t kMaxDomainId = 232;

struct DdsCli {
  std::string profiles_file = default_profiles_file();
  std::string profile = "cdhd.participant";
  std::optional<std::uint32_t> domain;
  std::string security_dir;   // empty: no DDS Security (unless the profile has dds.sec.*)
  int test_drop_percent = 0;  // TEST ONLY: drop this share of the outgoing data messages
  /// --profile given on the command line or CDHD_PROFILE set: a config file's participant
  /// profile does not replace it (the master's dds.participant_profile).
  bool profile_chosen = false;
  /// Where --domain came from: "" (the profile's), "--domain" or "CDHD_DOMAIN".
  std::string domain_from;
  /// The --domain / --profile options (one per subcommand that has them).
  std::vector<const CLI::Option*> domain_options, profile_options;
};

/// CDHD_DOMAIN's value as a domain id; ConfigError("CDHD_DOMAIN", why) when it is not an
/// integer in [0, 232].
inline std::uint32_t parse_domain_variable(std::string_view value) {
  const auto bad = [&] {
    return ConfigError("CDHD_DOMAIN", "'" + std::string(value) +
                                          "' is not a DDS domain id (an integer in [0, " +
                                          std::to_string(kMaxDomainId) + "])");
  };
  if (value.empty() || value.size() > 3) throw bad();
  std::uint32_t id = 0;
  for (const char c : value) {
    if (std::isdigit(static_cast<unsigned char>(c)) == 0) throw bad();
    id = id * 10 + static_cast<std::uint32_t>(c - '0');
  }
  if (id > kMaxDomainId) throw bad();
  return id;
}

/// CDHD_PROFILE's value checked against the profiles file: ConfigError("CDHD_PROFILE", why)
/// when it is empty, holds white space, or names no profile of `profiles_file` (when that
/// can be read; a file that cannot be read is the participant's error, named there).
inline std::string check_profile_variable(std::string_view value,
                                          const std::string& profiles_file) {
  for (const char c : value) {
    if (std::isspace(static_cast<unsigned char>(c)) != 0) {
      throw ConfigError("CDHD_PROFILE", "'" + std::string(value) + "' holds white space");
    }
  }
  if (value.empty()) throw ConfigError("CDHD_PROFILE", "is set but empty");
  if (std::ifstream in(profiles_file); in) {
    const std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (xml.find("profile_name=\"" + std::string(value) + "\"") == std::string::npos) {
      throw ConfigError("CDHD_PROFILE", "'" + std::string(value) + "' is not a profile of " +
                                            profiles_file +
                                            " (e.g. cdhd.participant, cdhd.participant.loopback)");
    }
  }
  return std::string(value);
}

/// The environment's defaults, after the parse: CDHD_DOMAIN when --domain was not given,
/// CDHD_PROFILE when --profile was not. `env` reads a variable (nullptr: unset).
template <typename Env = decltype(&std::getenv)>
void apply_dds_environment(DdsCli& cli, bool domain_given, bool profile_given,
                           Env env = &std::getenv) {
  if (domain_given) {
    cli.domain_from = "--domain";
  } else if (const char* d = env("CDHD_DOMAIN"); d != nullptr) {
    cli.domain = parse_domain_variable(d);
    cli.domain_from = "CDHD_DOMAIN";
  }
  if (profile_given) {
    cli.profile_chosen = true;
  } else if (const char* p = env("CDHD_PROFILE"); p != nullptr) {
    cli.profile = check_profile_variable(p, cli.profiles_file);
    cli.profile_chosen = true;
  }
}

/// True when one of `options` was given.
inline bool any_given(const std::vector<const CLI::Option*>& options) {
  for (const CLI::Option* o : options) {
    if (o->count() > 0) return true;
  }
  return false;
}

/// The DDS options on `app` (on several subcommands sharing `cli` too). Without an App (below),
/// the environment is the caller's: apply_dds_environment(cli, any_given(cli.domain_options),
/// any_given(cli.profile_options)).
inline void add_dds_options(CLI::App& app, DdsCli& cli) {
  app.add_option("--profiles-file", cli.profiles_file, "Fast DDS XML profiles file")
      ->check(CLI::ExistingFile)
      ->capture_default_str();
  cli.profile_options.push_back(
      app.add_option("--profile", cli.profile,
                     "participant profile: cdhd.participant, cdhd.participant.udp, "
                     "cdhd.participant.loopback, cdhd.participant.loopback.udp (env: "
                     "CDHD_PROFILE)")
          ->capture_default_str());
  cli.domain_options.push_back(
      app.add_option("--domain", cli.domain,
                     "DDS domain id (env: CDHD_DOMAIN; default: the profile's)")
          ->check(CLI::Range(0u, kMaxDomainId)));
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

/// Applies CDHD_DOMAIN / CDHD_PROFILE to `cli` after `app`'s parse, once however many
/// subcommands share `cli`.
inline void apply_dds_environment_after_parse(App& app, DdsCli& cli) {
  app.after_parse([&cli] {
    apply_dds_environment(cli, any_given(cli.domain_options), any_given(cli.profile_options));
  });
}

/// The DDS options on the executable's command line (or on its subcommand `where`), with the
/// environment's defaults.
inline void add_dds_options(App& app, DdsCli& cli, CLI::App* where = nullptr) {
  const bool first = cli.domain_options.empty();
  add_dds_options(where != nullptr ? *where : app.cli(), cli);
  if (first) apply_dds_environment_after_parse(app, cli);
}

/// --device-name NAME (the topic prefix), with the deprecated spelling --device (every
/// executable but cdhd-master, where --device is the device URI). T: std::string or
/// std::optional<std::string>.
template <typename T>
CLI::Option* add_device_name(App& app, T& name,
                             const std::string& what = "device name (topic prefix)",
                             CLI::App* where = nullptr) {
  CLI::Option* o = (where != nullptr ? *where : app.cli()).add_option("--device-name", name, what);
  app.add_deprecated("--device", "--device-name", name, where)->excludes(o);
  return o;
}

/// --stream-qos {spec,light}: the QoS of the 1 kHz streams (stream_qos() below; every peer of
/// a stream must use the same), with the deprecated flag --light-qos.
inline CLI::Option* add_stream_qos(App& app, std::string& qos) {
  CLI::Option* o =
      app.cli()
          .add_option("--stream-qos", qos,
                      "1 kHz stream QoS: spec (the cdhd.stream profiles: DDS deadline and "
                      "liveliness) or light (the cdhd.stream.light profiles, deadline counted "
                      "by the reader; every peer must use the same)")
          ->check(CLI::IsMember({"spec", "light"}));
  app.add_deprecated_flag("--light-qos", "--stream-qos light", [&qos] { qos = "light"; });
  return o;
}

/// --dds-priority N: SCHED_FIFO of the node's DDS threads, 0..98. T: int or std::optional<int>.
template <typename T>
CLI::Option* add_dds_priority(App& app, T& priority) {
  return app.cli()
      .add_option("--dds-priority", priority,
                  "SCHED_FIFO priority of every DDS thread (Fast DDS's, the publisher threads), "
                  "below the loop's --priority when that is SCHED_FIFO; 0: normal scheduling "
                  "(config: realtime.dds_priority)")
      ->check(CLI::Range(0, 98));
}

/// "spec" or "light" (the --stream-qos value; also YAML dds.stream_qos).
[[nodiscard]] inline bool is_light_stream_qos(std::string_view value) {
  return value == "light";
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
