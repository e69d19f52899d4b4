// God-object proxy of one contact point.
#include "cdhd/remote/proxy.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>

namespace cdhd::remote {

void ProxyPoint::reset(const Vec3& point) noexcept {
  proxy_ = point;
  initialised_ = true;
  slipping_ = false;
}

namespace {

/// Up to three constraint planes met in one step, the primary first (unused: zero, -1).
struct Constraints {
  int count = 0;
  std::array<Vec3, 3> normals{Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  std::array<int, 3> objects{-1, -1, -1};
};

const Material& material_of(const Scene& scene, int object) noexcept {
  return scene.materials[scene.objects[static_cast<std::size_t>(object)].material];
}

/// Moves from `from` towards `target`, stopping at the first surface crossed (the stand-off
/// `scene.proxy_epsilon` above it): true if one was.
bool move(const Scene& scene, const Vec3& from, const Vec3& target, Vec3& to, SegmentHit& hit,
          int& object) noexcept {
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

/// Steps 2 and 3, from `p` on the first constraint (`h1`, in `c`): slides on its plane towards
/// the point's projection on it, and, stopped by a second plane, along the line where the two
/// meet; each plane met is added to `c`. Answers where the proxy ends.
Vec3 slide(const Scene& scene, const Vec3& p, const Vec3& point, const SegmentHit& h1,
           Constraints& c) noexcept {
  const double eps = scene.proxy_epsilon;
  const Vec3 n1 = h1.normal;
  // 2. Slide on the first constraint plane towards the point's projection on it.
  const Vec3 g1 = point - ((point - h1.point).dot(n1) - eps) * n1;
  SegmentHit h2;
  int o2 = -1;
  Vec3 q;
  if (!move(scene, p, g1, q, h2, o2)) return q;
  c.count = 2;
  c.normals[1] = h2.normal;
  c.objects[1] = o2;
  Vec3 dir = n1.cross(h2.normal);
  const double len = dir.norm();
  if (len < 1e-9) return q;  // parallel planes: wedged
  // 3. Slide along the line where the two planes meet.
  dir /= len;
  const Vec3 g2 = q + (point - q).dot(dir) * dir;
  SegmentHit h3;
  int o3 = -1;
  Vec3 s;
  if (move(scene, q, g2, s, h3, o3)) {
    c.count = 3;
    c.normals[2] = h3.normal;
    c.objects[2] = o3;
  }
  return s;
}

/// Step 4, the friction cone on one constraint (normal `n1`): keeps the old tangential
/// position (`start`) while the spring's tangential force is inside the static cone (dynamic
/// while `slipping`), else slides to the dynamic cone. Answers the proxy; sets `slipping`.
Vec3 stick_or_slip(const Scene& scene, const Material& mat, const Vec3& start,
                   const Vec3& free_goal, const Vec3& point, const Vec3& n1,
                   bool& slipping) noexcept {
  const double depth = (free_goal - point).dot(n1);
  Vec3 t = start - free_goal;
  t -= t.dot(n1) * n1;
  const double tn = t.norm();
  const double mu = slipping ? mat.dynamic_friction : mat.static_friction;
  Vec3 target = free_goal;
  if (depth > 0.0 && tn > 0.0) {
    if (tn <= mu * depth) {
      target = free_goal + t;
      slipping = false;
    } else {
      target = free_goal + t * (mat.dynamic_friction * depth / tn);
      slipping = true;
    }
  } else {
    slipping = false;
  }
  SegmentHit h4;
  int o4 = -1;
  Vec3 proxy;
  (void)move(scene, free_goal, target, proxy, h4, o4);
  return proxy;
}

/// Step 5 at an edge or a corner (c.count > 1), possibly of two objects of different
/// materials: splits the proxy's offset `delta` (proxy - point) along the constraint normals,
/// each with its own stiffness (damping: the largest of them); what the normals do not explain
/// (the line direction) gets the primary material's stiffness `k1`. Leaves `force` as it is
/// when the normals are (nearly) dependent.
void edge_force(const Scene& scene, const Constraints& c, const Vec3& delta, double k1,
                const Vec3& velocity, Vec3& force) noexcept {
  const double eps = scene.proxy_epsilon;
  const int nc = c.count;
  const auto& normals = c.normals;
  Eigen::Matrix3d gram = Eigen::Matrix3d::Identity();
  Vec3 rhs = Vec3::Zero();
  for (int i = 0; i < nc; ++i) {
    for (int j = 0; j < nc; ++j) {
      gram(i, j) = normals[static_cast<std::size_t>(i)].dot(normals[static_cast<std::size_t>(j)]);
    }
    rhs[i] = delta.dot(normals[static_cast<std::size_t>(i)]);
  }
  const double det = gram.determinant();
  if (!(std::abs(det) > 1e-6)) return;  // (also NaN)
  const Vec3 a = gram.inverse() * rhs;  // (3x3 fixed size: no allocation)
  Vec3 along = delta;                   // what the normals do not explain (line direction)
  Vec3 f = Vec3::Zero();
  double b = 0.0;
  for (int i = 0; i < nc; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Material& mi = material_of(scene, c.objects[k]);
    along -= a[i] * normals[k];
    f += mi.stiffness * std::max(0.0, a[i] - eps) * normals[k];
    b = std::max(b, mi.damping);
  }
  force = f + k1 * along - b * velocity;
}

}  // namespace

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
  r.normal = n1;
  r.depth = std::max(0.0, (h1.point - point).dot(n1));

  // 2, 3. Slide on the constraint planes.
  Constraints c;
  c.count = 1;
  c.normals[0] = n1;
  c.objects[0] = o1;
  const Vec3 free_goal = slide(scene, p, point, h1, c);
  r.constraints = c.count;

  // 4. Friction on one constraint only: frictionless, or an edge / corner, it slides.
  const Material& mat = material_of(scene, o1);
  Vec3 final_proxy = free_goal;
  if (c.count == 1 && mat.static_friction > 0.0) {
    final_proxy = stick_or_slip(scene, mat, start, free_goal, point, n1, slipping_);
    r.slipping = slipping_;
  } else {
    slipping_ = false;
  }

  proxy_ = final_proxy;
  r.proxy = final_proxy;
  // 5. The spring acts from the surface (the proxy less its stand-off), so the force is k
  // times the penetration exactly; an edge or a corner splits it along its normals.
  r.force = mat.stiffness * (final_proxy - eps * n1 - point) - mat.damping * velocity;
  if (c.count > 1) edge_force(scene, c, final_proxy - point, mat.stiffness, velocity, r.force);
  return r;
}

}  // namespace cdhd::remote
