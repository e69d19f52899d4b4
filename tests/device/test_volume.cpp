// Octahedron ray volume on sets with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>
#include <utility>

#include "cdhd/device/workspace.hpp"
#include "error_subject.hpp"

using cdhd::device::Vec3;
using cdhd::device::Vec7;
namespace dev = cdhd::device;

namespace {
dev::VolumeOptions big_box_options() {
  dev::VolumeOptions o;
  o.box_min = Vec3::Constant(-1000.0);
  o.box_max = Vec3::Constant(1000.0);
  return o;
}
}  // namespace

TEST(Octahedron, CountsOrientationAndExactVolume) {
  for (int n : {1, 2, 5, 8}) {
    const auto o = dev::subdivided_octahedron(n);
    EXPECT_EQ(o.vertices.size(), static_cast<std::size_t>(4 * n * n + 2));
    EXPECT_EQ(o.triangles.size(), static_cast<std::size_t>(8 * n * n));
    double v = 0.0;
    std::set<std::pair<int, int>> edges;
    for (const auto& t : o.triangles) {
      const double triple = o.vertices[t[0]].cross(o.vertices[t[1]]).dot(o.vertices[t[2]]);
      EXPECT_GT(triple, 0.0);
      v += triple / 6.0;
      for (int e = 0; e < 3; ++e) {
        // Every directed edge appears once in a closed, consistently oriented surface.
        EXPECT_TRUE(edges.insert({t[e], t[(e + 1) % 3]}).second);
      }
    }
    for (const auto& e : edges) EXPECT_EQ(edges.count({e.second, e.first}), 1u);
    for (const auto& u : o.vertices) EXPECT_NEAR(u.lpNorm<1>(), 1.0, 1e-12);
    EXPECT_NEAR(v, 4.0 / 3.0, 1e-12);  // the unit octahedron itself
  }
}

TEST(RayMarch, BisectionFindsASharpBoundaryWithinTolerance) {
  const double edge = 123.456;
  for (double tol : {2.0, 0.5, 1e-3}) {
    for (int samples : {1, 7, 16}) {
      const auto m = dev::march_ray([&](double s) { return s < edge; }, 500.0, {tol, samples});
      EXPECT_LE(std::abs(m.exit - edge), 0.5 * tol + 1e-12) << tol << " " << samples;
      EXPECT_LT(m.inside, edge);
      EXPECT_FALSE(m.gap);
      EXPECT_FALSE(m.reached_limit);
    }
  }
}

TEST(RayMarch, InsideUpToTheLimitIsReportedAsSuch) {
  const auto m = dev::march_ray([](double) { return true; }, 300.0, {0.5, 8});
  EXPECT_TRUE(m.reached_limit);
  EXPECT_DOUBLE_EQ(m.exit, 300.0);
  EXPECT_EQ(m.evaluations, 8);
}

TEST(RayMarch, GapBeyondTheFirstExitIsDetected) {
  // Inside on [0, 100) and again on [200, 260): not star-shaped along this ray.
  const auto m = dev::march_ray([](double s) { return s < 100.0 || (s >= 200.0 && s < 260.0); },
                                400.0, {0.5, 16});
  EXPECT_NEAR(m.exit, 100.0, 0.25);
  EXPECT_TRUE(m.gap);
  EXPECT_GE(m.reentry, 200.0);
  EXPECT_LT(m.reentry, 260.0);
}

TEST(StarVolume, SphereWithinOnePercentAtDefaultResolution) {
  const Vec3 c(10.0, -40.0, -10.0);
  const double radius = 180.0;
  auto opt = big_box_options();
  // Seen from an off-centre point the set is still star-shaped.
  for (const Vec3& from : {c, Vec3(c + Vec3(60.0, -30.0, 20.0))}) {
    const auto r =
        dev::star_volume([&](const Vec3& p) { return (p - c).norm() < radius; }, from, opt);
    const double exact = 4.0 / 3.0 * std::numbers::pi * radius * radius * radius;
    ASSERT_TRUE(r.centre_inside);
    EXPECT_NEAR(r.volume / exact, 1.0, 0.01);
    EXPECT_LT(r.volume_polyhedron, exact);  // inscribed polyhedron
    EXPECT_NEAR(r.volume_polyhedron / exact, 1.0, 0.02);
    EXPECT_EQ(r.rays_with_gap, 0);
    EXPECT_EQ(r.rays_at_limit, 0);
    for (const auto& ray : r.rays)
      EXPECT_NEAR((ray.point(from) - c).norm(), radius, 0.5 * opt.tolerance + 1e-9);
  }
}

TEST(StarVolume, BoxWithinOnePercentAtDefaultResolution) {
  const Vec3 lo(-150.0, -260.0, -90.0), hi(120.0, 180.0, 140.0);
  auto opt = big_box_options();
  const auto r = dev::star_volume(
      [&](const Vec3& p) {
        return (p.array() > lo.array()).all() && (p.array() < hi.array()).all();
      },
      Vec3(0.0, -40.0, -10.0), opt);
  const double exact = (hi - lo).prod();
  EXPECT_NEAR(r.volume / exact, 1.0, 0.01);
  EXPECT_LT(r.volume_polyhedron, exact);
  EXPECT_NEAR(r.volume_polyhedron / exact, 1.0, 0.04);
}

TEST(StarVolume, RaysStopAtTheBoundingBox) {
  dev::VolumeOptions opt;  // frame box 700 x 700 x 640
  const auto r = dev::star_volume([](const Vec3&) { return true; }, Vec3(0.0, 0.0, 0.0), opt);
  EXPECT_EQ(r.rays_at_limit, static_cast<int>(r.rays.size()));
  EXPECT_NEAR(r.volume / (700.0 * 700.0 * 640.0), 1.0, 0.01);
}

TEST(StarVolume, NonStarShapedSetIsReportedNotMeasuredPastTheGap) {
  // A sphere plus a detached blob on the +x side.
  const Vec3 blob(300.0, 0.0, 0.0);
  auto inside = [&](const Vec3& p) { return p.norm() < 100.0 || (p - blob).norm() < 60.0; };
  const auto r = dev::star_volume(inside, Vec3::Zero(), big_box_options());
  EXPECT_GT(r.rays_with_gap, 0);
  for (const auto& ray : r.rays) {
    EXPECT_NEAR(ray.march.exit, 100.0, 0.3);
    if (ray.march.gap) {
      EXPECT_GT(ray.dir.x(), 0.8);  // only rays that point at the blob
    }
  }
  EXPECT_NEAR(r.volume / (4.0 / 3.0 * std::numbers::pi * 1e6), 1.0, 0.01);
}

TEST(StarVolume, CentreOutsideGivesZeroVolume) {
  const auto r = dev::star_volume([](const Vec3& p) { return p.norm() < 10.0; },
                                  Vec3(50.0, 0.0, 0.0), big_box_options());
  EXPECT_FALSE(r.centre_inside);
  EXPECT_EQ(r.volume, 0.0);
}

TEST(StarVolume, EstimatesConvergeWithSubdivision) {
  const Vec3 lo(-150.0, -260.0, -90.0), hi(120.0, 180.0, 140.0);
  auto inside = [&](const Vec3& p) {
    return (p.array() > lo.array()).all() && (p.array() < hi.array()).all();
  };
  const double exact = (hi - lo).prod();
  auto opt = big_box_options();
  opt.tolerance = 0.01;
  double last_poly_error = 1.0;
  for (int n : {4, 8, 16, 32}) {
    opt.subdivisions = n;
    const auto r = dev::star_volume(inside, Vec3(0.0, -40.0, -10.0), opt);
    const double poly_error = 1.0 - r.volume_polyhedron / exact;
    EXPECT_LT(poly_error, last_poly_error) << n;
    EXPECT_LT(std::abs(r.volume / exact - 1.0), poly_error) << n;
    last_poly_error = poly_error;
  }
  EXPECT_LT(last_poly_error, 0.01);
}

TEST(StarVolume, ThreadCountDoesNotChangeTheResult) {
  auto inside = [](const Vec3& p) {
    return p.x() * p.x() / 4.0 + p.y() * p.y() + 2.0 * p.z() * p.z() < 1e4;
  };
  auto opt = big_box_options();
  opt.threads = 1;
  const auto a = dev::star_volume(inside, Vec3::Zero(), opt);
  opt.threads = 2;
  const auto b = dev::star_volume(inside, Vec3::Zero(), opt);
  EXPECT_EQ(a.volume, b.volume);
}

TEST(StarVolume, BadOptionsAreRejected) {
  auto opt = big_box_options();
  using cdhd::test_support::thrown_subject;
  const auto volume_at = [&](const Vec3& centre) {
    return
        [&opt, centre] { (void)dev::star_volume([](const Vec3&) { return true; }, centre, opt); };
  };
  opt.subdivisions = 0;
  EXPECT_EQ(thrown_subject<dev::ConfigError>(volume_at(Vec3::Zero())), "subdivisions");
  opt = big_box_options();
  opt.tolerance = -1.0;
  EXPECT_EQ(thrown_subject<dev::ConfigError>(volume_at(Vec3::Zero())), "tolerance");
  opt = big_box_options();
  EXPECT_EQ(thrown_subject<dev::ConfigError>(volume_at(Vec3::Constant(5000.0))), "centre");
}

TEST(CentralBoundaries, BoxInSevenDimensions) {
  Vec7 lo, hi;
  lo << -188, -309, -113, -0.42, -0.40, -0.45, 0.17;
  hi << 188, 208, 148, 0.50, 0.40, 0.45, 1.19;
  auto inside = [&](const Vec7& p) {
    return (p.array() > lo.array()).all() && (p.array() < hi.array()).all();
  };
  Vec7 c;
  c << 0, -40, -10, 0, 0, 0, 0.48;
  Vec7 search_lo = Vec7::Constant(-1000.0), search_hi = Vec7::Constant(1000.0);
  search_lo[6] = 0.0;
  Vec7 tol;
  tol << 0.5, 0.5, 0.5, 1e-3, 1e-3, 1e-3, 1e-3;
  const auto b = dev::central_boundaries(inside, c, search_lo, search_hi, tol, 16, 2);
  ASSERT_TRUE(b.centre_inside);
  for (int k = 0; k < 7; ++k) {
    EXPECT_NEAR(b.lower(k), lo[k], 0.5 * tol[k] + 1e-12) << k;
    EXPECT_NEAR(b.upper(k), hi[k], 0.5 * tol[k] + 1e-12) << k;
  }
}
