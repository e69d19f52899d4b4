// Full, useful and translational workspace of a device geometry (docs/model.md §6).
#include "cdhd/device/workspace_model.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace cdhd::device {

const char* to_string(WorkspaceCriterion c) noexcept {
  switch (c) {
    case WorkspaceCriterion::kPhysical:
      return "physical";
    case WorkspaceCriterion::kPaperActiveOnly:
      return "paper-active-only";
  }
  return "?";
}

WorkspaceCriterion workspace_criterion_from_string(const std::string& s) {
  if (s == "physical") return WorkspaceCriterion::kPhysical;
  if (s == "paper-active-only") return WorkspaceCriterion::kPaperActiveOnly;
  throw ConfigError("workspace criterion",
                    "must be 'physical' or 'paper-active-only', not '" + s + "'");
}

double criterion_margin(const Vec18& t0, WorkspaceCriterion c, int* weakest,
                        int* strongest) noexcept {
  // kPhysical tests all 18 entries; kPaperActiveOnly (comparison only, see the header) the 8
  // active ones, the null vector of the reduced A_p^T of the paper's eq. 27.
  const Eigen::Index n = c == WorkspaceCriterion::kPaperActiveOnly ? 8 : 18;
  const auto tested = t0.head(n);
  const double sign = tested.sum() < 0.0 ? -1.0 : 1.0;
  Eigen::Index lo = 0, hi = 0;
  const double min = sign * (sign > 0 ? tested.minCoeff(&lo) : tested.maxCoeff(&lo));
  const double max = sign * (sign > 0 ? tested.maxCoeff(&hi) : tested.minCoeff(&hi));
  if (weakest) *weakest = static_cast<int>(lo) + 1;
  if (strongest) *strongest = static_cast<int>(hi) + 1;
  return max > 0.0 ? min / max : kFailedMargin;
}

OrientationRanges OrientationRanges::symmetric(double tilt, double roll, double rho_lo,
                                               double rho_hi) {
  OrientationRanges r;
  r.theta_lo = Vec3(-tilt, -tilt, -roll);
  r.theta_hi = Vec3(tilt, tilt, roll);
  r.rho_lo = rho_lo;
  r.rho_hi = rho_hi;
  return r;
}

OrientationRanges OrientationRanges::fixed(const Vec3& theta, double rho_lo, double rho_hi) {
  OrientationRanges r;
  r.theta_lo = r.theta_hi = theta;
  r.rho_lo = rho_lo;
  r.rho_hi = rho_hi;
  return r;
}

void OrientationRanges::validate() const {
  const char* names[3] = {"theta_x", "theta_y", "theta_z"};
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(theta_lo[k]) || !std::isfinite(theta_hi[k]) || theta_lo[k] > theta_hi[k]) {
      throw ConfigError(std::string(names[k]) + " range", "must be finite with min <= max");
    }
    if (std::abs(theta_lo[k]) >= std::numbers::pi || std::abs(theta_hi[k]) >= std::numbers::pi) {
      throw ConfigError(std::string(names[k]) + " range", "must lie within (-180°, 180°)");
    }
  }
  if (!std::isfinite(rho_lo) || !std::isfinite(rho_hi) || rho_lo > rho_hi || rho_lo <= 0.0 ||
      rho_hi >= 0.5 * std::numbers::pi) {
    throw ConfigError("rho range", "must satisfy 0° < min <= max < 90°");
  }
}

std::vector<Vec4> box_corners(const OrientationRanges& r) {
  std::vector<Vec4> out;
  const double lo[4] = {r.theta_lo.x(), r.theta_lo.y(), r.theta_lo.z(), r.rho_lo};
  const double hi[4] = {r.theta_hi.x(), r.theta_hi.y(), r.theta_hi.z(), r.rho_hi};
  for (int mask = 0; mask < 16; ++mask) {
    Vec4 c;
    bool duplicate = false;
    for (int k = 0; k < 4; ++k) {
      const bool upper = (mask >> k) & 1;
      if (upper && lo[k] == hi[k]) duplicate = true;
      c[k] = upper ? hi[k] : lo[k];
    }
    if (!duplicate) out.push_back(c);
  }
  return out;
}

PoseMargin pose_margin(const Geometry& g, const Vec7& pose, WrenchDefinition def,
                       WorkspaceCriterion criterion) noexcept {
  PoseMargin m;
  StaticsData d;
  m.status = statics(g, pose, def, d);
  if (m.status != Status::kOk) return m;
  const double margin = criterion_margin(d.ns.t0, criterion, &m.weakest_cable, &m.strongest_cable);
  m.margin = std::max(margin, kFailedMargin);
  return m;
}

double CornerMargins::worst() const {
  const int i = worst_index();
  return i < 0 ? kFailedMargin : margins[static_cast<std::size_t>(i)].margin;
}

int CornerMargins::worst_index() const {
  int best = -1;
  for (std::size_t i = 0; i < margins.size(); ++i) {
    if (best < 0 || margins[i].margin < margins[static_cast<std::size_t>(best)].margin)
      best = static_cast<int>(i);
  }
  return best;
}

namespace {
Vec7 corner_pose(const Vec3& x, const Vec4& c) {
  Vec7 p;
  p << x, c;
  return p;
}
}  // namespace

CornerMargins corner_margins(const Geometry& g, const Vec3& position, const OrientationRanges& r,
                             WrenchDefinition def, WorkspaceCriterion criterion) {
  CornerMargins out;
  out.corners = box_corners(r);
  out.margins.reserve(out.corners.size());
  for (const auto& c : out.corners) {
    out.margins.push_back(pose_margin(g, corner_pose(position, c), def, criterion));
  }
  return out;
}

namespace {
bool inside(const StaticsData& d, WorkspaceCriterion criterion) noexcept {
  if (criterion == WorkspaceCriterion::kPhysical) return d.ns.inside;
  return criterion_margin(d.ns.t0, criterion) > 0.0;
}
}  // namespace

bool in_full_workspace(const Geometry& g, const Vec7& pose, WrenchDefinition def,
                       WorkspaceCriterion criterion) noexcept {
  StaticsData d;
  return statics(g, pose, def, d) == Status::kOk && inside(d, criterion);
}

bool in_useful_workspace(const Geometry& g, const Vec3& position, const std::vector<Vec4>& corners,
                         WrenchDefinition def, WorkspaceCriterion criterion) noexcept {
  StaticsData d;
  for (const auto& c : corners) {
    if (statics(g, corner_pose(position, c), def, d) != Status::kOk || !inside(d, criterion)) {
      return false;
    }
  }
  return true;
}

VolumeOptions frame_volume_options(const Geometry& g, VolumeOptions base) {
  base.box_min = g.spec().frame.min;
  base.box_max = g.spec().frame.max;
  return base;
}

VolumeResult useful_volume(const Geometry& g, const OrientationRanges& r, const VolumeOptions& opt,
                           WrenchDefinition def, WorkspaceCriterion criterion) {
  return useful_volume(g, r, opt, g.spec().centre, def, criterion);
}

VolumeResult useful_volume(const Geometry& g, const OrientationRanges& r, const VolumeOptions& opt,
                           const Vec3& centre, WrenchDefinition def, WorkspaceCriterion criterion) {
  r.validate();
  const std::vector<Vec4> corners = box_corners(r);
  return star_volume(
      [&](const Vec3& x) { return in_useful_workspace(g, x, corners, def, criterion); }, centre,
      opt);
}

CentralBoundaries full_central_boundaries(const Geometry& g, const Vec7& centre_pose,
                                          const BoundaryOptions& opt, WrenchDefinition def,
                                          WorkspaceCriterion criterion) {
  const double half_pi = 0.5 * std::numbers::pi;
  Vec7 lo, hi, tol;
  lo << g.spec().frame.min, Vec3::Constant(-half_pi), 1e-6;
  hi << g.spec().frame.max, Vec3::Constant(half_pi), half_pi - 1e-6;
  tol << Vec3::Constant(opt.length_tolerance), Vec3::Constant(opt.angle_tolerance),
      opt.angle_tolerance;
  return central_boundaries([&](const Vec7& p) { return in_full_workspace(g, p, def, criterion); },
                            centre_pose, lo, hi, tol, opt.samples, opt.threads);
}

OrientationBox largest_orientation_box(const Geometry& g, const Vec3& position, double tilt_ratio,
                                       double roll_ratio, double rho_lo, double rho_hi,
                                       double angle_tolerance, double s_max, int samples,
                                       WrenchDefinition def, WorkspaceCriterion criterion) {
  if (!(tilt_ratio >= 0.0 && roll_ratio >= 0.0 && tilt_ratio + roll_ratio > 0.0)) {
    throw ConfigError("orientation box", "ratios must be >= 0 and not both 0");
  }
  // Keep every corner angle below 90°.
  s_max = std::min(s_max, 0.5 * std::numbers::pi / std::max(tilt_ratio, roll_ratio));
  auto box = [&](double s) {
    return OrientationRanges::symmetric(s * tilt_ratio, s * roll_ratio, rho_lo, rho_hi);
  };
  auto box_inside = [&](double s) {
    return corner_margins(g, position, box(s), def, criterion).worst() > 0.0;
  };
  OrientationBox out;
  if (!box_inside(0.0)) {
    out.limiting = corner_margins(g, position, box(0.0), def, criterion);
    return out;
  }
  const RayMarch m = march_ray(box_inside, s_max, {angle_tolerance, samples});
  out.scale = m.inside;
  out.tilt = m.inside * tilt_ratio;
  out.roll = m.inside * roll_ratio;
  out.reached_limit = m.reached_limit;
  out.gap = m.gap;
  out.limiting =
      corner_margins(g, position, box(std::min(s_max, m.inside + angle_tolerance)), def, criterion);
  return out;
}

double statics_conditioning(const Geometry& g, const Vec7& pose, WrenchDefinition def) noexcept {
  IpkResult k;
  if (ipk(g, pose, k) != Status::kOk) return 0.0;
  Mat18 a_so;
  Mat17x18 at;
  equilibrium_matrix(g, k, a_so);
  wrench_matrix(g, k, a_so, def, at);
  if (!at.allFinite()) return 0.0;
  const Eigen::JacobiSVD<Eigen::Matrix<double, 18, 17>> svd(at.transpose());
  const auto& sv = svd.singularValues();
  return sv[0] > 0.0 ? sv[16] / sv[0] : 0.0;
}

}  // namespace cdhd::device
