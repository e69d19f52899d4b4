#pragma once
// The virtual environment's scene: materials and rigid objects (plane, sphere, box, capsule,
// triangle mesh) in the device base frame, SI units (m, N/m, N*s/m). Loaded from a YAML scene
// file (docs/virtual_env.md) with meshes read through assimp; a mesh gets its own bounded
// axis-aligned bounding-box tree at load time, so the queries the renderer makes every cycle
// (segment casts, inside tests) never allocate.
//
// Configure time: loading allocates and throws common::ConfigError naming the field
// ("objects[2].radius"). Queries (segment_cast, contains): real-time safe.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cdhd/common/config_error.hpp>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace cdhd::remote {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// Contact properties of a surface. The proxy spring (stiffness) and the contact damping act
/// between the proxy on the surface and the device point; friction is a cone on the proxy.
struct Material {
  std::string name;
  double stiffness = 1000.0;      // N/m, proxy spring
  double damping = 2.0;           // N*s/m, on the point's velocity while in contact
  double static_friction = 0.3;   // mu_s: the proxy sticks while |f_t| <= mu_s f_n
  double dynamic_friction = 0.2;  // mu_d <= mu_s: sliding proxy keeps |f_t| = mu_d f_n
};

enum class ShapeKind : std::uint8_t { kPlane, kSphere, kBox, kCapsule, kMesh };
const char* to_string(ShapeKind kind) noexcept;

/// First crossing of a segment a -> b with a surface.
struct SegmentHit {
  double t = 1.0;  // fraction of the segment, in [0, 1]
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();  // unit, pointing to the side the segment came from
};

/// A triangle mesh in its own frame with a bounded AABB tree (median split, at most 4
/// triangles per leaf). Triangles are two-sided: a segment crossing one from either side
/// hits it, so open surfaces (a tissue patch) work as well as closed ones.
class TriangleMesh {
 public:
  using Triangle = std::array<std::uint32_t, 3>;
  /// Configure time: throws common::ConfigError (field `what`) on an empty mesh, an index out
  /// of range or a non-finite vertex. Degenerate (zero-area) triangles are dropped.
  static std::shared_ptr<const TriangleMesh> make(std::vector<Vec3> vertices,
                                                  const std::vector<Triangle>& triangles,
                                                  const std::string& what = "mesh");

  /// First triangle crossed by the segment a -> b. Real-time safe (fixed traversal stack).
  [[nodiscard]] bool segment_cast(const Vec3& a, const Vec3& b, SegmentHit& hit) const noexcept;
  /// Whether p is inside the closed surface (ray parity along +x; for an open mesh: false
  /// unless the parity says so). Real-time safe.
  [[nodiscard]] bool contains(const Vec3& p) const noexcept;

  [[nodiscard]] std::size_t triangle_count() const noexcept { return tris_.size(); }
  [[nodiscard]] std::size_t vertex_count() const noexcept { return vertex_count_; }
  [[nodiscard]] const Eigen::AlignedBox3d& bounds() const noexcept { return bounds_; }
  [[nodiscard]] int depth() const noexcept { return depth_; }

  /// Precomputed triangle (public for tests).
  struct Tri {
    Vec3 v0, e1, e2, n;  // n unit
  };
  [[nodiscard]] const std::vector<Tri>& triangles() const noexcept { return tris_; }

 private:
  struct Node {
    Eigen::AlignedBox3d box;
    std::int32_t left = -1;  // inner: children left, left + 1... (see build); leaf: -1
    std::int32_t right = -1;
    std::uint32_t first = 0;  // leaf: first index into order_
    std::uint32_t count = 0;  // leaf: triangles
  };
  int build(std::vector<std::uint32_t>& ids, std::size_t lo, std::size_t hi, int level);

  std::vector<Tri> tris_;
  std::vector<std::uint32_t> order_;
  std::vector<Node> nodes_;
  std::vector<Vec3> centroids_;  // build only
  Eigen::AlignedBox3d bounds_;
  std::size_t vertex_count_ = 0;
  int depth_ = 0;
};

/// The traversal stack of TriangleMesh queries bounds the tree depth.
inline constexpr int kMaxMeshDepth = 48;

/// One rigid object. Its frame: origin `position`, axes the columns of `rotation` (device base
/// frame). Shapes in that frame: plane z = 0 with the solid below (normal +z); sphere of
/// `radius` at the origin; box of `half_extents`; capsule of `radius` around the z segment
/// [-half_length, half_length]; mesh vertices (already scaled).
struct SceneObject {
  std::string name;
  std::uint32_t id = 0;  // ContactSet object_id (1, 2, ... in file order)
  ShapeKind shape = ShapeKind::kSphere;
  std::size_t material = 0;  // index into Scene::materials
  Vec3 position = Vec3::Zero();
  Mat3 rotation = Mat3::Identity();
  double radius = 0.0;
  Vec3 half_extents = Vec3::Zero();
  double half_length = 0.0;
  std::shared_ptr<const TriangleMesh> mesh;
  std::string mesh_path;             // as resolved (for messages)
  Eigen::AlignedBox3d world_bounds;  // empty box for a plane (unbounded)
  bool bounded = true;               // false: plane

  /// First entry of the segment a -> b into the solid (primitives: only from outside; a
  /// segment starting inside never hits, so a point can always leave) or first crossing of
  /// a mesh triangle. World frame. Real-time safe.
  [[nodiscard]] bool segment_cast(const Vec3& a, const Vec3& b, SegmentHit& hit) const noexcept;
  /// Whether p is inside the solid (mesh: parity test). Real-time safe.
  [[nodiscard]] bool contains(const Vec3& p) const noexcept;
  /// Derives world_bounds after the shape is set (configure time).
  void update_bounds();
};

struct Scene {
  std::vector<Material> materials;
  std::vector<SceneObject> objects;
  /// The handle's tool point in the platform frame (m): the point the handle touches with.
  Vec3 tool_point = Vec3::Zero();
  /// Proxy contact stand-off from the surface (m).
  double proxy_epsilon = 1e-6;
  std::string origin;  // file it came from

  /// First crossing of a -> b over all objects (object index in `object`). Real-time safe.
  [[nodiscard]] bool segment_cast(const Vec3& a, const Vec3& b, SegmentHit& hit,
                                  int& object) const noexcept;
  [[nodiscard]] std::size_t triangle_count() const noexcept;
  /// Configure time: checks indices and parameters (throws ConfigError).
  void validate() const;
};

/// Parses a scene from YAML text; mesh paths are relative to `base_dir`. Throws
/// common::ConfigError naming the field ("objects[1].mesh") and the reason.
Scene parse_scene(const std::string& yaml_text, const std::string& origin,
                  const std::string& base_dir);
/// Loads a scene file (mesh paths relative to the file's directory).
Scene load_scene(const std::string& path);
/// The shipped scene: common::deploy_dir() + "/scenes/default.yaml".
std::string default_scene_path();
/// The scene keys with type, range, unit and default (Markdown, docs/virtual_env.md).
std::string scene_keys();
/// Loads a triangle mesh file through assimp (OBJ, STL, PLY, ...), vertices times `scale`.
/// Throws ConfigError(field, reason) when the file cannot be read or holds no triangles.
std::shared_ptr<const TriangleMesh> load_mesh(const std::string& path, double scale,
                                              const std::string& field);

}  // namespace cdhd::remote
