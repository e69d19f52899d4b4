// The version every binary prints is the one project(cdhd VERSION ...) declares.
#include <gtest/gtest.h>

#include <cdhd/common/version.hpp>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

namespace {

std::string cmake_project_version() {
  std::ifstream in(std::string(CDHD_SOURCE_DIR) + "/CMakeLists.txt");
  std::stringstream text;
  text << in.rdbuf();
  std::smatch m;
  const std::string s = text.str();
  if (!std::regex_search(s, m, std::regex(R"(project\(cdhd VERSION ([0-9]+\.[0-9]+\.[0-9]+))")))
    return {};
  return m[1];
}

TEST(Version, IsTheProjectVersion) {
  const std::string declared = cmake_project_version();
  ASSERT_FALSE(declared.empty()) << "no project(cdhd VERSION x.y.z) in CMakeLists.txt";
  EXPECT_EQ(std::string(cdhd::common::version()), declared);
  EXPECT_EQ(std::to_string(CDHD_VERSION_MAJOR) + "." + std::to_string(CDHD_VERSION_MINOR) + "." +
                std::to_string(CDHD_VERSION_PATCH),
            declared);
}

TEST(Version, LineAndFlag) {
  EXPECT_EQ(cdhd::common::version_line("cdhd-x"), "cdhd-x " + cmake_project_version());
  char prog[] = "prog", other[] = "--benchmark_filter=x", flag[] = "--version";
  char* without[] = {prog, other};
  EXPECT_FALSE(cdhd::common::print_version_if_asked(2, without, "prog"));
  char* with[] = {prog, other, flag};
  testing::internal::CaptureStdout();
  EXPECT_TRUE(cdhd::common::print_version_if_asked(3, with, "prog"));
  EXPECT_EQ(testing::internal::GetCapturedStdout(), "prog " + cmake_project_version() + "\n");
}

TEST(Version, Cli11Flag) {
  CLI::App app{"t"};
  cdhd::common::add_version_flag(app, "tool");
  const char* argv[] = {"tool", "--version"};
  try {
    app.parse(2, argv);
    FAIL() << "--version did not stop the parse";
  } catch (const CLI::CallForVersion& e) {
    testing::internal::CaptureStdout();
    EXPECT_EQ(app.exit(e), 0);
    EXPECT_EQ(testing::internal::GetCapturedStdout(), "tool " + cmake_project_version() + "\n");
  }
}

}  // namespace
