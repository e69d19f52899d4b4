// God-object proxy of one contact point.
#include "cdhd/remote/proxy.hpp"

#include <Eigen/LU>
#include <array>
#include <cmath>

namespace cdhd::remote {

void ProxyPoint::reset(const Vec3& point) noexcept {
  proxy_ = point;
  initialised_ = true;
  slipping_ = false;
}

bool ProxyPoint::move(const Scene& scene, const Vec3& from, const Vec3& target, Vec3& to,
                      SegmentHit& hit, int& object) const noexcept {
  if ((target - from).squaredNorm() <= 0.0) {
    to = target;
    return false;
  }
  if (!scene.segment_cast(from, target, hit, object)) {
    to = target;
    return false;
  }
  to = hit.point + scene.proxy_epsilon * hit.normal;  // stand off the surface
  return true;
}

ProxyResult ProxyPoint::step(const Scene& scene, const Vec3& point, const Vec3& velocity) noexcept {
  ProxyResult r;
  r.point = point;
  if (!initialised_ || !point.allFinite() || !proxy_.allFinite()) reset(point);
  const double eps = scene.proxy_epsilon;
  const Vec3 start = proxy_;

  // 1. Towards the point until the first surface.
  SegmentHit h1;
  int o1 = -1;
  Vec3 p;
  if (!move(scene, start, point, p, h1, o1)) {
    proxy_ = point;
    slipping_ = false;
    r.proxy = point;
    return r;
  }
  const Vec3 n1 = h1.normal;
  r.contact = true;
  r.object = o1;
  r.constraints = 1;
  r.normal = n1;
  r.depth = std::max(0.0, (h1.point - point).dot(n1));

  // 2. Slide on the first constraint plane towards the point's projection on it.
  const Vec3 g1 = point - ((point - h1.point).dot(n1) - eps) * n1;
  Vec3 free_goal;
  SegmentHit h2;
  int o2 = -1;
  Vec3 q;
  std::array<Vec3, 3> normals{n1, Vec3::Zero(), Vec3::Zero()};
  std::array<int, 3> objects{o1, -1, -1};
  if (move(scene, p, g1, q, h2, o2)) {
    r.constraints = 2;
    normals[1] = h2.normal;
    objects[1] = o2;
    Vec3 dir = n1.cross(h2.normal);
    const double len = dir.norm();
    if (len < 1e-9) {
      free_goal = q;  // parallel planes: wedged
    } else {
      // 3. Slide along the line where the two planes meet.
      dir /= len;
      const Vec3 g2 = q + (point - q).dot(dir) * dir;
      SegmentHit h3;
      int o3 = -1;
      Vec3 s;
      if (move(scene, q, g2, s, h3, o3)) {
        r.constraints = 3;
        normals[2] = h3.normal;
        objects[2] = o3;
      }
      free_goal = s;
    }
  } else {
    free_goal = q;
  }

  const Material& mat = scene.materials[scene.objects[static_cast<std::size_t>(o1)].material];
  Vec3 final_proxy = free_goal;

  // 4. Friction cone on one constraint: keep the old tangential position while the spring's
  //    tangential force is inside the static cone (dynamic while sliding), else slide to the
  //    dynamic cone.
  if (r.constraints == 1 && mat.static_friction > 0.0) {
    const double depth = (free_goal - point).dot(n1);
    Vec3 t = start - free_goal;
    t -= t.dot(n1) * n1;
    const double tn = t.norm();
    const double mu = slipping_ ? mat.dynamic_friction : mat.static_friction;
    Vec3 target = free_goal;
    if (depth > 0.0 && tn > 0.0) {
      if (tn <= mu * depth) {
        target = free_goal + t;
        slipping_ = false;
      } else {
        target = free_goal + t * (mat.dynamic_friction * depth / tn);
        slipping_ = true;
        r.slipping = true;
      }
    } else {
      slipping_ = false;
    }
    SegmentHit h4;
    int o4 = -1;
    (void)move(scene, free_goal, target, final_proxy, h4, o4);
  } else {
    slipping_ = false;  // frictionless, or an edge / corner (friction on one plane only)
  }

  proxy_ = final_proxy;
  r.proxy = final_proxy;
  // The spring acts from the surface (the proxy less its stand-off), so the force is k times
  // the penetration exactly.
  r.force = mat.stiffness * (final_proxy - eps * n1 - point) - mat.damping * velocity;
  if (r.constraints > 1) {
    // An edge or a corner, possibly of two objects of different materials: split the
    // proxy's offset along the constraint normals, each with its own stiffness (damping: the
    // largest of them).
    const int nc = r.constraints;
    const Vec3 delta = final_proxy - point;
    Eigen::Matrix3d gram = Eigen::Matrix3d::Identity();
    Vec3 rhs = Vec3::Zero();
    for (int i = 0; i < nc; ++i) {
      for (int j = 0; j < nc; ++j) {
        gram(i, j) = normals[static_cast<std::size_t>(i)].dot(normals[static_cast<std::size_t>(j)]);
      }
      rhs[i] = delta.dot(normals[static_cast<std::size_t>(i)]);
    }
    const double det = gram.determinant();
    if (std::abs(det) > 1e-6) {
      const Vec3 a = gram.inverse() * rhs;  // (3x3 fixed size: no allocation)
      Vec3 along = delta;                   // what the normals do not explain (line direction)
      Vec3 f = Vec3::Zero();
      double b = 0.0;
      for (int i = 0; i < nc; ++i) {
        const auto k = static_cast<std::size_t>(i);
        const Material& mi =
            scene.materials[scene.objects[static_cast<std::size_t>(objects[k])].material];
        along -= a[i] * normals[k];
        f += mi.stiffness * std::max(0.0, a[i] - eps) * normals[k];
        b = std::max(b, mi.damping);
      }
      r.force = f + mat.stiffness * along - b * velocity;
    }
  }
  return r;
}

}  // namespace cdhd::remote
