#pragma once
// Volume and boundaries of a star-shaped point set given only by its membership test
// (docs/model.md §6, paper eq. 31).
//
// The unit octahedron |x|+|y|+|z| = 1 is subdivided into sub-triangles (n divisions per edge:
// 4n²+2 vertices, 8n² triangles). From the centre a ray is cast through every vertex u; the
// ray is sampled at `ray_samples` equally spaced points up to the bounding box, the first
// sample outside brackets the exit, and bisection locates it to `tolerance`. Samples further
// out that are inside again are reported as gaps: there the set is not star-shaped from the
// centre, and the volume counts only the part before the first exit.
//
// Two volumes are reported from the same rays: the paper's eq. 31, the polyhedron spanned by
// the boundary points, Σ (u_A × u_B)·u_C / 6 · λ_A λ_B λ_C, which is inscribed and converges
// slowly (a sphere at n = 8 comes out 2.3 % small, a box 6.7 %); and the default, the same
// integral V = ∫ r³/3 dΩ by solid-angle quadrature, Σ Ω_ABC (r_A³ + r_B³ + r_C³) / 9, exact for
// a sphere about the centre, 1.1 % for a box at n = 8 and 0.02 % at n = 12.
//
// Configuration-time code (allocates); predicates are called from several threads at once.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <functional>
#include <vector>

#include "cdhd/device/geometry.hpp"

namespace cdhd::device {

/// Membership test of a point (mm). Must be safe to call concurrently from several threads.
using PointPredicate = std::function<bool(const Vec3&)>;
/// Membership test of a 7-DOF pose [x y z θx θy θz ρ]; same threading rule.
using PosePredicate = std::function<bool(const Vec7&)>;

/// Runs fn(i) for i in [0, n) on `threads` threads (dynamic scheduling); rethrows the first
/// exception thrown by fn after all threads have joined.
void parallel_for(std::size_t n, int threads, const std::function<void(std::size_t)>& fn);

/// How one ray is searched.
struct RayOptions {
  double tolerance = 0.5;  // bisection stops when the bracket is this short (same unit as the ray)
  int samples = 16;  // samples up to the limit before bisection; 1 = plain bisection, no gap check
};

/// Where a ray starting inside (at s = 0) leaves the set.
struct RayMarch {
  double exit = 0.0;           // boundary estimate: midpoint of the final bracket
  double inside = 0.0;         // last distance known inside
  bool reached_limit = false;  // inside at every sample up to the limit: exit = limit
  bool gap = false;            // a sample beyond the exit is inside again (not star-shaped)
  double reentry = 0.0;        // first such sample
  int evaluations = 0;
};
/// Searches s in (0, limit] along a ray; `inside_at(0)` is assumed true and not evaluated.
RayMarch march_ray(const std::function<bool(double)>& inside_at, double limit,
                   const RayOptions& opt);

/// Options of the octahedron volume.
struct VolumeOptions {
  int subdivisions = 16;   // divisions per octahedron edge (1026 rays)
  double tolerance = 0.5;  // bisection tolerance on the boundary point (mm)
  int ray_samples = 16;    // samples per ray before bisection (star-shape check); 1 = none
  int threads = 2;
  Vec3 box_min{-350.0, -350.0, -320.0};  // rays stop at this box (the frame)
  Vec3 box_max{350.0, 350.0, 320.0};
};

/// One ray of the octahedron.
struct WorkspaceRay {
  Vec3 u = Vec3::Zero();    // vertex on the unit octahedron
  Vec3 dir = Vec3::Zero();  // unit direction
  double limit = 0.0;       // distance to the bounding box (mm)
  RayMarch march;           // exit distance (mm) and diagnostics
  [[nodiscard]] Vec3 point(const Vec3& centre) const { return centre + march.exit * dir; }
};

struct VolumeResult {
  Vec3 centre = Vec3::Zero();
  bool centre_inside = false;      // false: nothing is measured and the volume is 0
  double volume = 0.0;             // mm³, solid-angle quadrature (the default estimate)
  double volume_polyhedron = 0.0;  // mm³, eq. 31: the polyhedron spanned by the boundary points
  std::vector<WorkspaceRay> rays;
  std::vector<std::array<int, 3>>
      triangles;          // indices into rays, counter-clockwise seen from outside
  int rays_at_limit = 0;  // rays still inside at the bounding box
  int rays_with_gap = 0;  // rays along which the set is not star-shaped
  std::size_t evaluations = 0;
  double seconds = 0.0;  // wall time
};

/// The subdivided unit octahedron: vertices (integer points of L1 norm n, divided by n) and
/// outward triangles.
struct Octahedron {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> triangles;
};
Octahedron subdivided_octahedron(int n);

/// Volume of the star-shaped set `inside` seen from `centre` (must be strictly inside the box).
/// Throws ConfigError naming the bad option.
VolumeResult star_volume(const PointPredicate& inside, const Vec3& centre,
                         const VolumeOptions& opt);

/// Central boundaries (the paper's Table II): from `centre`, each coordinate moved alone in
/// both directions until the pose leaves the set, searched up to `limit_lo` / `limit_hi`.
struct CoordinateBound {
  RayMarch lower;  // distance below the centre value
  RayMarch upper;  // distance above the centre value
};
struct CentralBoundaries {
  Vec7 centre = Vec7::Zero();
  bool centre_inside = false;
  std::array<CoordinateBound, 7> axes{};
  /// Absolute coordinate values of the boundaries.
  [[nodiscard]] double lower(int k) const { return centre[k] - axes[k].lower.exit; }
  [[nodiscard]] double upper(int k) const { return centre[k] + axes[k].upper.exit; }
};
/// `tolerance[k]` is in the unit of coordinate k; `samples` as in RayOptions.
CentralBoundaries central_boundaries(const PosePredicate& inside, const Vec7& centre,
                                     const Vec7& limit_lo, const Vec7& limit_hi,
                                     const Vec7& tolerance, int samples, int threads);

/// Writers (throw common::Error naming the file on I/O failure).
void write_boundary_csv(const std::string& path, const VolumeResult& r);
void write_boundary_ply(const std::string& path, const VolumeResult& r);

}  // namespace cdhd::device
