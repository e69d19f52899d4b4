// "Did you mean" (common/nearest_name.hpp): the one nearest-name search behind the command
// line's and the config files' suggestions (their own thresholds: tests/base/test_app.cpp,
// test_yaml_binding.cpp), with the number of edits the caller's.
#include <gtest/gtest.h>

#include <cdhd/common/nearest_name.hpp>
#include <string>
#include <vector>

namespace cdhd::common {
namespace {

const std::vector<std::string> kKeys = {"rate_hz", "backend", "geometry", "max_force_n"};

TEST(NearestWithin, SuggestsTheNameOneLetterAway) {
  EXPECT_EQ(nearest_within("bakend", kKeys, 1), "backend");     // a letter dropped
  EXPECT_EQ(nearest_within("geomelry", kKeys, 1), "geometry");  // a letter changed
  EXPECT_EQ(nearest_within("rate_hzz", kKeys, 1), "rate_hz");   // a letter added
}

TEST(NearestWithin, SuggestsNothingForAnUnrelatedWord) {
  EXPECT_EQ(nearest_within("stiffness", kKeys, 2), "");
  EXPECT_EQ(nearest_within("", kKeys, 2), "");
  EXPECT_EQ(nearest_within("backend", {}, 2), "");
}

TEST(NearestWithin, TheThresholdIsTheCallersLimit) {
  // Two edits away: suggested within 2, not within 1.
  EXPECT_EQ(nearest_within("bakcend", kKeys, 2), "backend");
  EXPECT_EQ(nearest_within("bakcend", kKeys, 1), "");
  // Of two names equally near, the first.
  EXPECT_EQ(nearest_within("ab", {"ax", "xb"}, 1), "ax");
}

}  // namespace
}  // namespace cdhd::common
