#pragma once
// Full, useful and translational workspace of a device geometry (docs/model.md §6).
//
// A pose is in the full workspace when the null vector t0 of A^T has a common strict sign
// (margin = min(t0)/max(t0) > 0). A position is in the useful workspace when every corner of
// an orientation-and-grasp box (default θx, θy, θz ∈ [−15°, 15°], ρ ∈ [20°, 35°]: 16 corners)
// is in the full workspace. With a zero-width θ box this is the translational workspace at a
// fixed orientation. All functions are thread-safe (per-call working memory on the stack).
//
// Every membership function takes a WorkspaceCriterion (default kPhysical, the real device).
// kPaperActiveOnly is a labelled comparison criterion for the paper's Table II; it lives in the
// workspace model only and is never used by the master or the design optimiser.

#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include "cdhd/device/geometry.hpp"
#include "cdhd/device/model.hpp"
#include "cdhd/device/workspace.hpp"

namespace cdhd::device {

using Vec4 = Eigen::Vector4d;

/// Margin reported when the pose cannot even be evaluated (the platform cannot close, a
/// degenerate configuration): worse than any computed margin in practice.
inline constexpr double kFailedMargin = -2.0;

/// Which sign test of the null vector t0 decides membership of the full workspace.
///
/// - kPhysical (the default): all 18 entries of t0 of one strict sign, so that every cable,
///   active and passive, can be held in tension (docs/model.md §6). This is the device's workspace.
/// - kPaperActiveOnly: a comparison criterion only, the closest account found of the paper's
///   Table II (docs/workspace.md). It tests the signs of the 8 active entries of t0 only, i.e.
///   of the null vector of the reduced matrix A_p^T = A11 − A12 A22^-1 A21 of the paper's
///   eq. 27 (docs/model.md §5, passive-cable elimination), and so lets passive cables push. It is
///   weaker than kPhysical (accepts every pose kPhysical accepts, and more). It lives here, in
///   the workspace model only: the master, the tension distribution and the design optimiser
///   never use it, and it is never a default.
enum class WorkspaceCriterion : std::uint8_t {
  kPhysical,
  kPaperActiveOnly,
};
/// "physical" or "paper-active-only" (the `cdhd workspace --criterion` spelling).
const char* to_string(WorkspaceCriterion c) noexcept;
/// Inverse of to_string; throws ConfigError naming the accepted spellings.
WorkspaceCriterion workspace_criterion_from_string(const std::string& s);

/// Sign margin of t0 under a criterion: min/max over the tested entries (all 18, or the 8
/// active ones), with the sign of those entries chosen so that their sum is positive; > 0
/// inside. `weakest` / `strongest` (optional) receive the 1-based cable of the smallest /
/// largest tested entry.
double criterion_margin(const Vec18& t0, WorkspaceCriterion c, int* weakest = nullptr,
                        int* strongest = nullptr) noexcept;

/// Box of orientations (rotation vector components, rad) and grasp ρ (rad).
struct OrientationRanges {
  Vec3 theta_lo = Vec3::Constant(-15.0 * std::numbers::pi / 180.0);
  Vec3 theta_hi = Vec3::Constant(15.0 * std::numbers::pi / 180.0);
  double rho_lo = 20.0 * std::numbers::pi / 180.0;
  double rho_hi = 35.0 * std::numbers::pi / 180.0;

  /// Symmetric box ±tilt for θx, θy and ±roll for θz.
  static OrientationRanges symmetric(double tilt, double roll, double rho_lo, double rho_hi);
  /// Fixed orientation θ over the grasp range (translational workspace).
  static OrientationRanges fixed(const Vec3& theta, double rho_lo, double rho_hi);
  /// Throws ConfigError naming the bad range.
  void validate() const;
};

/// The distinct corners [θx θy θz ρ] of the box (16 when every range has a width, fewer when
/// some are degenerate).
std::vector<Vec4> box_corners(const OrientationRanges& r);

/// Full-workspace margin of a pose under a criterion (kPhysical: min(t0)/max(t0)), or
/// kFailedMargin when statics fails.
struct PoseMargin {
  double margin = kFailedMargin;
  Status status = Status::kOk;
  int weakest_cable = -1;  // 1..18 (1..8 active-only): the tested entry of t0 that is smallest
  int strongest_cable = -1;
};
PoseMargin pose_margin(const Geometry& g, const Vec7& pose,
                       WrenchDefinition def = WrenchDefinition::kWholeHand,
                       WorkspaceCriterion criterion = WorkspaceCriterion::kPhysical) noexcept;

/// Margins of all box corners at one position.
struct CornerMargins {
  std::vector<Vec4> corners;
  std::vector<PoseMargin> margins;
  [[nodiscard]] double worst() const;
  [[nodiscard]] int worst_index() const;
};
CornerMargins corner_margins(const Geometry& g, const Vec3& position, const OrientationRanges& r,
                             WrenchDefinition def = WrenchDefinition::kWholeHand,
                             WorkspaceCriterion criterion = WorkspaceCriterion::kPhysical);

/// Membership of a pose in the full workspace.
bool in_full_workspace(const Geometry& g, const Vec7& pose, WrenchDefinition def,
                       WorkspaceCriterion criterion = WorkspaceCriterion::kPhysical) noexcept;
/// Membership of a position in the useful workspace of `corners` (early exit on the first
/// corner outside).
bool in_useful_workspace(const Geometry& g, const Vec3& position, const std::vector<Vec4>& corners,
                         WrenchDefinition def,
                         WorkspaceCriterion criterion = WorkspaceCriterion::kPhysical) noexcept;

/// Volume options with the geometry's frame as bounding box.
VolumeOptions frame_volume_options(const Geometry& g, VolumeOptions base = {});

/// Useful (or translational) workspace volume from `centre` (default: the geometry's centre).
VolumeResult useful_volume(const Geometry& g, const OrientationRanges& r, const VolumeOptions& opt,
                           WrenchDefinition def = WrenchDefinition::kWholeHand,
                           WorkspaceCriterion criterion = WorkspaceCriterion::kPhysical);
VolumeResult useful_volume(const Geometry& g, const OrientationRanges& r, const VolumeOptions& opt,
                           const Vec3& centre, WrenchDefinition def = WrenchDefinition::kWholeHand,
                           WorkspaceCriterion criterion = WorkspaceCriterion::kPhysical);

/// Central boundaries of the full workspace from the centre pose (the paper's Table II):
/// x, y, z searched to the frame, θ to ±90°, ρ in (0°, 90°).
struct BoundaryOptions {
  double length_tolerance = 0.5;                             // mm
  double angle_tolerance = 0.05 * std::numbers::pi / 180.0;  // rad
  int samples = 32;
  int threads = 2;
};
CentralBoundaries full_central_boundaries(
    const Geometry& g, const Vec7& centre_pose, const BoundaryOptions& opt = {},
    WrenchDefinition def = WrenchDefinition::kWholeHand,
    WorkspaceCriterion criterion = WorkspaceCriterion::kPhysical);

/// Largest symmetric orientation box at a position: the largest s with every corner of
/// (±s·tilt_ratio for θx, θy, ±s·roll_ratio for θz, ρ ∈ [rho_lo, rho_hi]) inside the full
/// workspace, searched by sampling and bisection in (0, s_max].
struct OrientationBox {
  double scale = 0.0;  // s (rad)
  double tilt = 0.0;   // s · tilt_ratio
  double roll = 0.0;   // s · roll_ratio
  bool reached_limit = false;
  bool gap = false;        // a larger box is inside again (the margin is not monotone in s)
  CornerMargins limiting;  // corner margins just beyond the boundary (what limits it)
};
OrientationBox largest_orientation_box(
    const Geometry& g, const Vec3& position, double tilt_ratio, double roll_ratio, double rho_lo,
    double rho_hi, double angle_tolerance = 0.01 * std::numbers::pi / 180.0,
    double s_max = 90.0 * std::numbers::pi / 180.0, int samples = 36,
    WrenchDefinition def = WrenchDefinition::kWholeHand,
    WorkspaceCriterion criterion = WorkspaceCriterion::kPhysical);

/// Smallest over largest singular value of A^T (17 x 18) at a pose: near 0 when A^T loses rank
/// (cables aligned so that a second null vector appears), where t0 and its sign test become
/// meaningless. 0 when the pose cannot be evaluated.
double statics_conditioning(const Geometry& g, const Vec7& pose,
                            WrenchDefinition def = WrenchDefinition::kWholeHand) noexcept;

}  // namespace cdhd::device
