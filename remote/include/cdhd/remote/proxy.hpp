#pragma once
// God-object (proxy) rendering of one contact point (Zilles & Salisbury 1995; the constraint
// sequence of CHAI3D's finger proxy, written anew): the proxy follows the device point in
// free space and is stopped at the surfaces it would cross; it then slides on up to three
// constraint planes towards the constrained point closest to the device point. Friction is
// a cone on the proxy: it sticks while the tangential spring force is within mu_s times the
// normal force and otherwise slides to the mu_d cone. The force on the operator is the
// proxy spring plus contact damping:
//
//   f = k (proxy - point) - b v        (while in contact; zero in free space)
//
// A point that starts inside a solid (the proxy is reset there) feels nothing until it
// leaves it: a reset never produces a force step.
//
// Real-time safe: step() does not allocate, lock or throw.

#include "cdhd/remote/scene.hpp"

namespace cdhd::remote {

/// What one proxy step found.
struct ProxyResult {
  bool contact = false;
  int object = -1;  // index into Scene::objects of the primary constraint (-1: free)
  int constraints = 0;
  bool slipping = false;        // the proxy slid on the dynamic friction cone this step
  Vec3 point = Vec3::Zero();    // the device point (goal)
  Vec3 proxy = Vec3::Zero();    // the proxy after the step
  Vec3 normal = Vec3::UnitZ();  // primary constraint normal (outward)
  double depth = 0.0;           // penetration of the point below the primary constraint (m)
  Vec3 force = Vec3::Zero();    // on the operator at the point (N)
};

class ProxyPoint {
 public:
  /// Places the proxy at `point` (no force). Real-time safe.
  void reset(const Vec3& point) noexcept;
  /// One rendering step towards the device point `point` moving at `velocity` (m/s).
  /// The proxy is reset to the point on the first call. Real-time safe.
  ProxyResult step(const Scene& scene, const Vec3& point, const Vec3& velocity) noexcept;

  [[nodiscard]] bool initialised() const noexcept { return initialised_; }
  [[nodiscard]] const Vec3& proxy() const noexcept { return proxy_; }

 private:
  Vec3 proxy_ = Vec3::Zero();
  bool initialised_ = false;
  bool slipping_ = false;
};

}  // namespace cdhd::remote
