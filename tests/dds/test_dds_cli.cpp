// The DDS options of the start-up layer (common/dds_cli.hpp): CDHD_DOMAIN / CDHD_PROFILE as the
// defaults of --domain / --profile (a command-line value wins, a bad value names the variable),
// the deprecated --device / --light-qos spellings, the one light/spec stream QoS rule.
#include <gtest/gtest.h>

#include <cdhd/common/app.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/topics.hpp>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace cdhd::common {
namespace {

/// An environment of its own (the process's is left alone).
struct FakeEnv {
  std::map<std::string, std::string> vars;
  const char* operator()(const char* name) const {
    const auto it = vars.find(name);
    return it == vars.end() ? nullptr : it->second.c_str();
  }
};

std::string config_error_field(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "";
}

TEST(DomainVariable, AcceptsOnlyADomainId) {
  EXPECT_EQ(parse_domain_variable("0"), 0u);
  EXPECT_EQ(parse_domain_variable("42"), 42u);
  EXPECT_EQ(parse_domain_variable("232"), 232u);
  for (const char* bad : {"", "233", "-1", "4x", " 4", "1e2", "0x10", "99999999999"}) {
    EXPECT_EQ(config_error_field([&] { (void)parse_domain_variable(bad); }), "CDHD_DOMAIN")
        << "'" << bad << "'";
  }
}

TEST(ProfileVariable, MustNameAProfileOfTheFile) {
  const std::string file = default_profiles_file();
  EXPECT_EQ(check_profile_variable("cdhd.participant.loopback", file), "cdhd.participant.loopback");
  for (const char* bad : {"", "cdhd.participant.lopback", "two words"}) {
    EXPECT_EQ(config_error_field([&] { (void)check_profile_variable(bad, file); }), "CDHD_PROFILE")
        << "'" << bad << "'";
  }
}

TEST(DdsEnvironment, IsTheDefaultAndTheCommandLineWins) {
  FakeEnv env{{{"CDHD_DOMAIN", "17"}, {"CDHD_PROFILE", "cdhd.participant.loopback"}}};
  {
    DdsCli cli;
    apply_dds_environment(cli, false, false, env);
    EXPECT_EQ(cli.domain, 17u);
    EXPECT_EQ(cli.domain_from, "CDHD_DOMAIN");
    EXPECT_EQ(cli.profile, "cdhd.participant.loopback");
    EXPECT_TRUE(cli.profile_chosen);  // a config file's participant profile must not replace it
  }
  {
    DdsCli cli;
    cli.domain = 5;  // --domain 5
    cli.profile = "cdhd.participant.udp";
    apply_dds_environment(cli, true, true, env);
    EXPECT_EQ(cli.domain, 5u);
    EXPECT_EQ(cli.domain_from, "--domain");
    EXPECT_EQ(cli.profile, "cdhd.participant.udp");
  }
  {
    DdsCli cli;
    apply_dds_environment(cli, false, false, FakeEnv{});
    EXPECT_FALSE(cli.domain.has_value());
    EXPECT_FALSE(cli.profile_chosen);
    EXPECT_EQ(cli.profile, "cdhd.participant");
  }
  // A bad value in the variable is an error naming the variable.
  DdsCli cli;
  EXPECT_EQ(config_error_field([&] {
              apply_dds_environment(cli, false, false, FakeEnv{{{"CDHD_DOMAIN", "abc"}}});
            }),
            "CDHD_DOMAIN");
}

int parse(App& app, std::vector<const char*> args) {
  args.insert(args.begin(), "test");
  return app.parse(static_cast<int>(args.size()), args.data());
}

TEST(DdsOptions, SharedBySubcommandsTheGivenOneCounts) {
  // Two subcommands share one DdsCli (as cdhd-topic's do): --domain given to the one that ran
  // is not overridden by the environment because the other one's option was not given.
  App app("t", "test");
  DdsCli cli;
  CLI::App* list = app.cli().add_subcommand("list", "");
  CLI::App* state = app.cli().add_subcommand("state", "");
  add_dds_options(app, cli, list);
  add_dds_options(app, cli, state);
  ASSERT_EQ(cli.domain_options.size(), 2u);
  EXPECT_EQ(parse(app, {"list", "--domain", "9"}), -1);
  EXPECT_TRUE(any_given(cli.domain_options));
  EXPECT_EQ(cli.domain, 9u);
  EXPECT_EQ(cli.domain_from, "--domain");
}

TEST(DdsOptions, DeprecatedDeviceAndLightQosStillWork) {
  App app("t", "test");
  std::string device = "cdhd", qos = "spec";
  add_device_name(app, device);
  add_stream_qos(app, qos);
  EXPECT_EQ(parse(app, {"--device", "dev1", "--light-qos"}), -1);
  EXPECT_EQ(device, "dev1");
  EXPECT_EQ(qos, "light");
  App typo("t", "test");
  std::string q2 = "spec";
  add_stream_qos(typo, q2);
  testing::internal::CaptureStderr();
  EXPECT_EQ(parse(typo, {"--stream-qos", "lite"}), 2);  // not a member
  testing::internal::GetCapturedStderr();
}

TEST(StreamQos, LightCarriesTheReaderDeadlineSpecTheProfiles) {
  const StreamQos light = stream_qos(true, topics::kMeasuredCp);
  EXPECT_EQ(light.writer_profile, topics::kLightStreamWriterProfile);
  EXPECT_EQ(light.reader_profile, topics::kLightStreamReaderProfile);
  EXPECT_EQ(light.reader_options<cdhd::PoseGrasp>().deadline, topics::kStreamDeadline);
  const StreamQos spec = stream_qos(false, topics::kServoCf);
  EXPECT_EQ(spec.writer_profile, topics::kServoCf.writer_profile);
  EXPECT_EQ(spec.reader_profile, topics::kServoCf.reader_profile);
  EXPECT_EQ(spec.reader_options<cdhd::PoseGrasp>().deadline.count(), 0);
  // The options a caller already set are kept.
  ReaderOptions<cdhd::PoseGrasp> o;
  o.queue_depth = 4;
  EXPECT_EQ(light.reader_options(o).queue_depth, 4u);
}

}  // namespace
}  // namespace cdhd::common
