#include "cdhd/device/estimator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

namespace cdhd::device {

using common::require_positive;
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kInf = std::numeric_limits<double>::infinity();
// A step may be halved down to 1/4096 of the Gauss-Newton step (as dpk).
constexpr int kHalvings = 12;
// A chord step (old Jacobian) that did not shrink at least this much relative to the previous
// step gets a fresh Jacobian before the next one.
constexpr double kContraction = 0.25;
// Cold start: the spread starts of dpk_cold, steps bounded like dpk_cold's, and at most this
// many iterations from one start before the next start is tried.
constexpr double kColdMaxStep = 20.0;  // mm, rad
constexpr int kColdIterationsPerStart = 100;
const std::array<Vec3, 5> kColdSpins{Vec3(0, 0, 0), Vec3(0, 0, 30 * kDeg), Vec3(0, 0, -30 * kDeg),
                                     Vec3(30 * kDeg, 0, 0), Vec3(-30 * kDeg, 0, 0)};

// Least-squares solution of A x ≈ b from the Householder QR of the 8x7 A, with fixed loops:
// Eigen's generic path (dynamic-size blocks) takes several times as long at this size.
Vec7 qr_solve(const Eigen::HouseholderQR<Mat8x7>& qr, const Vec7& inv_diag, Vec8 b) noexcept {
  const Mat8x7& m = qr.matrixQR();
  const auto& tau = qr.hCoeffs();
  for (int k = 0; k < 7; ++k) {  // b <- H_6 ... H_0 b = Q^T b, H_k = I - tau_k v_k v_k^T
    double w = b[k];
    for (int i = k + 1; i < 8; ++i) w += m(i, k) * b[i];
    w *= tau[k];
    b[k] -= w;
    for (int i = k + 1; i < 8; ++i) b[i] -= w * m(i, k);
  }
  Vec7 x;
  for (int k = 6; k >= 0; --k) {  // R x = (Q^T b)[0..6]
    double s = b[k];
    for (int j = k + 1; j < 7; ++j) s -= m(k, j) * x[j];
    x[k] = s * inv_diag[k];
  }
  return x;
}

}  // namespace

void validate(const EstimatorConfig& c) {
  if (!(c.rate_hz >= 100.0 && c.rate_hz <= 10000.0)) {
    throw ConfigError("loop.rate_hz", "must be in [100, 10000]");
  }
  require_positive("loop.max_cable_speed_mm_s", c.max_cable_speed_mm_s);
  require_positive("loop.max_dpk_residual_mm", c.max_dpk_residual_mm);
  require_positive("loop.velocity_cutoff_hz", c.velocity_cutoff_hz);
  if (c.dpk.max_iterations < 1) throw ConfigError("loop.dpk_max_iterations", "must be >= 1");
  require_positive("loop.dpk_step_tolerance", c.dpk.step_tolerance);
  if (c.cold_iterations_per_cycle < 1) {
    throw ConfigError("loop.cold_iterations_per_cycle", "must be >= 1");
  }
  if (c.cold_max_cycles < 1) throw ConfigError("loop.cold_max_cycles", "must be >= 1");
}

const char* to_string(EstimateStatus s) noexcept {
  switch (s) {
    case EstimateStatus::kOk:
      return "ok";
    case EstimateStatus::kEncoderInvalid:
      return "encoder reading invalid";
    case EstimateStatus::kEncoderJump:
      return "encoder jump";
    case EstimateStatus::kColdStarting:
      return "cold starting";
    case EstimateStatus::kNotConverged:
      return "not converged";
  }
  return "unknown";
}

PoseEstimator::PoseEstimator(const Geometry& g, const EstimatorConfig& c)
    : geometry_(g), config_(c) {
  validate(config_);
  period_s_ = 1.0 / config_.rate_hz;
  tau_s_ = 1.0 / (2.0 * std::numbers::pi * config_.velocity_cutoff_hz);
}

void PoseEstimator::reset() noexcept {
  pose_valid_ = false;
  q_prev_valid_ = false;
  cold_active_ = false;
  statics_valid_ = false;
  twist_.setZero();
}

// Statics at the iterate (its IPK is in kin_), and from them the Jacobian -A_p: the by-product
// A_p when it is the whole-hand one, else a whole-hand A^T from the same A_so.
bool PoseEstimator::evaluate_at_iterate() noexcept {
  ++counters_.jacobians;
  statics_.kin = kin_;
  statics_ok_ = statics_from_ipk(geometry_, config_.wrench, statics_) == Status::kOk;
  statics_at_p_ = true;
  jac_valid_ = false;
  if (config_.wrench == WrenchDefinition::kWholeHand) {
    if (statics_ok_) {
      jac_ = statics_.ns.qr;
      jac_valid_ = true;
    }
  } else {
    wrench_matrix(geometry_, statics_.kin, statics_.a_so, WrenchDefinition::kWholeHand, at_jac_);
    Mat8x7 a_p;
    if (velocity_map(at_jac_, a_p) == Status::kOk) {
      jac_.compute(a_p);
      const auto d = jac_.matrixQR().diagonal().cwiseAbs();
      jac_valid_ = d.minCoeff() > 1e-12 * d.maxCoeff();
    }
  }
  if (jac_valid_) jac_inv_diag_ = jac_.matrixQR().diagonal().cwiseInverse();
  jac_at_p_ = jac_valid_;
  return jac_valid_;
}

// Gauss-Newton direction δ = -A_p^+ r with the current Jacobian (evaluated here when there is
// none). Near the solution a chord step nearly equals minus the remaining error, so
// |δ|∞ < step_tolerance means the iterate is the solution to within the tolerance.
bool PoseEstimator::direction(Vec7& delta) noexcept {
  if (!jac_valid_ && !evaluate_at_iterate()) return false;
  delta = -qr_solve(jac_, jac_inv_diag_, r_);
  return delta.allFinite();
}

// One iteration along `delta`: bounded by `max_step` (|.|∞), halved until the residual does
// not grow. Without descent and with an old Jacobian, the Jacobian is evaluated at the
// iterate for the next iteration instead; a step that did not shrink by kContraction against
// the previous one also gets a fresh Jacobian. At most two Jacobians and 13 IPKs.
bool PoseEstimator::move(const Vec8& q, Vec7 delta, double max_step) noexcept {
  double n = delta.lpNorm<Eigen::Infinity>();
  if (n > max_step) {
    delta *= max_step / n;
    n = max_step;
  }
  Vec3 x_new;
  Mat3 r_new;
  double rho_new = p_[6];
  double res_new = res_;
  bool accepted = false;
  for (int half = 0; half <= kHalvings; ++half) {
    x_new = p_.head<3>() + delta.head<3>();
    r_new = rotation_from_vector(delta.segment<3>(3)) * kin_.R;  // world-frame increment
    rho_new = p_[6] + delta[6];
    if (ipk(geometry_, x_new, r_new, rho_new, trial_) == Status::kOk) {
      res_new = (q - trial_.q).norm();
      accepted = res_new <= res_ * (1.0 + 1e-9) + 1e-12;
      if (accepted) break;
    }
    delta *= 0.5;
    n *= 0.5;
  }
  if (!accepted) {
    if (jac_at_p_) return false;   // no descent even along the exact Gauss-Newton step
    return evaluate_at_iterate();  // retry from here with a fresh Jacobian
  }
  // The orientation lives in kin_.R during a solve; p_ gets its rotation vector at the end.
  p_.head<3>() = x_new;
  p_[6] = rho_new;
  kin_ = trial_;
  r_ = q - kin_.q;
  res_ = res_new;
  jac_at_p_ = false;
  statics_at_p_ = false;
  const bool refresh = n > kContraction * prev_step_;
  prev_step_ = n;
  return !refresh || evaluate_at_iterate();
}

EstimateStatus PoseEstimator::update(const EncoderSample& s) noexcept {
  ++counters_.updates;
  statics_valid_ = false;
  dpk_.iterations = 0;
  if (!s.valid || !s.q.allFinite()) {
    ++counters_.invalid;
    pose_valid_ = false;
    q_prev_valid_ = false;
    cold_active_ = false;
    dpk_.converged = false;
    return EstimateStatus::kEncoderInvalid;
  }
  // Time since the previous reading: at least one period (first reading, repeated stamp).
  const double dt = q_prev_valid_
                        ? std::max(1e-9 * static_cast<double>(s.stamp_ns - q_prev_ns_), period_s_)
                        : period_s_;
  const bool jump =
      q_prev_valid_ && (s.q - q_prev_).cwiseAbs().maxCoeff() > config_.max_cable_speed_mm_s * dt;
  q_prev_ = s.q;
  q_prev_ns_ = s.stamp_ns;
  q_prev_valid_ = true;
  if (jump) {
    ++counters_.jumps;
    pose_valid_ = false;  // the next solve starts cold
    cold_active_ = false;
    dpk_.converged = false;
    return EstimateStatus::kEncoderJump;
  }
  const EstimateStatus st = pose_valid_ ? warm(s.q, dt) : cold(s.q);
  counters_.iterations += static_cast<std::uint64_t>(dpk_.iterations);
  counters_.max_iterations = std::max(counters_.max_iterations, dpk_.iterations);
  if (st == EstimateStatus::kOk) ++counters_.ok;
  return st;
}

EstimateStatus PoseEstimator::fail() noexcept {
  ++counters_.failures;
  pose_valid_ = false;
  cold_active_ = false;
  p_.segment<3>(3) = vector_from_rotation(kin_.R);
  dpk_.p = p_;
  dpk_.converged = false;
  dpk_.residual = res_;
  return EstimateStatus::kNotConverged;
}

void PoseEstimator::accept(double dt, bool had_pose) noexcept {
  p_.segment<3>(3) = vector_from_rotation(kin_.R);
  dpk_.p = p_;
  dpk_.converged = true;
  dpk_.residual = res_;
  if (!statics_at_p_) evaluate_at_iterate();  // the Jacobian of the next cycle, and the statics
  statics_valid_ = statics_ok_;
  if (had_pose) {
    Vec7 raw;
    raw.head<3>() = (p_.head<3>() - pose_.head<3>()) / dt;
    raw.segment<3>(3) = vector_from_rotation(kin_.R * r_pose_.transpose()) / dt;
    raw[6] = (p_[6] - pose_[6]) / dt;
    twist_ += (dt / (dt + tau_s_)) * (raw - twist_);
  } else {
    twist_.setZero();
  }
  pose_ = p_;
  r_pose_ = rotation_from_vector(pose_.segment<3>(3));  // orthonormal again
  pose_valid_ = true;
}

// Warm: predict with the filtered twist (rotation applied in the world frame), then chord
// Gauss-Newton with the previous cycle's Jacobian.
EstimateStatus PoseEstimator::warm(const Vec8& q, double dt) noexcept {
  p_.head<3>() = pose_.head<3>() + dt * twist_.head<3>();
  p_[6] = pose_[6] + dt * twist_[6];
  const Mat3 r_pred = rotation_from_vector(dt * twist_.segment<3>(3)) * r_pose_;
  if (ipk(geometry_, p_.head<3>(), r_pred, p_[6], kin_) != Status::kOk) {
    p_ = pose_;  // the prediction left the set where the platform closes
    if (ipk(geometry_, p_.head<3>(), r_pose_, p_[6], kin_) != Status::kOk) return fail();
  }
  r_ = q - kin_.q;
  res_ = r_.norm();
  prev_step_ = kInf;  // the first step is judged by its result only
  jac_at_p_ = false;
  statics_at_p_ = false;
  int iterations = 0;
  while (true) {
    Vec7 delta;
    if (!direction(delta)) break;
    if (delta.lpNorm<Eigen::Infinity>() < config_.dpk.step_tolerance) {
      dpk_.iterations = iterations;
      if (!(res_ <= config_.max_dpk_residual_mm)) return fail();
      accept(dt, true);
      return EstimateStatus::kOk;
    }
    if (iterations >= config_.dpk.max_iterations) break;
    ++iterations;
    if (!move(q, delta, kInf)) break;
  }
  dpk_.iterations = iterations;
  return fail();
}

bool PoseEstimator::begin_cold_start(int index) noexcept {
  cold_start_ = index;
  cold_start_iterations_ = 0;
  p_ = centre_pose(geometry_);
  p_.segment<3>(3) = kColdSpins[static_cast<std::size_t>(index)];
  jac_valid_ = false;
  jac_at_p_ = false;
  statics_at_p_ = false;
  prev_step_ = 0.0;  // every large step gets a fresh Jacobian
  return ipk(geometry_, p_, kin_) == Status::kOk;
}

// Cold: follow the spread starts in turn, at most cold_iterations_per_cycle iterations per
// update, always against the newest lengths; accept the first start that converges with a
// residual within max_dpk_residual_mm.
EstimateStatus PoseEstimator::cold(const Vec8& q) noexcept {
  ++counters_.cold_cycles;
  bool started = true;
  if (!cold_active_) {
    ++counters_.cold_starts;
    cold_active_ = true;
    cold_cycles_ = 0;
    started = begin_cold_start(0);
  }
  ++cold_cycles_;
  int iterations = 0;
  const int starts = static_cast<int>(kColdSpins.size());
  if (started) {
    r_ = q - kin_.q;
    res_ = r_.norm();
  }
  while (true) {
    bool next = !started;
    if (started) {
      Vec7 delta;
      if (!direction(delta)) {
        next = true;
      } else if (delta.lpNorm<Eigen::Infinity>() < config_.dpk.step_tolerance) {
        if (res_ <= config_.max_dpk_residual_mm) {
          dpk_.iterations = iterations;
          cold_active_ = false;
          accept(period_s_, false);
          return EstimateStatus::kOk;
        }
        next = true;  // a local minimum that does not fit the lengths
      } else if (iterations >= config_.cold_iterations_per_cycle) {
        break;  // resumed at the next update
      } else if (cold_start_iterations_ >= kColdIterationsPerStart) {
        next = true;
      } else {
        ++iterations;
        ++cold_start_iterations_;
        next = !move(q, delta, kColdMaxStep);
      }
    }
    if (next) {
      if (cold_start_ + 1 >= starts) {
        dpk_.iterations = iterations;
        return fail();
      }
      started = begin_cold_start(cold_start_ + 1);
      if (started) {
        r_ = q - kin_.q;
        res_ = r_.norm();
      }
    }
  }
  dpk_.iterations = iterations;
  p_.segment<3>(3) = vector_from_rotation(kin_.R);
  dpk_.p = p_;
  dpk_.converged = false;
  dpk_.residual = res_;
  if (cold_cycles_ >= config_.cold_max_cycles) return fail();
  return EstimateStatus::kColdStarting;
}

}  // namespace cdhd::device
