// Workspace of real geometries: margins against an independent model, set inclusions,
// symmetry, boundaries that really separate inside from outside.
#include <gtest/gtest.h>

#include <array>
#include <numbers>

#include "cdhd/device/design.hpp"
#include "cdhd/device/workspace_model.hpp"
#include "error_subject.hpp"

namespace dev = cdhd::device;
using dev::Vec3;
using dev::Vec7;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

struct Reference {
  dev::DesignVector p;
  double handle;
  std::array<double, 5> margins;  // θ = 0, ±5°, ±10°, ±15°, θz = ±15° only (ρ 20° and 35°)
};
// docs/reference-designs.md: computed with a separate implementation of docs/model.md.
const std::array<Reference, 3> kReferences{{
    {{-350, 320, -350, -320, 0, -60, 320, -320, 54, 69, 108, 145, 91, 148},
     257.4,
     {-0.158, -0.326, -0.470, -0.625, -0.302}},
    {{-284.2, -204.8, -345.2, 259.4, 77.0, -8.6, 20.2, -54.0, 51.0, 58.2, 171.1, 199.9, 158.1,
      198.7},
     373.2,
     {0.397, 0.270, 0.115, -0.080, 0.055}},
    {{-249.8, 17.1, -190.3, -73.3, 75.0, -5.3, 93.8, -94.6, 43.2, 42.6, 159.5, 172.0, 168.7, 181.4},
     324.5,
     {0.171, 0.041, -0.171, -0.432, 0.060}},
}};

dev::Geometry make(const dev::DesignVector& p) {
  return dev::Geometry::make(dev::spec_from_parameters(p, "test"));
}
const dev::DesignVector& d16x10() {
  return kReferences[1].p;
}
}  // namespace

TEST(WorkspaceModel, CornerMarginsMatchTheIndependentModel) {
  for (const auto& ref : kReferences) {
    const auto g = make(ref.p);
    EXPECT_NEAR(2.0 * g.h(), ref.handle, 0.05);
    const Vec3 c = g.spec().centre;
    const double boxes[4] = {0.0, 5.0, 10.0, 15.0};
    for (int k = 0; k < 4; ++k) {
      const auto r =
          dev::OrientationRanges::symmetric(boxes[k] * kDeg, boxes[k] * kDeg, 20 * kDeg, 35 * kDeg);
      EXPECT_NEAR(dev::corner_margins(g, c, r).worst(), ref.margins[static_cast<std::size_t>(k)],
                  1e-3)
          << boxes[k];
    }
    const auto roll = dev::OrientationRanges::symmetric(0.0, 15 * kDeg, 20 * kDeg, 35 * kDeg);
    EXPECT_NEAR(dev::corner_margins(g, c, roll).worst(), ref.margins[4], 1e-3);
  }
}

TEST(WorkspaceModel, BoxCornersAreDistinct) {
  EXPECT_EQ(dev::box_corners(dev::OrientationRanges{}).size(), 16u);
  EXPECT_EQ(dev::box_corners(dev::OrientationRanges::fixed(Vec3::Zero(), 0.3, 0.6)).size(), 2u);
  EXPECT_EQ(dev::box_corners(dev::OrientationRanges::fixed(Vec3::Zero(), 0.4, 0.4)).size(), 1u);
  EXPECT_EQ(dev::box_corners(dev::OrientationRanges::symmetric(0.1, 0.0, 0.3, 0.6)).size(), 8u);
}

TEST(WorkspaceModel, MarginSignIsTheFullWorkspaceTest) {
  const auto g = make(d16x10());
  for (double x : {-300.0, -150.0, 0.0, 100.0, 250.0}) {
    Vec7 p = dev::centre_pose(g);
    p[0] = x;
    p[5] = 0.2;
    EXPECT_EQ(dev::pose_margin(g, p).margin > 0.0,
              dev::in_full_workspace(g, p, dev::WrenchDefinition::kWholeHand));
  }
}

TEST(WorkspaceModel, UsefulInsideTranslationalAndBothMirrorSymmetric) {
  const auto g = make(d16x10());
  auto opt = dev::frame_volume_options(g);
  opt.subdivisions = 6;
  const auto box = dev::OrientationRanges::symmetric(10 * kDeg, 10 * kDeg, 20 * kDeg, 35 * kDeg);
  const auto useful = dev::useful_volume(g, box, opt);
  const auto trans =
      dev::useful_volume(g, dev::OrientationRanges::fixed(Vec3::Zero(), 20 * kDeg, 35 * kDeg), opt);
  ASSERT_TRUE(useful.centre_inside);
  EXPECT_GT(useful.volume, 0.0);
  EXPECT_LT(useful.volume, trans.volume);
  const auto corners =
      dev::box_corners(dev::OrientationRanges::fixed(Vec3::Zero(), 20 * kDeg, 35 * kDeg));
  for (const auto& ray : useful.rays) {
    // A point just inside the useful boundary is in the translational workspace.
    const Vec3 x = useful.centre + ray.march.inside * ray.dir;
    EXPECT_TRUE(dev::in_useful_workspace(g, x, corners, dev::WrenchDefinition::kWholeHand));
  }
  // The design is symmetric about the YZ plane and the centre lies on it: the ray through
  // (ux, uy, uz) and the ray through (-ux, uy, uz) leave at the same distance.
  for (const auto& a : useful.rays) {
    for (const auto& b : useful.rays) {
      if ((b.u - Vec3(-a.u.x(), a.u.y(), a.u.z())).norm() < 1e-12) {
        EXPECT_NEAR(a.march.exit, b.march.exit, opt.tolerance);
      }
    }
  }
}

TEST(WorkspaceModel, CentreOutsideGivesAClearZero) {
  const auto g = make(kReferences[0].p);  // Table I reading: the centre is outside
  auto opt = dev::frame_volume_options(g);
  const auto r = dev::useful_volume(g, dev::OrientationRanges{}, opt);
  EXPECT_FALSE(r.centre_inside);
  EXPECT_EQ(r.volume, 0.0);
  EXPECT_EQ(r.evaluations, 1u);
}

TEST(WorkspaceModel, CentralBoundariesSeparateInsideFromOutside) {
  const auto g = make(d16x10());
  const Vec7 c = dev::centre_pose(g);
  const auto b = dev::full_central_boundaries(g, c);
  ASSERT_TRUE(b.centre_inside);
  for (int k = 0; k < 7; ++k) {
    const double step = k < 3 ? 1.0 : 0.2 * kDeg;  // beyond tolerance/2 on either side
    for (int side = 0; side < 2; ++side) {
      const auto& m = side == 0 ? b.axes[static_cast<std::size_t>(k)].lower
                                : b.axes[static_cast<std::size_t>(k)].upper;
      if (m.reached_limit) continue;
      const double edge = side == 0 ? b.lower(k) : b.upper(k);
      const double in_dir = side == 0 ? 1.0 : -1.0;
      Vec7 p = c;
      p[k] = edge + in_dir * step;
      EXPECT_TRUE(dev::in_full_workspace(g, p, dev::WrenchDefinition::kWholeHand)) << k << side;
      p[k] = edge - in_dir * step;
      EXPECT_FALSE(dev::in_full_workspace(g, p, dev::WrenchDefinition::kWholeHand)) << k << side;
    }
  }
  // Mirror symmetry: x and θy, θz boundaries are symmetric about the centre.
  EXPECT_NEAR(b.lower(0), -b.upper(0), 0.5);
}

TEST(WorkspaceModel, LargestOrientationBoxIsTight) {
  const auto g = make(d16x10());
  const Vec3 c = g.spec().centre;
  const auto box = dev::largest_orientation_box(g, c, 1.0, 1.0, 20 * kDeg, 35 * kDeg, 0.01 * kDeg);
  // Reference: inside at ±10°, outside at ±15°.
  EXPECT_GT(box.scale, 10 * kDeg);
  EXPECT_LT(box.scale, 15 * kDeg);
  auto worst = [&](double s) {
    return dev::corner_margins(g, c, dev::OrientationRanges::symmetric(s, s, 20 * kDeg, 35 * kDeg))
        .worst();
  };
  EXPECT_GT(worst(box.scale), 0.0);
  EXPECT_LT(worst(box.scale + 0.02 * kDeg), 0.0);
  EXPECT_LT(box.limiting.worst(), 0.0);
  EXPECT_GE(
      box.limiting.margins[static_cast<std::size_t>(box.limiting.worst_index())].weakest_cable, 1);
}

TEST(WorkspaceModel, ConditioningIsScaleFreeAndPositive) {
  const auto g = make(d16x10());
  const double k = dev::statics_conditioning(g, dev::centre_pose(g));
  EXPECT_GT(k, 0.0);
  EXPECT_LE(k, 1.0);
}

TEST(WorkspaceModel, BadRangesAreRejected) {
  auto r = dev::OrientationRanges{};
  r.rho_lo = 0.7;
  r.rho_hi = 0.3;
  using cdhd::test_support::thrown_subject;
  EXPECT_EQ(thrown_subject<dev::ConfigError>([&] { r.validate(); }), "rho range");
  r = dev::OrientationRanges{};
  r.theta_hi.x() = 4.0;
  EXPECT_EQ(thrown_subject<dev::ConfigError>([&] { r.validate(); }), "theta_x range");
}
