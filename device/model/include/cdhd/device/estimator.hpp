#pragma once
// Pose estimator for the haptic loop: one encoder reading in, pose, twist and the statics at
// the pose out, in bounded time (docs/model.md, "Pose estimator in the loop").
//
// Warm updates predict the pose from the previous pose and the filtered twist, then take
// chord Gauss-Newton steps with the previous cycle's Jacobian -A_p; the statics evaluated at
// the final iterate are kept, so the loop can call distribute() without statics(). A cold
// start (no pose: first reading, after a jump, an invalid reading or a failed solve) is
// spread over updates with at most `cold_iterations_per_cycle` Gauss-Newton iterations each.
//
// Construction may allocate and throw; every other member is real-time safe: no heap, no
// locks, no exceptions, and a fixed maximum number of iterations per update.

#include <cstdint>

#include "cdhd/device/device_interface.hpp"
#include "cdhd/device/geometry.hpp"
#include "cdhd/device/model.hpp"

namespace cdhd::device {

struct EstimatorConfig {
  double rate_hz = 1000.0;
  double max_cable_speed_mm_s = 2000.0;  // a faster length change between two readings is a jump
  double max_dpk_residual_mm = 0.5;      // a larger least-squares residual is a failure
  double velocity_cutoff_hz = 50.0;      // first-order low-pass of the finite-difference twist
  /// Warm solve: max_iterations per update and step_tolerance (converged when the next step
  /// would be smaller, in mm and rad). `jacobian_refresh` and `wrench` are not used: the
  /// solve always uses the exact Jacobian (the whole-hand A_p), whatever `wrench` below is.
  DpkOptions dpk{};
  /// Bounded cold start: Gauss-Newton iterations allowed per update. One iteration costs at
  /// most two Jacobian evaluations (~2.3 µs each) and 13 IPKs (~0.2 µs each), about 7 µs; an
  /// update also begins at most the five spread starts (one Jacobian each) and ends with one
  /// statics, so at 6 an update is bounded by about 60 µs of work on the 2-core EPYC VM;
  /// measured (bench_model, random inconsistent lengths) CPU p99 22 µs (least of three runs)
  /// to 50 µs (single runs, cold cache), max of the least of three 29-36 µs: well under 100 µs.
  /// A lost pose on a normal pose is found again in one or two updates (docs/model.md).
  int cold_iterations_per_cycle = 6;
  /// Total budget of a cold start in updates; beyond it the cold start has failed.
  int cold_max_cycles = 100;
  WrenchDefinition wrench = WrenchDefinition::kWholeHand;  // for the statics by-product
};

/// Throws ConfigError naming the "loop.<key>" field when a value is out of range.
void validate(const EstimatorConfig& c);

enum class EstimateStatus : std::uint8_t {
  kOk,              // pose(), twist() (and usually statics()) valid for this reading
  kEncoderInvalid,  // the reading is flagged invalid or has a non-finite length
  kEncoderJump,   // a length changed faster than max_cable_speed_mm_s: the next update starts cold
  kColdStarting,  // a cold start is in progress (bounded work done this update)
  kNotConverged,  // the solve failed (warm) or the cold-start budget is spent
};
const char* to_string(EstimateStatus s) noexcept;

class PoseEstimator {
 public:
  /// Validates `c` (throws ConfigError) and keeps a copy of both.
  PoseEstimator(const Geometry& g, const EstimatorConfig& c);

  /// One encoder reading. Real-time safe, bounded time.
  [[nodiscard]] EstimateStatus update(const EncoderSample& s) noexcept;
  /// Forgets the pose and the previous reading: the next update starts cold. Counters stay.
  void reset() noexcept;

  [[nodiscard]] bool valid() const noexcept { return pose_valid_; }  // pose()/twist() usable
  /// mm, rad (rotation vector), rho.
  [[nodiscard]] const Vec7& pose() const noexcept { return pose_; }
  /// mm/s, rad/s (world-frame angular velocity), rho dot.
  [[nodiscard]] const Vec7& twist() const noexcept { return twist_; }
  /// The last solve: pose, converged, iterations spent in this update, residual (mm).
  [[nodiscard]] const DpkResult& dpk() const noexcept { return dpk_; }
  /// True when statics() holds statics(g, pose(), config.wrench) of this update's pose with
  /// status kOk, so distribute(statics().at, statics().ns, ...) can be called directly.
  [[nodiscard]] bool statics_valid() const noexcept { return statics_valid_; }
  [[nodiscard]] const StaticsData& statics() const noexcept { return statics_; }
  [[nodiscard]] const EstimatorConfig& config() const noexcept { return config_; }

  struct Counters {
    std::uint64_t updates = 0;
    std::uint64_t cold_starts = 0;  // cold starts begun
    std::uint64_t cold_cycles = 0;  // updates spent in a cold start
    std::uint64_t failures = 0;     // kNotConverged returned
    std::uint64_t jumps = 0;        // kEncoderJump returned
    std::uint64_t invalid = 0;      // kEncoderInvalid returned
    std::uint64_t ok = 0;           // kOk returned
    std::uint64_t iterations = 0;   // Gauss-Newton iterations, all updates
    std::uint64_t jacobians = 0;    // Jacobian (statics) evaluations inside the solves
    int max_iterations = 0;         // most iterations spent in one update
  };
  [[nodiscard]] const Counters& counters() const noexcept { return counters_; }

 private:
  bool direction(Vec7& delta) noexcept;
  bool move(const Vec8& q, Vec7 delta, double max_step) noexcept;
  bool evaluate_at_iterate() noexcept;
  bool begin_cold_start(int index) noexcept;
  EstimateStatus warm(const Vec8& q, double dt) noexcept;
  EstimateStatus cold(const Vec8& q) noexcept;
  EstimateStatus fail() noexcept;
  void accept(double dt, bool had_pose) noexcept;

  Geometry geometry_;
  EstimatorConfig config_;
  double period_s_ = 1e-3;
  double tau_s_ = 0.0;  // low-pass time constant

  // Gauss-Newton iterate and its IPK, residual and Jacobian.
  Vec7 p_ = Vec7::Zero();
  IpkResult kin_, trial_;
  Vec8 r_ = Vec8::Zero();
  double res_ = 0.0;
  double prev_step_ = 0.0;
  bool jac_valid_ = false;  // jac_ holds a factorised A_p (at some nearby pose)
  bool jac_at_p_ = false;   // ... evaluated at p_ exactly
  Eigen::HouseholderQR<Mat8x7> jac_;
  Vec7 jac_inv_diag_ = Vec7::Zero();    // 1 / diag(R) of jac_
  Mat17x18 at_jac_ = Mat17x18::Zero();  // whole-hand A^T when the by-product is the paper's
  StaticsData statics_;
  bool statics_at_p_ = false;  // statics_ evaluated at p_ (status in statics_ok_)
  bool statics_ok_ = false;
  bool statics_valid_ = false;

  // Estimate.
  Vec7 pose_ = Vec7::Zero();
  Vec7 twist_ = Vec7::Zero();
  Mat3 r_pose_ = Mat3::Identity();  // rotation of pose_
  bool pose_valid_ = false;
  Vec8 q_prev_ = Vec8::Zero();
  std::int64_t q_prev_ns_ = 0;
  bool q_prev_valid_ = false;

  // Cold start carried across updates.
  bool cold_active_ = false;
  int cold_start_ = 0;             // index of the spread start being followed
  int cold_start_iterations_ = 0;  // iterations spent from that start
  int cold_cycles_ = 0;            // updates spent in this cold start

  DpkResult dpk_;
  Counters counters_;
};

}  // namespace cdhd::device
