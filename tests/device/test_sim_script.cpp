// The simulated device's scripted operator session (motion: script): minimum-jerk between
// waypoints (checked against the closed-form profile and finite differences, not against
// the implementation), buttons switching at the waypoint times, and config errors naming
// the field.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "cdhd/device/model.hpp"
#include "cdhd/device/sim_device.hpp"
#include "model_fixtures.hpp"

namespace cdhd::device {
namespace {

using testing::kDeg;

Geometry default_geometry() {
  return testing::load("default.yaml");
}

Vec7 offset(double x, double y, double z, double rx_deg, double ry_deg, double rz_deg,
            double rho_deg) {
  Vec7 v;
  v << x, y, z, rx_deg * kDeg, ry_deg * kDeg, rz_deg * kDeg, rho_deg * kDeg;
  return v;
}

/// An operator session in the shape of the system's: approach, press, slide, pinch, clutch.
SimDeviceConfig session() {
  SimDeviceConfig c;
  c.motion = SimMotion::kScript;
  c.script = {
      {0.5, offset(0, 0, 0, 0, 0, 0, 0), kButtonPresence},
      {1.5, offset(0, 0, -15, 0, 0, 0, 0), kButtonPresence},
      {2.0, offset(0, 0, -18, 0, 0, 0, 0), kButtonPresence},
      {3.5, offset(20, 5, -18, 2, -3, 5, 0), kButtonPresence},
      {4.0, offset(20, 5, -10, 2, -3, 5, -7), kButtonPresence},
      {5.0, offset(0, 0, 0, 0, 0, 0, 0), kButtonPresence | kButtonClutch},
      {6.0, offset(0, 0, 0, 0, 0, 0, 0), kButtonPresence},
  };
  return c;
}

double seconds_ns(double s) {
  return std::round(s * 1e9);
}

TEST(SimScriptTest, PassesEveryWaypointAtItsTimeAndHoldsOutside) {
  const Geometry g = default_geometry();
  const SimDeviceConfig cfg = session();
  SimDevice dev(g, cfg);
  const Vec7 centre = centre_pose(g);
  for (const SimWaypoint& w : cfg.script) {
    EXPECT_LT((dev.scripted_pose(w.at_s) - (centre + w.offset)).norm(), 1e-9) << "t " << w.at_s;
  }
  // Before the first waypoint: at the first; after the last: at the last.
  EXPECT_LT((dev.scripted_pose(0.0) - (centre + cfg.script.front().offset)).norm(), 1e-12);
  EXPECT_LT((dev.scripted_pose(100.0) - (centre + cfg.script.back().offset)).norm(), 1e-12);
}

TEST(SimScriptTest, SegmentsFollowTheMinimumJerkProfile) {
  // Between two waypoints, the path is a straight line in pose space, never overshooting its
  // ends, with the closed-form minimum-jerk speed: peak 15/8 Δ/T at mid-segment.
  const Geometry g = default_geometry();
  const SimDeviceConfig cfg = session();
  SimDevice dev(g, cfg);
  const double h = 1e-6;
  for (std::size_t i = 1; i < cfg.script.size(); ++i) {
    const SimWaypoint& a = cfg.script[i - 1];
    const SimWaypoint& b = cfg.script[i];
    const double T = b.at_s - a.at_s;
    const Vec7 delta = b.offset - a.offset;
    const double tm = 0.5 * (a.at_s + b.at_s);
    const Vec7 v_mid = (dev.scripted_pose(tm + h) - dev.scripted_pose(tm - h)) / (2 * h);
    EXPECT_LT((v_mid - 1.875 * delta / T).norm(), 1e-5 * (1.0 + delta.norm())) << "segment " << i;
    for (int k = 0; k <= 50; ++k) {
      const double t = a.at_s + T * k / 50.0;
      const Vec7 p = dev.scripted_pose(t) - centre_pose(g);
      for (int j = 0; j < 7; ++j) {
        EXPECT_GE(p[j], std::min(a.offset[j], b.offset[j]) - 1e-9);
        EXPECT_LE(p[j], std::max(a.offset[j], b.offset[j]) + 1e-9);
      }
    }
  }
}

TEST(SimScriptTest, VelocityIsContinuousThroughTheWaypoints) {
  // Finite-difference velocity on a 1 ms grid (the loop's sampling): consecutive velocities
  // differ by at most the profile's peak acceleration (10/√3 Δ/T²) times the step, in the
  // segments and across every waypoint, where the velocity is zero from both sides.
  const Geometry g = default_geometry();
  const SimDeviceConfig cfg = session();
  SimDevice dev(g, cfg);
  double max_accel = 0.0;  // per unit of the pose vector, over the whole script
  for (std::size_t i = 1; i < cfg.script.size(); ++i) {
    const double T = cfg.script[i].at_s - cfg.script[i - 1].at_s;
    max_accel =
        std::max(max_accel, 10.0 / std::sqrt(3.0) *
                                (cfg.script[i].offset - cfg.script[i - 1].offset).norm() / (T * T));
  }
  const double dt = 1e-3;
  Vec7 v_prev = Vec7::Zero();
  bool have_prev = false;
  double worst = 0.0;
  for (double t = 0.0; t < 7.0; t += dt) {
    const Vec7 v = (dev.scripted_pose(t + dt) - dev.scripted_pose(t)) / dt;
    if (have_prev) worst = std::max(worst, (v - v_prev).norm() / dt);
    v_prev = v;
    have_prev = true;
  }
  EXPECT_LE(worst, max_accel * 1.01 + 1e-6);
  EXPECT_GT(worst, 0.5 * max_accel);  // the check sees the motion at all
  const double h = 1e-7;
  for (const SimWaypoint& w : cfg.script) {
    const Vec7 before = (dev.scripted_pose(w.at_s) - dev.scripted_pose(w.at_s - h)) / h;
    const Vec7 after = (dev.scripted_pose(w.at_s + h) - dev.scripted_pose(w.at_s)) / h;
    EXPECT_LT(before.norm(), 1e-3) << "t " << w.at_s;
    EXPECT_LT(after.norm(), 1e-3) << "t " << w.at_s;
  }
}

TEST(SimScriptTest, ButtonsSwitchAtTheWaypointTimes) {
  const Geometry g = default_geometry();
  SimDeviceConfig cfg = session();
  cfg.buttons = kButtonNone;  // before the first waypoint: the section's buttons
  SimDevice dev(g, cfg);
  dev.configure();
  EncoderSample s;
  const std::int64_t t0 = 1000000000;
  ASSERT_EQ(dev.read(t0, s), DeviceResult::kOk);
  EXPECT_EQ(s.buttons, kButtonNone);
  const auto at = [&](double t) {
    (void)dev.read(t0 + static_cast<std::int64_t>(seconds_ns(t)), s);
    return s.buttons;
  };
  EXPECT_EQ(at(0.499), kButtonNone);
  EXPECT_EQ(at(0.5), kButtonPresence);
  EXPECT_EQ(at(4.999), kButtonPresence);
  EXPECT_EQ(at(5.0), kButtonPresence | kButtonClutch);
  EXPECT_EQ(at(5.999), kButtonPresence | kButtonClutch);
  EXPECT_EQ(at(6.0), kButtonPresence);
  EXPECT_EQ(at(60.0), kButtonPresence);
  // The pose read is the scripted one at the same time.
  EXPECT_LT((dev.true_pose() - dev.scripted_pose(60.0)).norm(), 1e-12);
  dev.set_buttons(kButtonClutch);  // a test's override wins over the script
  EXPECT_EQ(at(61.0), kButtonClutch);
}

// --- Config ---

SimDeviceConfig parse(const std::string& yaml) {
  return parse_sim_config(YAML::Load(yaml));
}

std::string error_field(const std::string& yaml) {
  try {
    (void)make_sim_device(YAML::Load(yaml), default_geometry());
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "<no error>";
}

TEST(SimScriptTest, ConfigReadsWaypointsInFileUnitsAndInheritsButtons) {
  const SimDeviceConfig c = parse(
      "motion: script\n"
      "presence: false\n"
      "script:\n"
      "  - {at_s: 0.5, offset: [1, 2, 3, 90, 0, 0, 5]}\n"
      "  - {at_s: 1.0, offset: [0, 0, 0, 0, 0, 0, 0], presence: true}\n"
      "  - {at_s: 2.0, offset: [0, 0, 0, 0, 0, 0, 0], clutch: true}\n"
      "  - {at_s: 3.0, offset: [0, 0, 0, 0, 0, 0, 0], clutch: false}\n");
  EXPECT_EQ(c.motion, SimMotion::kScript);
  ASSERT_EQ(c.script.size(), 4u);
  EXPECT_DOUBLE_EQ(c.script[0].at_s, 0.5);
  EXPECT_DOUBLE_EQ(c.script[0].offset[2], 3.0);
  EXPECT_NEAR(c.script[0].offset[3], std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(c.script[0].offset[6], 5 * kDeg, 1e-12);
  EXPECT_EQ(c.script[0].buttons, kButtonNone);
  EXPECT_EQ(c.script[1].buttons, kButtonPresence);
  EXPECT_EQ(c.script[2].buttons, kButtonPresence | kButtonClutch);
  EXPECT_EQ(c.script[3].buttons, kButtonPresence);
}

TEST(SimScriptTest, ConfigErrorsNameTheField) {
  const std::string two = "  - {at_s: 0, offset: [0, 0, 0, 0, 0, 0, 0]}\n";
  EXPECT_EQ(error_field("motion: script\nscript:\n" + two +
                        "  - {at_s: 1, offset: [0, 0, -5, 0, 0, 0, 0]}\n"),
            "<no error>");
  EXPECT_EQ(error_field("motion: script"), "device.sim.script");
  EXPECT_EQ(error_field("motion: script\nscript:\n" + two), "device.sim.script");  // one only
  EXPECT_EQ(error_field("motion: hold\nscript:\n" + two + two), "device.sim.script");
  EXPECT_EQ(error_field("motion: script\nscript:\n" + two + two), "device.sim.script[1].at_s");
  EXPECT_EQ(error_field("motion: script\nscript:\n" + two + "  - {at_s: 1, offset: [0, 0, 0]}\n"),
            "device.sim.script[1].offset");
  EXPECT_EQ(
      error_field("motion: script\nscript:\n" + two + "  - {offset: [0, 0, 0, 0, 0, 0, 0]}\n"),
      "device.sim.script[1].at_s");
  EXPECT_EQ(error_field("motion: script\nscript:\n" + two +
                        "  - {at_s: 1, offset: [0, 0, 0, 0, 0, 0, 0], clutch: maybe}\n"),
            "device.sim.script[1].clutch");
  EXPECT_EQ(error_field("motion: script\nscript:\n" + two +
                        "  - {at_s: 1, offset: [0, 0, 0, 0, 0, 0, 0], grip: true}\n"),
            "device.sim.script[1].grip");
  EXPECT_EQ(error_field("motion: script\nscript:\n" + two +
                        "  - {at_s: 1, offset: [0, 0, 0, 0, 0, 0, 500]}\n"),
            "device.sim.script[1].offset[6]");  // ρ beyond its range
  // A grasp the hand cannot make: ρ = centre + offset below 0 (the centre's ρ is > 0).
  EXPECT_EQ(error_field("motion: script\nscript:\n" + two +
                        "  - {at_s: 1, offset: [0, 0, 0, 0, 0, 0, -89]}\n"),
            "device.sim.script[1].offset");
}

TEST(SimScriptTest, ConstructorRefusesBadScripts) {
  const Geometry g = default_geometry();
  SimDeviceConfig c = session();
  c.script[3].at_s = c.script[2].at_s;
  try {
    SimDevice dev(g, c);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "sim.script[3].at_s");
  }
  c = session();
  c.script[2].offset[4] = std::nan("");
  try {
    SimDevice dev(g, c);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "sim.script[2].offset.theta_y");
  }
}

TEST(SimScriptTest, ARepeatedSessionReturnsToTheFirstWaypointAndStartsAgain) {
  const Geometry g = default_geometry();
  SimDeviceConfig cfg = session();
  cfg.script_repeat_s = 8.0;  // the last waypoint at 6 s: back to the first from 6 to 8 s
  cfg.script.back().offset = offset(5, -5, -5, 0, 0, 0, -3);  // somewhere else than the first
  SimDevice dev(g, cfg);
  const Vec7 first = cfg.script.front().offset, last = cfg.script.back().offset;
  const Vec7 centre = centre_pose(g);
  // The return: minimum jerk from the last waypoint to the first over [6, 8] s, its
  // closed-form mid-point halfway, zero velocity at both ends (finite differences).
  EXPECT_LT((dev.scripted_pose(6.0) - (centre + last)).norm(), 1e-9);
  EXPECT_LT((dev.scripted_pose(7.0) - (centre + 0.5 * (first + last))).norm(), 1e-9);
  const double h = 1e-5;
  EXPECT_LT((dev.scripted_pose(8.0 - h) - dev.scripted_pose(8.0 - 2 * h)).norm() / h, 1e-3);
  // Then every waypoint again, one period later, with its buttons.
  for (int k = 1; k <= 3; ++k) {
    for (const SimWaypoint& w : cfg.script) {
      const double t = w.at_s + k * cfg.script_repeat_s;
      EXPECT_LT((dev.scripted_pose(t) - dev.scripted_pose(w.at_s)).norm(), 1e-9) << "t " << t;
      EXPECT_EQ(dev.scripted_buttons(t), w.buttons) << "t " << t;
    }
  }
  // Continuous across the wrap (no jump at 8 s).
  EXPECT_LT((dev.scripted_pose(8.0 + h) - dev.scripted_pose(8.0 - h)).norm(), 1e-6);
  // 0 (the default) holds the last waypoint; a period not after the last waypoint is refused.
  cfg.script_repeat_s = 0.0;
  EXPECT_LT((SimDevice(g, cfg).scripted_pose(100.0) - (centre + last)).norm(), 1e-12);
  cfg.script_repeat_s = 5.0;
  try {
    SimDevice bad(g, cfg);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "sim.script_repeat_s");
  }
  EXPECT_DOUBLE_EQ(parse("motion: script\nscript_repeat_s: 21\nscript:\n"
                         "  - {at_s: 0, offset: [0, 0, 0, 0, 0, 0, 0]}\n"
                         "  - {at_s: 1, offset: [0, 0, -5, 0, 0, 0, 0]}\n")
                       .script_repeat_s,
                   21.0);
  EXPECT_EQ(error_field("motion: script\nscript_repeat_s: -1\nscript:\n"
                        "  - {at_s: 0, offset: [0, 0, 0, 0, 0, 0, 0]}\n"
                        "  - {at_s: 1, offset: [0, 0, -5, 0, 0, 0, 0]}\n"),
            "device.sim.script_repeat_s");
}

}  // namespace
}  // namespace cdhd::device
