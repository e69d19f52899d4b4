#include "cdhd/device/model.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace cdhd::device {
namespace {

// Body indices of C1..C6 in Mat3x6 columns.
constexpr int kC1 = 0, kC2 = 1, kC3 = 2, kC4 = 3, kC5 = 4, kC6 = 5;

constexpr std::array<CableEnds, 18> kCables{{
    {-1, kC1, 0},
    {-1, kC1, 1},
    {-1, kC2, 2},
    {-1, kC2, 3},  // 1-4: frame - handle
    {-1, kC3, 4},
    {-1, kC4, 5},
    {-1, kC5, 6},
    {-1, kC6, 7},  // 5-8: frame - fingers, nodes
    {kC3, kC5, -1},
    {kC4, kC5, -1},  // 9, 10
    {kC4, kC6, -1},
    {kC3, kC6, -1},  // 11, 12
    {kC1, kC5, -1},  // 13
    {kC1, kC3, -1},
    {kC1, kC4, -1},  // 14, 15
    {kC2, kC6, -1},  // 16
    {kC2, kC3, -1},
    {kC2, kC4, -1},  // 17, 18
}};

inline Mat3 skew(const Vec3& v) {
  Mat3 s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

// Node in the symmetry plane at distance lh from c_h and lf from c_f (docs/model.md §2), written
// with atan2/acos instead of the tangent half-angle so that w + d_y = 0 is harmless.
inline bool node_point(const Vec3& c_h, double lh, const Vec3& c_f, double lf, double sign,
                       Vec3& out) {
  const Vec3 d = c_f - c_h;
  const double r = std::hypot(d.y(), d.z());
  const double w = (d.squaredNorm() + lh * lh - lf * lf) / (2.0 * lh);
  if (!(r > 1e-12) || !(std::abs(w) <= r)) return false;
  const double phi = std::atan2(d.z(), d.y()) + sign * std::acos(w / r);
  out = c_h + lh * Vec3(0.0, std::cos(phi), std::sin(phi));
  return true;
}

// Rows of A_so.
constexpr int kRowFH = 0, kRowTauH = 3, kRowC3 = 6, kRowC4 = 9, kRowC5 = 12, kRowC6 = 15;

}  // namespace

const char* to_string(Status s) noexcept {
  switch (s) {
    case Status::kOk:
      return "ok";
    case Status::kNoClosure:
      return "platform cannot close";
    case Status::kNonFinite:
      return "non-finite input";
    case Status::kSingular:
      return "singular configuration";
    case Status::kOutsideWorkspace:
      return "outside the full workspace";
    case Status::kPretensionInfeasible:
      return "pretension infeasible";
    case Status::kNotConverged:
      return "not converged";
  }
  return "unknown";
}

const std::array<CableEnds, 18>& cable_table() noexcept {
  return kCables;
}

Mat3 rotation_from_vector(const Vec3& theta) noexcept {
  const double angle = theta.norm();
  if (angle < 1e-12) return Mat3::Identity() + skew(theta);
  return Eigen::AngleAxisd(angle, theta / angle).toRotationMatrix();
}

Vec3 vector_from_rotation(const Mat3& R) noexcept {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Status platform_local(const Geometry& g, double rho, Mat3x6& local) noexcept {
  if (!std::isfinite(rho)) return Status::kNonFinite;
  const double h = g.h(), m = g.m();
  const double zf = g.gz() - h;
  const double s = std::sin(rho), c = std::cos(rho);
  local.col(kC1) = Vec3(0, 0, h);
  local.col(kC2) = Vec3(0, 0, -h);
  local.col(kC3) = Vec3(m * s, m * c, zf);
  local.col(kC4) = Vec3(-m * s, m * c, zf);
  const auto& p = g.spec().passive;
  Vec3 c5, c6;
  if (!node_point(local.col(kC1), p.l13, local.col(kC3), p.l9, +1.0, c5)) return Status::kNoClosure;
  if (!node_point(local.col(kC2), p.l16, local.col(kC3), p.l11, -1.0, c6))
    return Status::kNoClosure;
  local.col(kC5) = c5;
  local.col(kC6) = c6;
  return Status::kOk;
}

namespace {

Status ipk_rotation(const Geometry& g, const Vec3& x, const Mat3& R, double rho,
                    IpkResult& out) noexcept {
  if (const Status s = platform_local(g, rho, out.local); s != Status::kOk) return s;
  out.R = R;
  out.rho = rho;
  out.world = (R * out.local).colwise() + x;
  for (int j = 0; j < 8; ++j) {
    out.q[j] = (g.anchor(j) - out.world.col(kCables[j].b)).norm();
    if (!(out.q[j] > 1e-9)) return Status::kSingular;
  }
  return Status::kOk;
}

}  // namespace

Status ipk(const Geometry& g, const Vec7& p, IpkResult& out) noexcept {
  if (!p.allFinite()) return Status::kNonFinite;
  return ipk_rotation(g, p.head<3>(), rotation_from_vector(p.segment<3>(3)), p[6], out);
}

Status ipk(const Geometry& g, const Vec3& x, const Mat3& R, double rho, IpkResult& out) noexcept {
  if (!x.allFinite() || !R.allFinite() || !std::isfinite(rho)) return Status::kNonFinite;
  return ipk_rotation(g, x, R, rho, out);
}

void equilibrium_matrix(const Geometry& g, const IpkResult& k, Mat18& a) noexcept {
  a.setZero();
  const Vec3 x = 0.5 * (k.world.col(kC1) + k.world.col(kC2));
  auto add_force = [&](int body, int col, const Vec3& u) {
    if (body == kC1 || body == kC2) {
      a.block<3, 1>(kRowFH, col) += u;
      a.block<3, 1>(kRowTauH, col) += (k.world.col(body) - x).cross(u);
    } else {
      a.block<3, 1>(kRowC3 + 3 * (body - kC3), col) += u;
    }
  };
  for (int i = 0; i < 18; ++i) {
    const auto& c = kCables[i];
    if (c.anchor >= 0) {
      const Vec3 d = g.anchor(c.anchor) - k.world.col(c.b);
      add_force(c.b, i, d / d.norm());
    } else {
      const Vec3 d = k.world.col(c.b) - k.world.col(c.a);
      const Vec3 u = d / d.norm();
      add_force(c.a, i, u);
      add_force(c.b, i, -u);
    }
  }
}

void wrench_matrix(const Geometry& g, const IpkResult& k, const Mat18& a, WrenchDefinition def,
                   Mat17x18& at) noexcept {
  const Mat3& R = k.R;
  const double m = g.m();
  // Finger frames: g_i2 along the axis, g_i3 from the finger to the axis, g_i1 = g_i3 x g_i2.
  const Vec3 g2 = R.col(2);
  const Vec3 l3 = k.local.col(kC3), l4 = k.local.col(kC4);
  const Vec3 g13 = R * Vec3(-l3.x(), -l3.y(), 0).normalized();
  const Vec3 g23 = R * Vec3(-l4.x(), -l4.y(), 0).normalized();
  const Vec3 g11 = g13.cross(g2), g21 = g23.cross(g2);

  const auto fh = a.middleRows<3>(kRowFH);
  const auto th = a.middleRows<3>(kRowTauH);
  const auto f3 = a.middleRows<3>(kRowC3);
  const auto f4 = a.middleRows<3>(kRowC4);
  const Eigen::Matrix<double, 1, 18> tau3 = m * (g11.transpose() * f3 + g21.transpose() * f4);
  const Eigen::Matrix<double, 1, 18> taur = m * (g21.transpose() * f4 - g11.transpose() * f3);

  if (def == WrenchDefinition::kWholeHand) {
    const Vec3 x = 0.5 * (k.world.col(kC1) + k.world.col(kC2));
    at.middleRows<3>(0) = fh + f3 + f4;
    at.middleRows<3>(3) = th + skew(k.world.col(kC3) - x) * f3 + skew(k.world.col(kC4) - x) * f4;
  } else {
    Eigen::Matrix<double, 3, 18> local = R.transpose() * th;  // rows τ1, τ2, (0)
    local.row(2) = tau3;
    at.middleRows<3>(0) = fh;
    at.middleRows<3>(3) = R * local;
  }
  at.row(6) = taur;
  at.row(7) = g2.transpose() * f3;
  at.row(8) = g13.transpose() * f3;
  at.row(9) = g2.transpose() * f4;
  at.row(10) = g23.transpose() * f4;
  at.middleRows<3>(11) = a.middleRows<3>(kRowC5);
  at.middleRows<3>(14) = a.middleRows<3>(kRowC6);
}

namespace {

// Eliminates the passive tensions (docs/model.md §5): A22 t_p = -A21 t_a, so t_p = -X t_a with
// X = A22^-1 A21, and A_p^T = A11 - A12 X maps active tensions to the wrench.
Status eliminate_passive(const Mat17x18& at, Eigen::Matrix<double, 10, 8>& x,
                         Mat8x7& a_p) noexcept {
  const Eigen::PartialPivLU<Eigen::Matrix<double, 10, 10>> lu(at.block<10, 10>(7, 8));
  const auto pivots = lu.matrixLU().diagonal().cwiseAbs();
  if (!(pivots.minCoeff() > 1e-12 * pivots.maxCoeff())) return Status::kSingular;
  x = lu.solve(at.block<10, 8>(7, 0));
  a_p = (at.block<7, 8>(0, 0) - at.block<7, 10>(0, 8) * x).transpose();
  return a_p.allFinite() ? Status::kOk : Status::kSingular;
}

}  // namespace

namespace {

// A22 X = A21 through the block structure of A22 (docs/model.md §1 topology). Rows of A^T 7..16 are
// the finger normal rows of C3 (7, 8) and C4 (9, 10), then C5 (11..13) and C6 (14..16);
// passive column 8 + k is cable 9 + k. The C5 rows involve only cables 9, 10, 13 and the C6
// rows only 11, 12, 16 (two 3x3 systems); given those, the C3 rows leave cables 14, 17 and the
// C4 rows 15, 18 (two 2x2 systems). Singular exactly when a block is.
// Small blocks by their explicit inverse (cofactors): a generic LU solve with eight right-hand
// sides costs more than the whole block elimination.
// The block's passive columns `cols` of A^T solved for and written to their rows of x (column
// 8 + k is row k); x is left alone when the block is singular.
template <int N>
bool solve_block(const Mat17x18& at, int row, const std::array<int, N>& cols,
                 const Eigen::Matrix<double, N, 8>& rhs, Eigen::Matrix<double, 10, 8>& x) noexcept {
  Eigen::Matrix<double, N, N> m;
  for (int j = 0; j < N; ++j) {
    m.col(j) = at.template block<N, 1>(row, cols[static_cast<std::size_t>(j)]);
  }
  const double scale = m.cwiseAbs().maxCoeff();
  const double det = m.determinant();
  double scale_n = scale;
  for (int i = 1; i < N; ++i) scale_n *= scale;
  if (!(std::abs(det) > 1e-12 * scale_n)) return false;
  const Eigen::Matrix<double, N, 8> xn = m.inverse().lazyProduct(rhs);
  for (int j = 0; j < N; ++j) x.row(cols[static_cast<std::size_t>(j)] - 8) = xn.row(j);
  return true;
}

Status eliminate_passive_blocks(const Mat17x18& at, Eigen::Matrix<double, 10, 8>& x,
                                Mat8x7& a_p) noexcept {
  constexpr int kC3Rows = 7, kC4Rows = 9, kC5Rows = 11, kC6Rows = 14;
  // x rows: cable 9 + k is row k. C5 and C6 first, then C3 and C4 given them.
  if (!solve_block<3>(at, kC5Rows, {8, 9, 12}, at.block<3, 8>(kC5Rows, 0), x) ||
      !solve_block<3>(at, kC6Rows, {10, 11, 15}, at.block<3, 8>(kC6Rows, 0), x)) {
    return Status::kSingular;
  }
  const Eigen::Matrix<double, 2, 8> rhs3 = at.block<2, 8>(kC3Rows, 0) -
                                           at.block<2, 1>(kC3Rows, 8) * x.row(0) -
                                           at.block<2, 1>(kC3Rows, 11) * x.row(3);
  const Eigen::Matrix<double, 2, 8> rhs4 = at.block<2, 8>(kC4Rows, 0) -
                                           at.block<2, 1>(kC4Rows, 9) * x.row(1) -
                                           at.block<2, 1>(kC4Rows, 10) * x.row(2);
  if (!solve_block<2>(at, kC3Rows, {13, 16}, rhs3, x) ||
      !solve_block<2>(at, kC4Rows, {14, 17}, rhs4, x)) {
    return Status::kSingular;
  }
  a_p = (at.block<7, 8>(0, 0) - at.block<7, 10>(0, 8).lazyProduct(x)).transpose();
  return a_p.allFinite() && x.allFinite() ? Status::kOk : Status::kSingular;
}

/// The null vector's sign (positive sum), unit length, margin and "inside" from t0.
Status finish_null_vector(NullSpace& out) noexcept {
  if (out.t0.sum() < 0) out.t0 = -out.t0;
  out.t0 /= out.t0.norm();
  const double lo = out.t0.minCoeff(), hi = out.t0.maxCoeff();
  out.margin = lo / hi;
  out.inside = lo > 0.0;
  return Status::kOk;
}

}  // namespace

Status null_vector(const Mat17x18& at, NullSpace& out) noexcept {
  out.inside = false;
  out.margin = -1.0;
  if (!at.allFinite()) return Status::kNonFinite;
  if (const Status s = eliminate_passive(at, out.x, out.a_p); s != Status::kOk) return s;
  // Active part: the null vector of A_p^T (7x8) is the last column of Q in A_p = Q R.
  out.qr.compute(out.a_p);
  const auto diag = out.qr.matrixQR().diagonal().cwiseAbs();
  if (!(diag.minCoeff() > 1e-12 * diag.maxCoeff())) return Status::kSingular;
  Vec8 e = Vec8::Zero();
  e[7] = 1.0;
  const Vec8 ta = out.qr.householderQ() * e;
  out.t0.head<8>() = ta;
  out.t0.tail<10>() = -out.x * ta;
  return finish_null_vector(out);
}

Status velocity_map(const Mat17x18& at, Mat8x7& a_p) noexcept {
  Eigen::Matrix<double, 10, 8> x;
  return eliminate_passive(at, x, a_p);
}

Status distribute(const Mat17x18& at, const NullSpace& ns, const Vec7& f, double t_min,
                  double t_max, Tensions& out) noexcept {
  if (!f.allFinite()) return Status::kNonFinite;
  if (!ns.inside) return Status::kOutsideWorkspace;
  const Vec18& t0 = ns.t0;
  // A particular solution of A^T t = [f; 0]: active part the minimum-norm solution of
  // A_p^T t_a = f (A_p = Q R, so t_a = Q1 R1^-T f), passive part -X t_a. Any particular
  // solution gives the same line t_f + λ t0, hence the same final tensions.
  Vec8 y = Vec8::Zero();
  y.head<7>() = ns.qr.matrixQR()
                    .topLeftCorner<7, 7>()
                    .template triangularView<Eigen::Upper>()
                    .transpose()
                    .solve(f);
  Vec18 tf;
  tf.head<8>() = ns.qr.householderQ() * y;
  tf.tail<10>() = -ns.x * tf.head<8>();

  // t(s, λ) = s t_f + λ t0; per cable λ ∈ [lo_i - s b_i, hi_i - s b_i].
  Vec18 lo, hi, bb;
  for (int i = 0; i < 18; ++i) {
    lo[i] = t_min / t0[i];
    hi[i] = t_max / t0[i];
    bb[i] = tf[i] / t0[i];
  }
  if (lo.maxCoeff() > hi.minCoeff()) {
    out.scale = 0.0;
    out.lambda = lo.maxCoeff();
    out.t = out.lambda * t0;
    out.residual = (at * out.t).norm();
    return Status::kPretensionInfeasible;
  }
  // Largest s ∈ [0, 1] with max_i(lo_i - s b_i) <= min_j(hi_j - s b_j): every pair (i, j)
  // gives s (b_j - b_i) <= hi_j - lo_i.
  double s = 1.0;
  for (int i = 0; i < 18; ++i) {
    for (int j = 0; j < 18; ++j) {
      const double slope = bb[j] - bb[i];
      if (slope > 0.0) s = std::min(s, (hi[j] - lo[i]) / slope);
    }
  }
  s = std::max(s, 0.0);
  double lambda = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < 18; ++i) lambda = std::max(lambda, lo[i] - s * bb[i]);
  out.scale = s;
  out.lambda = lambda;
  out.t = (s * tf + lambda * t0).cwiseMax(t_min).cwiseMin(t_max);  // rounding only
  Vec17 target = Vec17::Zero();
  target.head<7>() = s * f;
  out.residual = (at * out.t - target).norm();
  return Status::kOk;
}

Status statics(const Geometry& g, const Vec7& p, WrenchDefinition def, StaticsData& d) noexcept {
  if (const Status s = ipk(g, p, d.kin); s != Status::kOk) return s;
  equilibrium_matrix(g, d.kin, d.a_so);
  wrench_matrix(g, d.kin, d.a_so, def, d.at);
  return null_vector(d.at, d.ns);
}

Status statics_from_ipk(const Geometry& g, WrenchDefinition def, StaticsData& d) noexcept {
  equilibrium_matrix(g, d.kin, d.a_so);
  wrench_matrix(g, d.kin, d.a_so, def, d.at);
  NullSpace& out = d.ns;
  out.inside = false;
  out.margin = -1.0;
  if (!d.at.allFinite()) return Status::kNonFinite;
  if (const Status s = eliminate_passive_blocks(d.at, out.x, out.a_p); s != Status::kOk) return s;
  // As null_vector: the active part of t0 is the last column of Q in A_p = Q R, here
  // Q e_8 = H_0 ... H_6 e_8 with fixed loops.
  out.qr.compute(out.a_p);
  const auto diag = out.qr.matrixQR().diagonal().cwiseAbs();
  if (!(diag.minCoeff() > 1e-12 * diag.maxCoeff())) return Status::kSingular;
  const Mat8x7& m = out.qr.matrixQR();
  Vec8 ta = Vec8::Zero();
  ta[7] = 1.0;
  for (int k = 6; k >= 0; --k) {
    double w = ta[k];
    for (int i = k + 1; i < 8; ++i) w += m(i, k) * ta[i];
    w *= out.qr.hCoeffs()[k];
    ta[k] -= w;
    for (int i = k + 1; i < 8; ++i) ta[i] -= w * m(i, k);
  }
  out.t0.head<8>() = ta;
  out.t0.tail<10>() = -out.x.lazyProduct(ta);
  return finish_null_vector(out);
}

Vec7 centre_pose(const Geometry& g) noexcept {
  Vec7 p = Vec7::Zero();
  p.head<3>() = g.spec().centre;
  p[6] = 0.5 * (g.spec().rho_min + g.spec().rho_max);
  return p;
}

namespace {

// Gauss-Newton on |q - IPK(p)|^2 with the exact Jacobian dq/dp = -A_p (angular part as a
// world-frame rotation increment), with backtracking so a step never leaves the set where
// the platform closes. `max_step` bounds each step (cold starts).
Status gauss_newton(const Geometry& g, const Vec8& q, const Vec7& guess, const DpkOptions& opt,
                    double max_step, DpkResult& out) noexcept {
  out = DpkResult{};
  out.p = guess;
  if (!q.allFinite() || !guess.allFinite()) return Status::kNonFinite;
  Vec3 x = guess.head<3>();
  Mat3 R = rotation_from_vector(guess.segment<3>(3));
  double rho = guess[6];
  IpkResult k, k_new;
  if (const Status s = ipk_rotation(g, x, R, rho, k); s != Status::kOk) return s;
  Vec8 r = q - k.q;
  double res = r.norm();
  Mat18 a_so;
  Mat17x18 at;
  Mat8x7 a_p;
  Eigen::Matrix<double, 10, 8> xp;
  Eigen::LDLT<Eigen::Matrix<double, 7, 7>> ldlt;
  Status status = Status::kNotConverged;
  bool refresh = true;  // re-evaluate the Jacobian before the next step
  for (int it = 1; it <= opt.max_iterations; ++it) {
    const bool fresh = refresh;
    if (refresh) {
      equilibrium_matrix(g, k, a_so);
      wrench_matrix(g, k, a_so, opt.wrench, at);
      if (const Status s = eliminate_passive(at, xp, a_p); s != Status::kOk) {
        status = s;
        break;
      }
      ldlt.compute(a_p.transpose() * a_p);
      refresh = false;
    }
    Vec7 delta = -ldlt.solve(a_p.transpose() * r);
    if (!delta.allFinite()) {
      status = Status::kSingular;
      break;
    }
    const double n = delta.lpNorm<Eigen::Infinity>();
    if (n > max_step) delta *= max_step / n;
    bool accepted = false;
    Vec3 x_new;
    Mat3 R_new;
    double rho_new = rho;
    for (int half = 0; half < 12 && !accepted; ++half, delta *= 0.5) {
      x_new = x + delta.head<3>();
      R_new = rotation_from_vector(delta.segment<3>(3)) * R;
      rho_new = rho + delta[6];
      if (ipk_rotation(g, x_new, R_new, rho_new, k_new) != Status::kOk) continue;
      const double res_new = (q - k_new.q).norm();
      accepted = res_new <= res * (1.0 + 1e-9) + 1e-12;
      if (accepted) res = res_new;
    }
    out.iterations = it;
    if (!accepted) {
      if (fresh) break;  // no descent even along the exact Gauss-Newton direction
      refresh = true;
      continue;
    }
    x = x_new;
    // Re-orthonormalise: repeated products drift by ~1e-16 per step.
    R = Eigen::Quaterniond(R_new).normalized().toRotationMatrix();
    rho = rho_new;
    k = k_new;
    r = q - k.q;
    const double step = delta.lpNorm<Eigen::Infinity>();
    if (step < opt.step_tolerance) {
      status = Status::kOk;
      break;
    }
    // Large steps get a new Jacobian (Gauss-Newton); small ones reuse it (a chord step
    // contracts by ~|step| x curvature, far below 1 once the step is this small).
    refresh = step > opt.jacobian_refresh;
  }
  out.p.head<3>() = x;
  out.p.segment<3>(3) = vector_from_rotation(R);
  out.p[6] = rho;
  out.residual = res;
  out.converged = status == Status::kOk;
  return status;
}

}  // namespace

Status dpk(const Geometry& g, const Vec8& q, const Vec7& guess, const DpkOptions& opt,
           DpkResult& out) noexcept {
  return gauss_newton(g, q, guess, opt, 1e9, out);
}

Status dpk_cold(const Geometry& g, const Vec8& q, const DpkOptions& opt, DpkResult& out) noexcept {
  // A cold start takes bounded steps from a few spread starts and keeps the best fit.
  constexpr double kDeg = std::numbers::pi / 180.0;
  const Vec7 c = centre_pose(g);
  DpkOptions cold = opt;
  cold.max_iterations = std::max(opt.max_iterations, 100);
  const std::array<Vec3, 5> spins{Vec3(0, 0, 0), Vec3(0, 0, 30 * kDeg), Vec3(0, 0, -30 * kDeg),
                                  Vec3(30 * kDeg, 0, 0), Vec3(-30 * kDeg, 0, 0)};
  DpkResult best, trial;
  Status best_status = Status::kNotConverged;
  best.residual = std::numeric_limits<double>::infinity();
  for (const Vec3& spin : spins) {
    Vec7 start = c;
    start.segment<3>(3) = spin;
    const Status s = gauss_newton(g, q, start, cold, 20.0, trial);
    if (trial.residual < best.residual && (s == Status::kOk || s == Status::kNotConverged)) {
      best = trial;
      best_status = s;
    }
    // A consistent fit (sub-micrometre per cable) is the pose: stop searching.
    if (s == Status::kOk && trial.residual < 1e-3) break;
  }
  out = best;
  return best_status;
}

}  // namespace cdhd::device
