#pragma once
// The paper's way of solving the statics and the direct kinematics, kept as a reference to
// test and benchmark the real-time solvers against: dynamic-size matrices, SVD
// pseudo-inverses, and force scaling by repeated halving of the scale interval.
// Not real-time safe (allocates); never used in the loop.

#include <Eigen/Dense>

#include "cdhd/device/model.hpp"

namespace cdhd::device::paper {

struct Tensions {
  Eigen::VectorXd t;      // 18 tensions
  Eigen::VectorXd t0;     // unit null vector, positive sum
  double scale = 0.0;     // force scale found by halving
  bool feasible = false;  // false when t0 has mixed signs or pretension is infeasible
};

/// t = (A^T)^+ [s f; 0] + λ t0 with λ = max_i (t_min - t_p,i) / t0_i; if some t_i > t_max,
/// the scale s is found by halving the interval [0, 1] until its width is below `tol`.
Tensions distribute(const Eigen::MatrixXd& at, const Eigen::VectorXd& f, double t_min, double t_max,
                    double tol = 1e-9);

/// p_{k+1} = p_k - A_p^+ (q - IPK(p_k)) with A_p from dynamic-size matrices and an SVD
/// pseudo-inverse (paper eq. 29).
DpkResult dpk(const Geometry& g, const Vec8& q, const Vec7& guess, int max_iterations = 30,
              double step_tolerance = 1e-7, WrenchDefinition def = WrenchDefinition::kWholeHand);

/// A^T at pose p as a dynamic-size matrix.
Eigen::MatrixXd wrench_matrix(const Geometry& g, const Vec7& p, WrenchDefinition def);

}  // namespace cdhd::device::paper
