// Star-shaped volume by octahedron rays and bisection (paper eq. 31), central boundaries,
// boundary writers.
#include "cdhd/device/workspace.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <fstream>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace cdhd::device {

void parallel_for(std::size_t n, int threads, const std::function<void(std::size_t)>& fn) {
  const std::size_t workers =
      std::min<std::size_t>(n, static_cast<std::size_t>(std::max(1, threads)));
  if (workers <= 1) {
    for (std::size_t i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&] {
    for (std::size_t i = next.fetch_add(1); i < n; i = next.fetch_add(1)) {
      try {
        fn(i);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next.store(n);
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(workers - 1);
  for (std::size_t t = 1; t < workers; ++t) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

RayMarch march_ray(const std::function<bool(double)>& inside_at, double limit,
                   const RayOptions& opt) {
  RayMarch m;
  if (!(limit > 0.0)) {
    m.reached_limit = true;
    return m;
  }
  const int n = std::max(1, opt.samples);
  auto eval = [&](double s) {
    ++m.evaluations;
    return inside_at(s);
  };
  double lo = 0.0;
  double hi = limit;
  int k_exit = 0;
  for (int k = 1; k <= n; ++k) {
    const double s = limit * k / n;
    if (!eval(s)) {
      hi = s;
      k_exit = k;
      break;
    }
    lo = s;
  }
  if (k_exit == 0) {
    m.exit = m.inside = limit;
    m.reached_limit = true;
    return m;
  }
  while (hi - lo > opt.tolerance) {
    const double mid = 0.5 * (lo + hi);
    if (eval(mid)) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  m.inside = lo;
  m.exit = 0.5 * (lo + hi);
  for (int k = k_exit + 1; k <= n; ++k) {
    const double s = limit * k / n;
    if (eval(s)) {
      m.gap = true;
      m.reentry = s;
      break;
    }
  }
  return m;
}

Octahedron subdivided_octahedron(int n) {
  if (n < 1) throw ConfigError("subdivisions", "must be at least 1, got " + std::to_string(n));
  Octahedron o;
  std::map<std::array<int, 3>, int> index;
  auto vertex = [&](int i, int j, int k) {
    const std::array<int, 3> key{i, j, k};
    auto it = index.find(key);
    if (it != index.end()) return it->second;
    const int id = static_cast<int>(o.vertices.size());
    o.vertices.emplace_back(static_cast<double>(i) / n, static_cast<double>(j) / n,
                            static_cast<double>(k) / n);
    index.emplace(key, id);
    return id;
  };
  auto add = [&](int a, int b, int c) {
    const Vec3& ua = o.vertices[a];
    const Vec3& ub = o.vertices[b];
    const Vec3& uc = o.vertices[c];
    if (ua.cross(ub).dot(uc) > 0.0) {
      o.triangles.push_back({a, b, c});
    } else {
      o.triangles.push_back({a, c, b});
    }
  };
  for (int sx = -1; sx <= 1; sx += 2) {
    for (int sy = -1; sy <= 1; sy += 2) {
      for (int sz = -1; sz <= 1; sz += 2) {
        auto v = [&](int a, int b) { return vertex(sx * a, sy * b, sz * (n - a - b)); };
        for (int a = 0; a < n; ++a) {
          for (int b = 0; a + b < n; ++b) {
            add(v(a, b), v(a + 1, b), v(a, b + 1));
            if (a + b <= n - 2) add(v(a + 1, b), v(a + 1, b + 1), v(a, b + 1));
          }
        }
      }
    }
  }
  return o;
}

namespace {

// Solid angle of the spherical triangle of three unit vectors (Van Oosterom and Strackee).
double solid_angle(const Vec3& a, const Vec3& b, const Vec3& c) {
  return 2.0 * std::atan2(a.dot(b.cross(c)), 1.0 + a.dot(b) + b.dot(c) + c.dot(a));
}

double box_limit(const Vec3& c, const Vec3& d, const Vec3& lo, const Vec3& hi) {
  double t = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    if (d[k] > 0.0) t = std::min(t, (hi[k] - c[k]) / d[k]);
    if (d[k] < 0.0) t = std::min(t, (lo[k] - c[k]) / d[k]);
  }
  return t;
}

void check_options(const VolumeOptions& opt) {
  if (opt.subdivisions < 1 || opt.subdivisions > 256) {
    throw ConfigError("subdivisions",
                      "must be in [1, 256], got " + std::to_string(opt.subdivisions));
  }
  if (!(opt.tolerance > 0.0) || !std::isfinite(opt.tolerance)) {
    throw ConfigError("tolerance", "must be positive and finite");
  }
  if (opt.ray_samples < 1) throw ConfigError("ray_samples", "must be at least 1");
  if (!((opt.box_max - opt.box_min).array() > 0.0).all()) {
    throw ConfigError("box", "max must exceed min on every axis");
  }
}

}  // namespace

VolumeResult star_volume(const PointPredicate& inside, const Vec3& centre,
                         const VolumeOptions& opt) {
  check_options(opt);
  if (!centre.allFinite() || !((centre - opt.box_min).array() > 0.0).all() ||
      !((opt.box_max - centre).array() > 0.0).all()) {
    throw ConfigError("centre", "must be finite and strictly inside the bounding box");
  }
  const auto t_start = std::chrono::steady_clock::now();
  VolumeResult r;
  r.centre = centre;
  Octahedron oct = subdivided_octahedron(opt.subdivisions);
  r.triangles = std::move(oct.triangles);
  r.rays.resize(oct.vertices.size());
  for (std::size_t i = 0; i < oct.vertices.size(); ++i) {
    WorkspaceRay& ray = r.rays[i];
    ray.u = oct.vertices[i];
    ray.dir = ray.u.normalized();
    ray.limit = box_limit(centre, ray.dir, opt.box_min, opt.box_max);
  }
  r.evaluations = 1;
  r.centre_inside = inside(centre);
  if (r.centre_inside) {
    const RayOptions ray_opt{opt.tolerance, opt.ray_samples};
    parallel_for(r.rays.size(), opt.threads, [&](std::size_t i) {
      WorkspaceRay& ray = r.rays[i];
      ray.march =
          march_ray([&](double s) { return inside(centre + s * ray.dir); }, ray.limit, ray_opt);
    });
    for (const auto& ray : r.rays) {
      r.evaluations += static_cast<std::size_t>(ray.march.evaluations);
      r.rays_at_limit += ray.march.reached_limit ? 1 : 0;
      r.rays_with_gap += ray.march.gap ? 1 : 0;
    }
    double v_poly = 0.0;
    double v_quad = 0.0;
    for (const auto& t : r.triangles) {
      const WorkspaceRay& ra = r.rays[t[0]];
      const WorkspaceRay& rb = r.rays[t[1]];
      const WorkspaceRay& rc = r.rays[t[2]];
      const double la = ra.march.exit, lb = rb.march.exit, lc = rc.march.exit;
      v_poly += (la * ra.dir).cross(lb * rb.dir).dot(lc * rc.dir) / 6.0;
      v_quad +=
          solid_angle(ra.dir, rb.dir, rc.dir) * (la * la * la + lb * lb * lb + lc * lc * lc) / 9.0;
    }
    r.volume = v_quad;
    r.volume_polyhedron = v_poly;
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return r;
}

CentralBoundaries central_boundaries(const PosePredicate& inside, const Vec7& centre,
                                     const Vec7& limit_lo, const Vec7& limit_hi,
                                     const Vec7& tolerance, int samples, int threads) {
  for (int k = 0; k < 7; ++k) {
    if (!(limit_lo[k] <= centre[k] && centre[k] <= limit_hi[k])) {
      throw ConfigError("centre", "coordinate " + std::to_string(k) + " outside its search limits");
    }
    if (!(tolerance[k] > 0.0)) throw ConfigError("tolerance", "must be positive");
  }
  CentralBoundaries b;
  b.centre = centre;
  b.centre_inside = inside(centre);
  if (!b.centre_inside) return b;
  parallel_for(14, threads, [&](std::size_t i) {
    const int k = static_cast<int>(i / 2);
    const double sign = (i % 2 == 0) ? -1.0 : 1.0;
    const double limit = sign < 0 ? centre[k] - limit_lo[k] : limit_hi[k] - centre[k];
    const RayOptions opt{tolerance[k], samples};
    RayMarch m = march_ray(
        [&](double s) {
          Vec7 p = centre;
          p[k] += sign * s;
          return inside(p);
        },
        limit, opt);
    (sign < 0 ? b.axes[k].lower : b.axes[k].upper) = m;
  });
  return b;
}

namespace {
std::ofstream open_out(const std::string& path) {
  std::ofstream f(path);
  if (!f) throw common::Error(path, "cannot open for writing");
  f.precision(10);
  return f;
}
}  // namespace

void write_boundary_csv(const std::string& path, const VolumeResult& r) {
  std::ofstream f = open_out(path);
  f << "ray,ux,uy,uz,x_mm,y_mm,z_mm,distance_mm,limit_mm,reached_limit,gap,reentry_mm\n";
  for (std::size_t i = 0; i < r.rays.size(); ++i) {
    const auto& ray = r.rays[i];
    const Vec3 p = ray.point(r.centre);
    f << i << ',' << ray.u.x() << ',' << ray.u.y() << ',' << ray.u.z() << ',' << p.x() << ','
      << p.y() << ',' << p.z() << ',' << ray.march.exit << ',' << ray.limit << ','
      << (ray.march.reached_limit ? 1 : 0) << ',' << (ray.march.gap ? 1 : 0) << ','
      << ray.march.reentry << '\n';
  }
  if (!f) throw common::Error(path, "write failed");
}

void write_boundary_ply(const std::string& path, const VolumeResult& r) {
  std::ofstream f = open_out(path);
  f << "ply\nformat ascii 1.0\ncomment cdhd workspace boundary, mm\n"
    << "element vertex " << r.rays.size()
    << "\nproperty float x\nproperty float y\nproperty float z\n"
    << "element face " << r.triangles.size()
    << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& ray : r.rays) {
    const Vec3 p = ray.point(r.centre);
    f << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  }
  for (const auto& t : r.triangles) f << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  if (!f) throw common::Error(path, "write failed");
}

}  // namespace cdhd::device
