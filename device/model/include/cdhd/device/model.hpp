#pragma once
// Kinematics and statics of the 7-DOF cable device (docs/model.md §2-5).
//
// Units: mm, rad, N, N*mm. Pose p = [x y z θx θy θz ρ] (θ rotation vector of the platform
// frame, ρ half the grasp angle). Wrench f = [F; M; τρ] about the handle centre in the world
// frame. Cables are indexed 0..17 for cables 1..18.
//
// Everything here except construction is real-time safe: fixed-size Eigen types, no heap,
// no locks, no exceptions; results carry a [[nodiscard]] Status.

#include <Eigen/Core>
#include <Eigen/QR>
#include <array>
#include <cstdint>

#include "cdhd/device/geometry.hpp"

namespace cdhd::device {

using Mat17x18 = Eigen::Matrix<double, 17, 18>;
using Mat18 = Eigen::Matrix<double, 18, 18>;
using Mat8x7 = Eigen::Matrix<double, 8, 7>;
using Mat3x6 = Eigen::Matrix<double, 3, 6>;

enum class Status : std::uint8_t {
  kOk = 0,
  kNoClosure,             // the platform cannot close (C5/C6 do not exist) at this ρ
  kNonFinite,             // a non-finite input
  kSingular,              // a degenerate configuration (zero-length cable, singular A22)
  kOutsideWorkspace,      // t0 has no common strict sign: no positive tension distribution
  kPretensionInfeasible,  // even f = 0 cannot keep every cable in [t_min, t_max]
  kNotConverged,          // DPK did not converge
};
const char* to_string(Status s) noexcept;

/// Which wrench the first 7 rows of A^T describe (docs/model.md §3).
enum class WrenchDefinition : std::uint8_t {
  kWholeHand,  // default: force and moment on the whole hand (handle + fingers), exactly dual to q̇
               // = -A_p ṗ
  kPaper,  // the paper's: handle force/moment plus the fingers' τ3 and τρ only
};

/// Cable end points: body index 0..5 for C1..C6, or -1 for a frame anchor.
struct CableEnds {
  int a;       // body the cable pulls (C index) or -1 (frame anchor, then `anchor` is used)
  int b;       // the other end (C index)
  int anchor;  // frame anchor index 0..7 for active cables, -1 for passive
};
/// The 18 cables in order 1..18 (docs/model.md §1).
const std::array<CableEnds, 18>& cable_table() noexcept;

/// Everything the IPK computes for one pose.
struct IpkResult {
  Mat3 R = Mat3::Identity();      // platform orientation
  Mat3x6 local = Mat3x6::Zero();  // C1..C6 in the platform frame
  Mat3x6 world = Mat3x6::Zero();  // C1..C6 in the world frame
  Vec8 q = Vec8::Zero();          // active cable lengths
  double rho = 0.0;               // grasp half-angle the points were computed for
};

/// Rotation matrix of a rotation vector (real-time safe).
Mat3 rotation_from_vector(const Vec3& theta) noexcept;
/// Rotation vector of a rotation matrix, angle in [0, π] (real-time safe).
Vec3 vector_from_rotation(const Mat3& R) noexcept;

/// Platform points in the platform frame for a grasp ρ.
[[nodiscard]] Status platform_local(const Geometry& g, double rho, Mat3x6& local) noexcept;
/// Inverse position kinematics p -> q and all six world points.
[[nodiscard]] Status ipk(const Geometry& g, const Vec7& p, IpkResult& out) noexcept;
/// The same for a pose given by its position, rotation matrix and grasp (for solvers that keep
/// the orientation as a matrix; `out.R` is `R` as given).
[[nodiscard]] Status ipk(const Geometry& g, const Vec3& x, const Mat3& R, double rho,
                         IpkResult& out) noexcept;

/// A_so (18x18): rows [force on H; moment on H about the centre; force on C3..C6], world
/// frame; column i is the unit force of cable i (minus the gradient of its length).
void equilibrium_matrix(const Geometry& g, const IpkResult& k, Mat18& a_so) noexcept;
/// A^T (17x18) of docs/model.md §3 from A_so: rows [f (7); finger normal rows (4); C5 (3); C6 (3)].
void wrench_matrix(const Geometry& g, const IpkResult& k, const Mat18& a_so, WrenchDefinition def,
                   Mat17x18& at) noexcept;

/// Unit null vector of A^T with a positive sum; reports whether all entries share a strict
/// sign (full workspace) and the margin min(t0)/max(t0) (> 0 inside). Computed through the
/// passive-cable elimination of docs/model.md §5, which also yields the velocity map A_p; the
/// factorisations are kept for `distribute`.
struct NullSpace {
  Vec18 t0 = Vec18::Zero();
  double margin = -1.0;
  bool inside = false;
  Mat8x7 a_p = Mat8x7::Zero();      // velocity map at this pose
  Eigen::Matrix<double, 10, 8> x;   // A22^-1 A21: passive from active tensions
  Eigen::HouseholderQR<Mat8x7> qr;  // of A_p, for particular solutions
};
[[nodiscard]] Status null_vector(const Mat17x18& at, NullSpace& out) noexcept;

/// Velocity map: q̇ = -A_p ṗ (angular part as angular velocity), A_p^T = A11 - A12 A22^-1 A21.
[[nodiscard]] Status velocity_map(const Mat17x18& at, Mat8x7& a_p) noexcept;

/// Tension distribution result.
struct Tensions {
  Vec18 t = Vec18::Zero();  // all 18 tensions (N)
  double scale = 0.0;       // s in [0, 1]: the wrench actually rendered is s * f
  double lambda = 0.0;      // null-space multiple used
  double residual = 0.0;    // |A^T t - [s f; 0]|
};

/// Exact tension distribution: largest s in [0,1] with t = s t_f + λ t0 in [t_min, t_max],
/// then the smallest λ (one cable at t_min), as the paper's rule (docs/model.md §4). `ns` must
/// come from `null_vector(at)`.
[[nodiscard]] Status distribute(const Mat17x18& at, const NullSpace& ns, const Vec7& f,
                                double t_min, double t_max, Tensions& out) noexcept;

/// All model quantities of one pose in one place (Pinocchio's Data): sized once, reused.
struct StaticsData {
  IpkResult kin;
  Mat18 a_so = Mat18::Zero();
  Mat17x18 at = Mat17x18::Zero();
  NullSpace ns;
};
/// IPK, A_so, A^T and t0 for a pose.
[[nodiscard]] Status statics(const Geometry& g, const Vec7& p, WrenchDefinition def,
                             StaticsData& d) noexcept;

/// statics() for a pose whose IPK is already in `d.kin` (a solver's last iterate): A_so, A^T
/// and t0 as statics() computes them, but with A22 solved through its block structure (two
/// 3x3 and two 2x2 systems) instead of a dense 10x10 LU: equal to statics() to rounding and
/// about a microsecond faster. Real-time safe.
[[nodiscard]] Status statics_from_ipk(const Geometry& g, WrenchDefinition def,
                                      StaticsData& d) noexcept;

/// Direct position kinematics q -> p by Gauss-Newton with the exact Jacobian -A_p; once the
/// steps are small the Jacobian is reused (chord steps). `iterations` counts steps.
struct DpkOptions {
  int max_iterations = 30;
  double step_tolerance =
      1e-7;  // stop when |δp|∞ (mm, rad) falls below: far below encoder resolution
  double jacobian_refresh = 1e-3;  // steps smaller than this reuse the last Jacobian (chord steps)
  WrenchDefinition wrench = WrenchDefinition::kWholeHand;
};
struct DpkResult {
  Vec7 p = Vec7::Zero();
  bool converged = false;
  int iterations = 0;
  double residual = 0.0;  // |q_measured - IPK(p)| (mm)
};
/// Solves from `guess` (warm start: the last pose). Real-time safe.
[[nodiscard]] Status dpk(const Geometry& g, const Vec8& q, const Vec7& guess, const DpkOptions& opt,
                         DpkResult& out) noexcept;
/// Cold start: no previous pose; starts from the configured centre with θ = 0 and mid ρ,
/// then from a few spread starts if that fails. Real-time safe.
[[nodiscard]] Status dpk_cold(const Geometry& g, const Vec8& q, const DpkOptions& opt,
                              DpkResult& out) noexcept;

/// The workspace centre pose of a geometry: centre, θ = 0, ρ mid-range.
Vec7 centre_pose(const Geometry& g) noexcept;

}  // namespace cdhd::device
