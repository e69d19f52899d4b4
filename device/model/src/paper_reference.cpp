#include "cdhd/device/paper_reference.hpp"

#include <algorithm>

namespace cdhd::device::paper {
namespace {

Eigen::MatrixXd pinv(const Eigen::MatrixXd& a) {
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::VectorXd& sv = svd.singularValues();
  const double cutoff = 1e-12 * sv[0];
  Eigen::MatrixXd s_inv = Eigen::MatrixXd::Zero(a.cols(), a.rows());
  for (Eigen::Index i = 0; i < sv.size(); ++i)
    if (sv[i] > cutoff) s_inv(i, i) = 1.0 / sv[i];
  return svd.matrixV() * s_inv * svd.matrixU().transpose();
}

// λ rule at scale s: the smallest tensions with one cable at t_min.
Eigen::VectorXd min_tensions(const Eigen::VectorXd& tp, const Eigen::VectorXd& t0, double t_min) {
  double lambda = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < tp.size(); ++i) lambda = std::max(lambda, (t_min - tp[i]) / t0[i]);
  return tp + lambda * t0;
}

}  // namespace

Tensions distribute(const Eigen::MatrixXd& at, const Eigen::VectorXd& f, double t_min, double t_max,
                    double tol) {
  Tensions out;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(at, Eigen::ComputeFullV);
  out.t0 = svd.matrixV().col(at.cols() - 1);
  if (out.t0.sum() < 0) out.t0 = -out.t0;
  if (out.t0.minCoeff() <= 0.0) return out;
  const Eigen::MatrixXd at_pinv = pinv(at);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(at.rows());
  b.head(f.size()) = f;
  const Eigen::VectorXd tp = at_pinv * b;
  out.t = min_tensions(tp, out.t0, t_min);
  out.scale = 1.0;
  if (out.t.maxCoeff() <= t_max) {
    out.feasible = true;
    return out;
  }
  double lo = 0.0, hi = 1.0;
  if (min_tensions(0.0 * tp, out.t0, t_min).maxCoeff() > t_max) return out;
  while (hi - lo > tol) {
    const double mid = 0.5 * (lo + hi);
    if (min_tensions(mid * tp, out.t0, t_min).maxCoeff() <= t_max)
      lo = mid;
    else
      hi = mid;
  }
  out.scale = lo;
  out.t = min_tensions(lo * tp, out.t0, t_min);
  out.feasible = true;
  return out;
}

Eigen::MatrixXd wrench_matrix(const Geometry& g, const Vec7& p, WrenchDefinition def) {
  StaticsData d;
  if (ipk(g, p, d.kin) != Status::kOk) return Eigen::MatrixXd();
  equilibrium_matrix(g, d.kin, d.a_so);
  wrench_matrix(g, d.kin, d.a_so, def, d.at);
  return Eigen::MatrixXd(d.at);
}

DpkResult dpk(const Geometry& g, const Vec8& q, const Vec7& guess, int max_iterations,
              double step_tolerance, WrenchDefinition def) {
  DpkResult out;
  out.p = guess;
  IpkResult k;
  for (int it = 1; it <= max_iterations; ++it) {
    if (ipk(g, out.p, k) != Status::kOk) return out;
    const Eigen::MatrixXd at = wrench_matrix(g, out.p, def);
    const Eigen::MatrixXd a11 = at.block(0, 0, 7, 8), a12 = at.block(0, 8, 7, 10);
    const Eigen::MatrixXd a21 = at.block(7, 0, 10, 8), a22 = at.block(7, 8, 10, 10);
    const Eigen::MatrixXd ap_t = a11 - a12 * a22.inverse() * a21;
    const Eigen::MatrixXd ap = ap_t.transpose();
    const Eigen::VectorXd r = Eigen::VectorXd(q - k.q);
    const Eigen::VectorXd delta = -pinv(ap) * r;
    out.p.head<3>() += delta.head(3);
    const Mat3 R =
        rotation_from_vector(Vec3(delta.segment(3, 3))) * rotation_from_vector(out.p.segment<3>(3));
    out.p.segment<3>(3) = vector_from_rotation(R);
    out.p[6] += delta[6];
    out.iterations = it;
    if (delta.lpNorm<Eigen::Infinity>() < step_tolerance) {
      out.converged = true;
      break;
    }
  }
  if (ipk(g, out.p, k) == Status::kOk) out.residual = (q - k.q).norm();
  return out;
}

}  // namespace cdhd::device::paper
