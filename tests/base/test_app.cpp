// The start-up layer (common/app.hpp): the edit distance and the "did you mean" suggestion, the
// exit codes of a parse, the deprecated spellings, the one --duration range.
#include <gtest/gtest.h>

#include <cdhd/common/app.hpp>
#include <cdhd/common/config_error.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace cdhd::common {
namespace {

int parse(App& app, std::vector<const char*> args) {
  args.insert(args.begin(), "test");
  return app.parse(static_cast<int>(args.size()), args.data());
}

TEST(EditDistance, CountsInsertionsDeletionsAndSubstitutions) {
  EXPECT_EQ(edit_distance("", ""), 0u);
  EXPECT_EQ(edit_distance("abc", ""), 3u);
  EXPECT_EQ(edit_distance("", "abc"), 3u);
  EXPECT_EQ(edit_distance("--duration", "--duration"), 0u);
  EXPECT_EQ(edit_distance("--duratoin", "--duration"), 2u);   // a swap is two substitutions
  EXPECT_EQ(edit_distance("--duraton", "--duration"), 1u);    // one deletion
  EXPECT_EQ(edit_distance("--durations", "--duration"), 1u);  // one insertion
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3u);
  // Symmetric.
  EXPECT_EQ(edit_distance("sitting", "kitten"), 3u);
}

TEST(NearestName, SuggestsOnlyWhatIsNearEnough) {
  const std::vector<std::string> names = {"--duration", "--device-name", "--domain", "--profile"};
  EXPECT_EQ(nearest_name("--duratoin", names), "--duration");
  EXPECT_EQ(nearest_name("--domian", names), "--domain");
  EXPECT_EQ(nearest_name("--profil", names), "--profile");
  // Far from every name: no suggestion rather than a wrong one.
  EXPECT_EQ(nearest_name("--stiffness", names), "");
  EXPECT_EQ(nearest_name("x", names), "");
  // A prefix of exactly one name.
  EXPECT_EQ(nearest_name("--device", names), "--device-name");
  // A prefix of two names is ambiguous.
  EXPECT_EQ(nearest_name("--d", {"--duration", "--domain"}), "");
}

TEST(DidYouMean, NamesTheNearestOptionOfTheSubcommandThatRan) {
  CLI::App app{"t"};
  double d = 0;
  CLI::App* sub = app.add_subcommand("echo", "");
  sub->add_option("--duration", d, "");
  app.add_subcommand("hz", "");
  EXPECT_THROW(app.parse(std::vector<std::string>{"--duratoin=3", "echo"}), CLI::ParseError);
  EXPECT_EQ(did_you_mean(app, {"--duratoin=3"}), "did you mean '--duration'?");
  EXPECT_EQ(did_you_mean(app, {"ehco"}), "did you mean 'echo'?");
  EXPECT_EQ(did_you_mean(app, {"--nothing-like-it"}), "");
}

TEST(AppParse, ExitCodesOfTheParse) {
  {
    App app("t", "test");
    double x = 0;
    app.cli().add_option("--stiffness", x, "");
    EXPECT_EQ(parse(app, {"--stiffness", "3"}), -1);  // go on
    EXPECT_EQ(x, 3.0);
  }
  {
    App app("t", "test");
    double x = 0;
    app.cli().add_option("--stiffness", x, "");
    testing::internal::CaptureStderr();
    EXPECT_EQ(parse(app, {"--stifness", "3"}), 2);  // a typo: 2, not CLI11's 109
    const std::string err = testing::internal::GetCapturedStderr();
    EXPECT_NE(err.find("did you mean '--stiffness'?"), std::string::npos) << err;
  }
  {
    App app("t", "test");
    double x = 0;
    app.cli().add_option("--stiffness", x, "")->check(CLI::Range(0.0, 1.0));
    testing::internal::CaptureStderr();
    EXPECT_EQ(parse(app, {"--stiffness", "3"}), 2);  // a refused value: 2, not 105
    testing::internal::GetCapturedStderr();
  }
  {
    App app("t", "test");
    testing::internal::CaptureStdout();
    EXPECT_EQ(parse(app, {"--help"}), 0);
    const std::string help = testing::internal::GetCapturedStdout();
    EXPECT_NE(help.find("Exit codes"), std::string::npos) << help;
    EXPECT_NE(help.find("5  refused by a peer"), std::string::npos) << help;
    EXPECT_NE(help.find("--log-level"), std::string::npos) << help;
  }
  {
    App app("t", "test");
    app.after_parse([] { throw ConfigError("CDHD_DOMAIN", "bad"); });
    testing::internal::CaptureStderr();
    EXPECT_EQ(parse(app, {}), 2);
    const std::string err = testing::internal::GetCapturedStderr();
    EXPECT_NE(err.find("CDHD_DOMAIN: bad"), std::string::npos) << err;
  }
}

TEST(AppParse, TheExecutablesOptionsAfterASubcommand) {
  App app("t", "test");
  double d = 0;
  app.cli().add_subcommand("hz", "")->add_option("--duration", d, "");
  EXPECT_EQ(parse(app, {"hz", "--duration", "2", "--log-level", "error"}), -1);
  EXPECT_EQ(d, 2.0);
  EXPECT_EQ(spdlog::get_level(), spdlog::level::err);
  spdlog::set_level(spdlog::level::info);
  // A name valid elsewhere but not here (no fallthrough: the parent's option after the
  // subcommand) is not answered with itself as the suggestion.
  CLI::App plain{"t"};
  std::string level;
  plain.add_option("--top", level, "");
  plain.add_subcommand("s", "");
  EXPECT_THROW(plain.parse(std::vector<std::string>{"x", "--top", "s"}), CLI::ParseError);
  EXPECT_EQ(did_you_mean(plain, {"--top"}), "");
  EXPECT_EQ(did_you_mean(plain, {"--tpo"}), "did you mean '--top'?");
}

TEST(AppParse, TheOneDurationRange) {
  for (const char* bad : {"0", "-1", "nan", "inf", "86400.5", "x"}) {
    App app("t", "test");
    app.add_duration();
    testing::internal::CaptureStderr();
    EXPECT_EQ(parse(app, {"--duration", bad}), 2) << bad;
    testing::internal::GetCapturedStderr();
  }
  App app("t", "test");
  app.add_duration();
  EXPECT_EQ(parse(app, {"--duration", "86400"}), -1);
  EXPECT_EQ(app.duration_s(), 86400.0);
}

TEST(AppParse, ADeprecatedSpellingStoresTheValueAndIsHidden) {
  App app("t", "test");
  std::optional<int> priority;
  CLI::Option* p = app.cli().add_option("--priority", priority, "");
  app.add_deprecated("--rt-priority", "--priority", priority)->excludes(p);
  std::string qos = "spec";
  app.add_deprecated_flag("--light-qos", "--stream-qos light", [&qos] { qos = "light"; });
  EXPECT_EQ(parse(app, {"--rt-priority", "7", "--light-qos"}), -1);
  EXPECT_EQ(priority, 7);
  EXPECT_EQ(qos, "light");
  // Not listed in --help, not a suggestion target.
  EXPECT_EQ(app.cli().help().find("--rt-priority"), std::string::npos);
  EXPECT_EQ(did_you_mean(app.cli(), {"--rt-priorty"}), "did you mean '--priority'?");
  // The old and the new spelling together is a conflict, not a silent pick.
  App both("t", "test");
  std::optional<int> q;
  CLI::Option* n = both.cli().add_option("--priority", q, "");
  both.add_deprecated("--rt-priority", "--priority", q)->excludes(n);
  testing::internal::CaptureStderr();
  EXPECT_EQ(parse(both, {"--rt-priority", "7", "--priority", "8"}), 2);
  testing::internal::GetCapturedStderr();
}

TEST(AppRun, ConfigErrorsAreTwoOtherErrorsOne) {
  const App app("t", "test");
  testing::internal::CaptureStderr();
  EXPECT_EQ(app.run([]() -> int { throw ConfigError("loop.rate_hz", "must be > 0"); }), 2);
  EXPECT_EQ(app.run([]() -> int { throw std::runtime_error("bus off"); }), 1);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("t: config error: loop.rate_hz: must be > 0"), std::string::npos) << err;
  EXPECT_NE(err.find("t: error: bus off"), std::string::npos) << err;
  EXPECT_EQ(app.run([] { return 4; }), 4);
}

}  // namespace
}  // namespace cdhd::common
