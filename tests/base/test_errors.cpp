// The typed error family and the value checks (common/errors.hpp): what each error names, the
// exit code common::App maps it to, and the checks' boundaries (NaN and +-inf refused, lo and
// hi of require_range both allowed, the field in the message).
#include <gtest/gtest.h>

#include <cdhd/common/app.hpp>
#include <cdhd/common/errors.hpp>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>

namespace cdhd::common {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTiny = std::numeric_limits<double>::denorm_min();

// The ConfigError of `check`, or a failure naming what did not throw.
ConfigError error_of(const std::function<void()>& check) {
  try {
    check();
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError";
  return ConfigError("", "");
}

TEST(Errors, EachNamesItsSubject) {
  const ConfigError c("loop.rate_hz", "must be > 0");
  EXPECT_STREQ(c.what(), "loop.rate_hz: must be > 0");
  EXPECT_EQ(c.field(), "loop.rate_hz");
  EXPECT_EQ(c.reason(), "must be > 0");

  const DeviceError d("can:socketcan:can0", "drive 2 in FAULT");
  EXPECT_STREQ(d.what(), "can:socketcan:can0: drive 2 in FAULT");
  EXPECT_EQ(d.object(), "can:socketcan:can0");

  const BusError node("can0", 3, "SDO timeout");
  EXPECT_STREQ(node.what(), "can0 node 3: SDO timeout");
  EXPECT_EQ(node.bus(), "can0");
  EXPECT_EQ(node.node_id(), 3);
  const BusError bus("can0", "bus off");
  EXPECT_STREQ(bus.what(), "can0: bus off");
  EXPECT_FALSE(bus.node_id().has_value());

  const DdsError topic("DDS topic 'dev/servo_cf'", "cannot create it");
  EXPECT_STREQ(topic.what(), "DDS topic 'dev/servo_cf': cannot create it");
  EXPECT_EQ(topic.entity(), "DDS topic 'dev/servo_cf'");
  // A message that already names its entity is kept as it is.
  EXPECT_STREQ(DdsError("cannot create DataWriter for topic 't'").what(),
               "cannot create DataWriter for topic 't'");
}

TEST(Errors, CallersCatchingRuntimeErrorStillCatchThem) {
  // Code that catches std::runtime_error (or Error) keeps catching every member.
  EXPECT_THROW(throw ConfigError("f", "r"), std::runtime_error);
  EXPECT_THROW(throw DeviceError("sim", "r"), std::runtime_error);
  EXPECT_THROW(throw BusError("can0", 1, "r"), std::runtime_error);
  EXPECT_THROW(throw DdsError("t", "r"), std::runtime_error);
  EXPECT_THROW(throw DeviceError("sim", "r"), Error);
  EXPECT_THROW(throw BusError("can0", "r"), Error);
}

TEST(Errors, AppMapsAConfigErrorToTwoAndTheOthersToOne) {
  const App app("t", "test");
  testing::internal::CaptureStderr();
  EXPECT_EQ(app.run([]() -> int { throw ConfigError("sources[1].gain", "must be >= 0"); }), 2);
  // A ConfigError from a check helper, as the nodes' validate() throws it.
  EXPECT_EQ(app.run([]() -> int {
    require_positive("loop.rate_hz", 0.0);
    return 0;
  }),
            2);
  EXPECT_EQ(app.run([]() -> int { throw DeviceError("sim", "joint[3] over its limit"); }), 1);
  EXPECT_EQ(app.run([]() -> int { throw BusError("can0", 4, "no heartbeat"); }), 1);
  EXPECT_EQ(app.run([]() -> int { throw DdsError("DDS topic 'x'", "cannot create it"); }), 1);
  EXPECT_EQ(app.run([]() -> int { throw Error("cdhd-echo", "cannot start"); }), 1);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("t: config error: sources[1].gain: must be >= 0"), std::string::npos) << err;
  EXPECT_NE(err.find("t: config error: loop.rate_hz: "), std::string::npos) << err;
  EXPECT_NE(err.find("t: error: sim: joint[3] over its limit"), std::string::npos) << err;
  EXPECT_NE(err.find("t: error: can0 node 4: no heartbeat"), std::string::npos) << err;
  // A config error found after the parse (an after_parse check) is exit 2 as well.
  App parsed("t", "test");
  parsed.after_parse([] { require_range("--cpu", 9.0, -1.0, 1.0); });
  const char* argv[] = {"t"};
  testing::internal::CaptureStderr();
  EXPECT_EQ(parsed.parse(1, argv), 2);
  EXPECT_NE(testing::internal::GetCapturedStderr().find("--cpu"), std::string::npos);
}

TEST(RequireFinite, RefusesNaNAndInfinitiesNamingTheField) {
  EXPECT_NO_THROW(require_finite("a.b", 0.0));
  EXPECT_NO_THROW(require_finite("a.b", -1e300));
  EXPECT_NO_THROW(require_finite("a.b", std::numeric_limits<double>::max()));
  for (const double bad : {kNaN, kInf, -kInf}) {
    const ConfigError e = error_of([&] { require_finite("anchors.Q2[0]", bad); });
    EXPECT_EQ(e.field(), "anchors.Q2[0]") << bad;
    EXPECT_NE(std::string(e.what()).find("anchors.Q2[0]"), std::string::npos) << e.what();
  }
}

TEST(RequirePositive, ZeroIsRefusedTheSmallestPositiveIsNot) {
  EXPECT_NO_THROW(require_positive("x", kTiny));
  EXPECT_NO_THROW(require_positive("x", 1e300));
  for (const double bad : {0.0, -0.0, -kTiny, -1.0, kNaN, kInf, -kInf}) {
    EXPECT_EQ(error_of([&] { require_positive("sources[0].max_force_n", bad); }).field(),
              "sources[0].max_force_n")
        << bad;
  }
  EXPECT_NE(error_of([] { require_positive("x", -2.5); }).reason().find("-2.5"), std::string::npos)
      << "the reason shows the value";
}

TEST(RequireNonNegative, ZeroIsAllowedBelowZeroIsNot) {
  EXPECT_NO_THROW(require_non_negative("x", 0.0));
  EXPECT_NO_THROW(require_non_negative("x", -0.0));
  EXPECT_NO_THROW(require_non_negative("x", kTiny));
  for (const double bad : {-kTiny, -1.0, kNaN, kInf, -kInf}) {
    EXPECT_EQ(error_of([&] { require_non_negative("loop.fault_hold_s", bad); }).field(),
              "loop.fault_hold_s")
        << bad;
  }
}

TEST(RequireRange, BothEndsAreAllowedTheNextNumbersOutsideAreNot) {
  const double lo = 100.0;
  const double hi = 10000.0;
  EXPECT_NO_THROW(require_range("loop.rate_hz", lo, lo, hi));
  EXPECT_NO_THROW(require_range("loop.rate_hz", hi, lo, hi));
  EXPECT_NO_THROW(require_range("loop.rate_hz", 1000.0, lo, hi));
  for (const double bad : {std::nextafter(lo, -kInf), std::nextafter(hi, kInf), -lo, kNaN}) {
    const ConfigError e = error_of([&] { require_range("loop.rate_hz", bad, lo, hi); });
    EXPECT_EQ(e.field(), "loop.rate_hz") << bad;
    EXPECT_NE(e.reason().find("[100, 10000]"), std::string::npos) << e.reason();
  }
  // Infinite bounds do not let an infinite value through: the value must be finite.
  EXPECT_NO_THROW(require_range("x", 1e300, -kInf, kInf));
  error_of([] { require_range("x", kInf, -kInf, kInf); });
  error_of([] { require_range("x", -kInf, -kInf, kInf); });
  // A degenerate range holds its one value.
  EXPECT_NO_THROW(require_range("x", 2.0, 2.0, 2.0));
  error_of([] { require_range("x", 2.0, 3.0, 1.0); });  // lo > hi holds nothing
}

}  // namespace
}  // namespace cdhd::common
