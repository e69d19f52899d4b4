#pragma once
// Shared helpers for the device model tests: configs, seeded random poses, and the cable
// topology written out again from docs/model.md §1 (independent of the product's table).

#include <array>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "cdhd/device/model.hpp"

namespace cdhd::device::testing {

constexpr double kDeg = std::numbers::pi / 180.0;

inline std::vector<std::string> shipped_designs() {
  return {"table1.yaml", "default.yaml"};
}

inline Geometry load(const std::string& file) {
  return load_geometry(shipped_config(file));
}

/// Cable i (0-based) ends, docs/model.md §1: {body, body-or-anchor}; anchors as -1 - j.
struct Ends {
  int a, b;
};
inline constexpr std::array<Ends, 18> kTopology{{
    {0, -1},
    {0, -2},
    {1, -3},
    {1, -4},
    {2, -5},
    {3, -6},
    {4, -7},
    {5, -8},  // active
    {2, 4},
    {3, 4},
    {3, 5},
    {2, 5},
    {0, 4},
    {0, 2},
    {0, 3},
    {1, 5},
    {1, 2},
    {1, 3},
}};

/// Cable lengths from body points (3x6, C1..C6) and the anchors.
inline Vec18 lengths_of(const Geometry& g, const Mat3x6& c) {
  Vec18 L;
  for (int i = 0; i < 18; ++i) {
    const auto [a, b] = kTopology[i];
    const Vec3 other = b < 0 ? g.anchor(-1 - b) : Vec3(c.col(b));
    L[i] = (other - c.col(a)).norm();
  }
  return L;
}

/// Poses around the workspace centre: |Δx| <= dx mm, |θ| <= dtheta per axis, ρ in [rho_lo, rho_hi].
class PoseSampler {
 public:
  PoseSampler(const Geometry& g, unsigned seed, double dx = 60.0, double dtheta = 15 * kDeg,
              double rho_lo = 20 * kDeg, double rho_hi = 35 * kDeg)
      : c_(centre_pose(g)), rng_(seed), dx_(dx), dth_(dtheta), rlo_(rho_lo), rhi_(rho_hi) {}
  Vec7 operator()() {
    std::uniform_real_distribution<double> u(-1.0, 1.0), r(rlo_, rhi_);
    Vec7 p = c_;
    for (int i = 0; i < 3; ++i) p[i] += dx_ * u(rng_);
    for (int i = 3; i < 6; ++i) p[i] = dth_ * u(rng_);
    p[6] = r(rng_);
    return p;
  }
  std::mt19937& rng() { return rng_; }

 private:
  Vec7 c_;
  std::mt19937 rng_;
  double dx_, dth_, rlo_, rhi_;
};

}  // namespace cdhd::device::testing
