// God-object proxy: force against penetration for each primitive and a mesh (direction from
// each shape's own geometry, magnitude k * depth), the proxy on the surface, the friction
// cone (stick inside mu_s, slide at mu_d beyond), and passivity over closed paths in contact.
#include <gtest/gtest.h>

#include <cdhd/remote/proxy.hpp>
#include <cmath>
#include <functional>
#include <numbers>
#include <sstream>
#include <string>

namespace cdhd::test {
namespace {

using remote::Material;
using remote::ProxyPoint;
using remote::ProxyResult;
using remote::Scene;
using remote::SceneObject;
using remote::ShapeKind;
using remote::TriangleMesh;
using remote::Vec3;

constexpr double kPi = std::numbers::pi;

// A flat square patch (two-sided), n x n cells, in the local xy plane.
std::shared_ptr<const TriangleMesh> patch(double size, int n) {
  std::vector<Vec3> v;
  std::vector<TriangleMesh::Triangle> t;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      v.emplace_back(-size / 2 + size * i / n, -size / 2 + size * j / n, 0.0);
    }
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const auto a = static_cast<std::uint32_t>(j * (n + 1) + i);
      t.push_back({a, a + 1, a + static_cast<std::uint32_t>(n + 2)});
      t.push_back(
          {a, a + static_cast<std::uint32_t>(n + 2), a + static_cast<std::uint32_t>(n + 1)});
    }
  }
  return TriangleMesh::make(std::move(v), t, "patch");
}

// A closed UV sphere mesh of radius r.
std::shared_ptr<const TriangleMesh> sphere_mesh(double r, int nu, int nv) {
  std::vector<Vec3> v;
  std::vector<TriangleMesh::Triangle> t;
  v.emplace_back(0, 0, r);
  for (int j = 1; j < nv; ++j) {
    const double th = kPi * j / nv;
    for (int i = 0; i < nu; ++i) {
      const double ph = 2 * kPi * i / nu;
      v.emplace_back(r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph),
                     r * std::cos(th));
    }
  }
  v.emplace_back(0, 0, -r);
  auto ring = [&](int j, int i) { return static_cast<std::uint32_t>(1 + (j - 1) * nu + (i % nu)); };
  const auto south = static_cast<std::uint32_t>(v.size() - 1);
  for (int i = 0; i < nu; ++i) {
    t.push_back({0, ring(1, i), ring(1, i + 1)});
    for (int j = 1; j < nv - 1; ++j) {
      t.push_back({ring(j, i), ring(j + 1, i), ring(j + 1, i + 1)});
      t.push_back({ring(j, i), ring(j + 1, i + 1), ring(j, i + 1)});
    }
    t.push_back({ring(nv - 1, i), south, ring(nv - 1, i + 1)});
  }
  return TriangleMesh::make(std::move(v), t, "sphere mesh");
}

Scene one_object(SceneObject o, Material m) {
  Scene s;
  s.materials.push_back(m);
  o.material = 0;
  o.id = 1;
  o.update_bounds();
  s.objects.push_back(std::move(o));
  return s;
}

Material material(double k, double b, double mus, double mud) {
  Material m;
  m.name = "m";
  m.stiffness = k;
  m.damping = b;
  m.static_friction = mus;
  m.dynamic_friction = mud;
  return m;
}

SceneObject shape(ShapeKind kind, const Vec3& position = Vec3::Zero(),
                  const remote::Mat3& rotation = remote::Mat3::Identity()) {
  SceneObject o;
  o.name = remote::to_string(kind);
  o.shape = kind;
  o.position = position;
  o.rotation = rotation;
  return o;
}

// Pushes a point from `outside` along -n to `depth` below the surface point `surface` in
// small steps (the proxy follows the way an operator's hand does), returns the last result.
ProxyResult press(const Scene& s, ProxyPoint& p, const Vec3& surface, const Vec3& n, double depth,
                  int steps = 200) {
  ProxyResult r;
  const Vec3 start = surface + 0.01 * n;
  for (int i = 0; i <= steps; ++i) {
    const double f = static_cast<double>(i) / steps;
    r = p.step(s, start + f * (-(0.01 + depth)) * n, Vec3::Zero());
  }
  return r;
}

struct Probe {
  std::string what;
  Scene scene;
  Vec3 surface;             // a surface point
  Vec3 normal;              // the shape's outward normal there (from its own geometry)
  double tol;               // on the force direction, 1 - cos (faceted meshes)
  double depth_tol = 2e-6;  // m: the proxy's stand-off (faceted meshes: the facets' sagitta)
};

std::vector<Probe> probes() {
  const double k = 800.0;
  const Material m = material(k, 0.0, 0.0, 0.0);
  const remote::Mat3 rot =
      Eigen::AngleAxisd(0.3, Vec3(0.2, 1.0, -0.5).normalized()).toRotationMatrix();
  const Vec3 c(0.01, -0.02, 0.03);
  std::vector<Probe> out;
  {
    SceneObject o = shape(ShapeKind::kPlane, c, rot);
    out.push_back(
        {"plane", one_object(o, m), c + rot * Vec3(0.004, -0.002, 0), rot * Vec3::UnitZ(), 1e-9});
  }
  {
    SceneObject o = shape(ShapeKind::kSphere, c, rot);
    o.radius = 0.025;
    const Vec3 n = Vec3(0.3, -0.5, 0.8).normalized();
    out.push_back({"sphere", one_object(o, m), c + 0.025 * n, n, 1e-3});
  }
  {
    SceneObject o = shape(ShapeKind::kBox, c, rot);
    o.half_extents = Vec3(0.02, 0.03, 0.015);
    out.push_back(
        {"box", one_object(o, m), c + rot * Vec3(0.005, 0.03, -0.004), rot * Vec3::UnitY(), 1e-9});
  }
  {
    SceneObject o = shape(ShapeKind::kCapsule, c, rot);
    o.radius = 0.012;
    o.half_length = 0.02;
    const Vec3 side = Vec3(std::cos(0.7), std::sin(0.7), 0.0);
    out.push_back({"capsule side", one_object(o, m), c + rot * (0.012 * side + Vec3(0, 0, 0.01)),
                   rot * side, 1e-3});
    const Vec3 cap = Vec3(0.2, -0.1, 1.0).normalized();
    out.push_back({"capsule cap", one_object(o, m), c + rot * (Vec3(0, 0, 0.02) + 0.012 * cap),
                   rot * cap, 1e-3});
  }
  {
    SceneObject o = shape(ShapeKind::kMesh, c, rot);
    o.mesh = patch(0.08, 10);
    out.push_back({"mesh patch", one_object(o, m), c + rot * Vec3(0.013, -0.007, 0),
                   rot * Vec3::UnitZ(), 1e-9});
    // From below: a two-sided sheet pushes back towards the side the point came from.
    out.push_back({"mesh patch, other side", one_object(o, m), c + rot * Vec3(-0.011, 0.004, 0),
                   -(rot * Vec3::UnitZ()), 1e-9});
  }
  {
    SceneObject o = shape(ShapeKind::kMesh, c, rot);
    o.mesh = sphere_mesh(0.03, 64, 32);
    const Vec3 n = Vec3(0.6, 0.3, 0.2).normalized();
    // Facets: 64 x 32 around r = 30 mm lie up to r (1 - cos(pi / 32)) = 0.15 mm inside.
    out.push_back({"mesh sphere", one_object(o, m), c + 0.03 * n, n, 0.01, 1.5e-4});
  }
  return out;
}

TEST(Proxy, ForceIsStiffnessTimesPenetrationAlongTheNormal) {
  for (const Probe& pr : probes()) {
    const double k = pr.scene.materials[0].stiffness;
    for (double depth : {0.0005, 0.002, 0.006}) {
      ProxyPoint p;
      const ProxyResult r = press(pr.scene, p, pr.surface, pr.normal, depth);
      ASSERT_TRUE(r.contact) << pr.what << " depth " << depth;
      const double fn = r.force.norm();
      // Magnitude k * depth (faceted meshes: the facet lies up to the sagitta inside).
      EXPECT_NEAR(fn, k * depth, k * pr.depth_tol) << pr.what << " depth " << depth;
      EXPECT_GT(r.force.normalized().dot(pr.normal), 1.0 - pr.tol) << pr.what;
      EXPECT_NEAR(r.depth, depth, pr.depth_tol) << pr.what;
      // The proxy is on the surface, outside the solid, and where the point went in.
      EXPECT_FALSE(pr.scene.objects[0].contains(r.proxy) &&
                   pr.scene.objects[0].shape != ShapeKind::kMesh)
          << pr.what;
      // (a faceted sphere: the proxy slides down the tilted facet by up to depth * tilt)
      EXPECT_LT((r.proxy - pr.surface).norm(),
                pr.depth_tol + 1e-5 + 20 * pr.depth_tol * depth / 0.001)
          << pr.what;
    }
    // Linear in the penetration: twice as deep, twice the force.
    ProxyPoint a, b;
    const double f1 = press(pr.scene, a, pr.surface, pr.normal, 0.002).force.norm();
    const double f2 = press(pr.scene, b, pr.surface, pr.normal, 0.004).force.norm();
    EXPECT_NEAR(f2 / f1, 2.0, pr.depth_tol * 600) << pr.what;
  }
}

TEST(Proxy, FreeSpaceHasNoForceAndTheProxyFollows) {
  for (const Probe& pr : probes()) {
    ProxyPoint p;
    for (int i = 0; i < 50; ++i) {
      const Vec3 x = pr.surface + (0.001 + 0.0002 * i) * pr.normal;
      const ProxyResult r = p.step(pr.scene, x, Vec3(0.1, 0, 0));
      EXPECT_FALSE(r.contact) << pr.what;
      EXPECT_EQ(r.force, Vec3::Zero()) << pr.what;
      EXPECT_EQ(r.proxy, x);
    }
  }
}

// A point that is inside when the proxy starts (reset) feels nothing: no force step.
TEST(Proxy, StartingInsideGivesNoForceUntilTheSurfaceIsCrossed) {
  SceneObject o = shape(ShapeKind::kSphere);
  o.radius = 0.02;
  const Scene s = one_object(o, material(1000, 0, 0, 0));
  ProxyPoint p;
  EXPECT_FALSE(p.step(s, Vec3(0.0, 0.0, 0.015), Vec3::Zero()).contact);
  EXPECT_FALSE(p.step(s, Vec3(0.0, 0.0, 0.019), Vec3::Zero()).contact);
  EXPECT_FALSE(p.step(s, Vec3(0.0, 0.0, 0.021), Vec3::Zero()).contact);  // left
  const ProxyResult r = p.step(s, Vec3(0.0, 0.0, 0.018), Vec3::Zero());  // back in
  EXPECT_TRUE(r.contact);
  EXPECT_NEAR(r.force.z(), 1000 * 0.002, 1e-3);
}

// Frictionless: the proxy slides with the point, the force stays normal; nothing pops
// through a thin mesh sheet however deep the point goes.
TEST(Proxy, ProxySlidesOnTheSurfaceWithoutFriction) {
  for (const Probe& pr : probes()) {
    if (pr.what.find("sphere") != std::string::npos) continue;  // curved: covered below
    if (pr.what.find("capsule") != std::string::npos) continue;
    ProxyPoint p;
    press(pr.scene, p, pr.surface, pr.normal, 0.003);
    const Vec3 t = pr.normal.unitOrthogonal();
    for (int i = 1; i <= 100; ++i) {
      const Vec3 x = pr.surface - 0.003 * pr.normal + 0.0001 * i * t;
      const ProxyResult r = p.step(pr.scene, x, Vec3::Zero());
      ASSERT_TRUE(r.contact) << pr.what;
      EXPECT_LT((r.force - r.force.dot(pr.normal) * pr.normal).norm(), 1e-6) << pr.what;
      EXPECT_NEAR((r.proxy - x).dot(pr.normal), 0.003, 2e-6) << pr.what;
    }
  }
  // Deep into a thin sheet: the proxy stays on the near side.
  const Probe sheet = probes()[5];
  ProxyPoint p;
  const ProxyResult r = press(sheet.scene, p, sheet.surface, sheet.normal, 0.03, 600);
  EXPECT_TRUE(r.contact);
  EXPECT_GT((r.proxy - sheet.surface).dot(sheet.normal), 0.0);
  EXPECT_NEAR(r.force.norm(), 800 * 0.03, 0.01);
}

// The proxy rides a curved surface: after sliding round a sphere, it is on the sphere and
// the force is radial.
TEST(Proxy, ProxyFollowsACurvedSurface) {
  SceneObject o = shape(ShapeKind::kSphere);
  o.radius = 0.03;
  const Scene s = one_object(o, material(500, 0, 0, 0));
  ProxyPoint p;
  press(s, p, Vec3(0, 0, 0.03), Vec3::UnitZ(), 0.004);
  ProxyResult r;
  for (int i = 0; i <= 1000; ++i) {
    const double a = 0.8 * i / 1000.0;
    const Vec3 n(std::sin(a), 0.0, std::cos(a));
    r = p.step(s, 0.026 * n, Vec3::Zero());
    EXPECT_NEAR(r.proxy.norm(), 0.03, 2e-5) << i;
  }
  const Vec3 n(std::sin(0.8), 0.0, std::cos(0.8));
  EXPECT_GT(r.force.normalized().dot(n), 1.0 - 1e-4);
  EXPECT_NEAR(r.force.norm(), 500 * 0.004, 0.02);
}

// Friction cone: pressed to depth d (normal force k d), a tangential displacement s of the
// point keeps the proxy where it is while k s <= mu_s k d; beyond, the proxy slides and the
// tangential force is mu_d times the normal force.
TEST(Proxy, StickInsideTheStaticConeSlideAtTheDynamicOne) {
  const double k = 1000.0, mus = 0.5, mud = 0.3, d = 0.004;
  for (const Probe& pr0 : probes()) {
    if (pr0.what.find("sphere") != std::string::npos) continue;  // flat faces only
    if (pr0.what.find("capsule") != std::string::npos) continue;
    Scene s = pr0.scene;
    s.materials[0] = material(k, 0.0, mus, mud);
    ProxyPoint p;
    const ProxyResult pressed = press(s, p, pr0.surface, pr0.normal, d);
    const Vec3 anchor = pressed.proxy;
    const Vec3 n = pr0.normal;
    const Vec3 t = n.unitOrthogonal();
    const Vec3 base = pr0.surface - d * n;
    bool slid = false;
    double first_slide = 0.0;
    for (int i = 1; i <= 400; ++i) {
      const double shift = 0.00001 * i;  // 10 µm steps, up to 4 mm
      const ProxyResult r = p.step(s, base + shift * t, Vec3::Zero());
      ASSERT_TRUE(r.contact) << pr0.what;
      const double fn = r.force.dot(n);
      const double ft = (r.force - fn * n).norm();
      EXPECT_NEAR(fn, k * d, 1e-2) << pr0.what;
      if (!slid && shift <= mus * d - 2e-5) {
        EXPECT_FALSE(r.slipping) << pr0.what << " shift " << shift;
        EXPECT_LT((r.proxy - anchor).norm(), 1e-5) << pr0.what << " stuck at " << shift;
        EXPECT_NEAR(ft, k * shift, 1e-2) << pr0.what;
      }
      if (r.slipping && !slid) {
        slid = true;
        first_slide = shift;
      }
      EXPECT_LE(ft, mus * fn + 1e-2) << pr0.what << ": beyond the static cone";
      if (slid && shift > first_slide + 1e-4) {
        EXPECT_NEAR(ft, mud * fn, 2e-2) << pr0.what << ": sliding at the dynamic cone";
      }
    }
    EXPECT_TRUE(slid) << pr0.what;
    EXPECT_NEAR(first_slide, mus * d, 2e-5) << pr0.what << ": slides exactly beyond mu_s";
    // Stop moving: it sticks again (no slip), still on the dynamic cone's force.
    const ProxyResult r = p.step(s, base + 0.003999 * t, Vec3::Zero());
    EXPECT_FALSE(r.slipping);
  }
}

// Work done on the operator over a closed path, with the force held over each period (the
// sampled-data device): W = sum f_k . (x_{k+1} - x_k), velocity by backward difference.
struct PathWork {
  double work = 0.0;
  int contact_steps = 0;
  double max_force = 0.0;
};

PathWork closed_path_work(const Scene& s, const std::function<Vec3(double)>& path, int steps) {
  ProxyPoint p;
  PathWork w;
  const double T = 0.001;
  Vec3 prev = path(0.0);
  Vec3 x = prev;
  for (int k = 0; k < steps; ++k) {
    const Vec3 v = (x - prev) / T;
    const ProxyResult r = p.step(s, x, v);
    const Vec3 next = path(static_cast<double>(k + 1) / steps);
    w.work += r.force.dot(next - x);
    if (r.contact) ++w.contact_steps;
    w.max_force = std::max(w.max_force, r.force.norm());
    prev = x;
    x = next;
  }
  return w;
}

TEST(Proxy, ClosedPathsInContactDoNoPositiveWork) {
  const double k = 1000.0, T = 0.001;
  for (const Probe& pr : probes()) {
    const Vec3 n = pr.normal;
    const Vec3 t1 = n.unitOrthogonal();
    const Vec3 t2 = n.cross(t1);
    // Start and end in free space; dive in, circle and slide about under the surface, out.
    auto path = [&](double u) {
      const double a = 2.0 * kPi * u;
      const double depth = 0.004 * std::sin(a) * std::sin(a) - 0.0015;  // out at both ends
      const Vec3 tangential = 0.003 * std::sin(2 * a) * t1 + 0.002 * (1 - std::cos(3 * a)) * t2;
      return Vec3(pr.surface - depth * n + tangential);
    };
    for (const auto& [mus, mud] : {std::pair{0.0, 0.0}, std::pair{0.6, 0.4}, std::pair{1.2, 0.9}}) {
      Scene s = pr.scene;
      // Damping at the passivity bound with margin (b = k T; the bound is k T / 2).
      s.materials[0] = material(k, k * T, mus, mud);
      const PathWork w = closed_path_work(s, path, 3000);
      ASSERT_GT(w.contact_steps, 500) << pr.what;
      EXPECT_GT(w.max_force, 1.0) << pr.what;
      EXPECT_LE(w.work, 1e-7) << pr.what << " mu_s " << mus;
      // Without damping the sampled spring leaks at most k/2 sum |dx|^2; with friction the
      // proxy's slides take energy out (no damping needed to stay below that bound).
      s.materials[0].damping = 0.0;
      const PathWork wf = closed_path_work(s, path, 3000);
      double leak = 0.0;
      for (int i = 0; i < 3000; ++i)
        leak += 0.5 * k * (path((i + 1) / 3000.0) - path(i / 3000.0)).squaredNorm();
      EXPECT_LE(wf.work, leak + 1e-9) << pr.what << " mu_s " << mus;
      if (mus > 0.0 && pr.what.find("sphere") == std::string::npos &&
          pr.what.find("capsule") == std::string::npos) {
        EXPECT_LT(wf.work, -1e-4) << pr.what << ": friction dissipates";
      }
    }
  }
}

// An obtuse valley of planes of two materials (a soft floor, a hard wall rising at 60 deg,
// for the corner a hard side wall leaning back): the hand pushed in at once (a fast push, a
// pose after a gap) from the free space above the wall to many points of the valley, so the
// proxy meets the wall first and comes to rest on the edge (2 constraints) or in the corner
// (3). The force must push out of every object the
// hand is in: force . n >= 0 for each plane it penetrates (the normals are pairwise at
// most 90 deg apart, so a passive split of the proxy's offset can only do that). Kills
// dropping the clamp max(0, a_i - eps) in the edge / corner split of ProxyPoint::step: a
// point deep in the floor but shallow in the stiffer wall gets a negative wall share, which
// pulled the hand into the wall (f . n_wall -9.5 N here).
TEST(Proxy, EdgesAndCornersOfTwoMaterialsNeverPullTheHandIn) {
  struct PlaneSpec {
    Vec3 point, normal;
    int material;
  };
  const double s60 = std::sin(kPi / 3), c60 = std::cos(kPi / 3);
  const std::vector<PlaneSpec> planes{
      {Vec3::Zero(), Vec3::UnitZ(), 0},                          // floor (soft)
      {Vec3::Zero(), Vec3(-s60, 0.0, c60), 1},                   // wall (hard)
      {Vec3(0, 0.004, 0), Vec3(0.0, -1.0, 0.5).normalized(), 1}  // side wall (hard)
  };
  for (const std::size_t n_planes : {std::size_t{2}, std::size_t{3}}) {
    Scene s;
    for (const double k : {500.0, 2000.0}) {  // frictionless, undamped
      Material m;
      m.stiffness = k;
      m.damping = m.static_friction = m.dynamic_friction = 0.0;
      s.materials.push_back(m);
    }
    for (std::size_t i = 0; i < n_planes; ++i) {
      SceneObject o = shape(
          ShapeKind::kPlane, planes[i].point,
          Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), planes[i].normal).toRotationMatrix());
      o.material = static_cast<std::size_t>(planes[i].material);
      o.id = static_cast<std::uint32_t>(i + 1);
      o.update_bounds();
      s.objects.push_back(std::move(o));
    }
    int on_edge = 0, in_corner = 0;
    double worst = 0.0;  // the least f . n over every plane the hand is in
    std::string worst_case;
    const Vec3 start(0.03, -0.01, 0.06);  // free: above the floor, the wall and the side wall
    for (double x = -0.006; x <= 0.0061; x += 0.001) {
      for (double y = -0.004; y <= 0.0101; y += 0.002) {
        for (const double z : {-0.002, -0.006, -0.010, -0.014}) {
          const Vec3 goal(x, y, z);
          ProxyPoint p;
          (void)p.step(s, start, Vec3::Zero());                 // free space: the proxy at the hand
          const ProxyResult r = p.step(s, goal, Vec3::Zero());  // one fast push in
          if (!r.contact) continue;
          on_edge += r.constraints == 2;
          in_corner += r.constraints == 3;
          for (std::size_t k = 0; k < n_planes; ++k) {
            const Vec3& n = planes[k].normal;
            if ((goal - planes[k].point).dot(n) >= 0.0) continue;  // not in this one
            const double push = r.force.dot(n);
            if (push < worst) {
              worst = push;
              std::ostringstream os;
              os << "hand " << goal.transpose() << ", plane " << k << ", " << r.constraints
                 << " constraints, force " << r.force.transpose();
              worst_case = os.str();
            }
          }
        }
      }
    }
    EXPECT_GT(on_edge, 20) << n_planes << " planes";
    if (n_planes == 3) {
      EXPECT_GT(in_corner, 5);
    }
    EXPECT_GE(worst, -1e-6) << n_planes << " planes: pulls in at " << worst_case;
  }
}

}  // namespace
}  // namespace cdhd::test
