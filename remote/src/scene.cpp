// Scene of the virtual environment: shapes, segment casts, the mesh AABB tree, YAML loading.
#include "cdhd/remote/scene.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cdhd/common/config_file.hpp>
#include <cdhd/common/deploy_paths.hpp>
#include <cdhd/common/yaml_binding.hpp>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numbers>

namespace cdhd::remote {

using common::ConfigError;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Casts accept a crossing up to this fraction (and report it at 1): an end point that the
// inside test puts on or just inside a surface is hit, never missed by rounding (a missed
// crossing would let the proxy in, and a point inside leaves freely).
constexpr double kEnd = 1.0 + 1e-9;

// Slab test of the segment a + t d, t in [t0, t1], against an axis-aligned box. Narrows
// [t0, t1] to the overlap; `axis` gets the axis of the entering slab (-1: started inside).
bool clip_box(const Vec3& a, const Vec3& d, const Vec3& lo, const Vec3& hi, double& t0, double& t1,
              int* axis = nullptr) noexcept {
  int enter = -1;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-300) {
      if (a[i] < lo[i] || a[i] > hi[i]) return false;
      continue;
    }
    const double inv = 1.0 / d[i];
    double ta = (lo[i] - a[i]) * inv;
    double tb = (hi[i] - a[i]) * inv;
    if (ta > tb) std::swap(ta, tb);
    if (ta > t0) {
      t0 = ta;
      enter = i;
    }
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  if (axis != nullptr) *axis = enter;
  return true;
}

// Entry of a + t d (t in [0, 1]) into the sphere |x - c| <= r from outside.
bool cast_sphere(const Vec3& a, const Vec3& d, const Vec3& c, double r, double& t,
                 Vec3& n) noexcept {
  const Vec3 m = a - c;
  const double cc = m.squaredNorm() - r * r;
  if (cc <= 0.0) return false;  // inside: free to leave
  const double aa = d.squaredNorm();
  if (aa <= 0.0) return false;
  const double bb = m.dot(d);
  if (bb >= 0.0) return false;  // moving away
  const double disc = bb * bb - aa * cc;
  if (disc < 0.0) return false;
  const double tt = (-bb - std::sqrt(disc)) / aa;
  if (tt < 0.0 || tt > kEnd) return false;
  t = std::min(tt, 1.0);
  n = (m + t * d).normalized();
  return true;
}

// Entry into the infinite cylinder x^2 + y^2 <= r^2 with z in [-l, l] through its side.
bool cast_cylinder_side(const Vec3& a, const Vec3& d, double r, double l, double& t,
                        Vec3& n) noexcept {
  const double cc = a.x() * a.x() + a.y() * a.y() - r * r;
  if (cc <= 0.0) return false;
  const double aa = d.x() * d.x() + d.y() * d.y();
  if (aa <= 0.0) return false;
  const double bb = a.x() * d.x() + a.y() * d.y();
  if (bb >= 0.0) return false;
  const double disc = bb * bb - aa * cc;
  if (disc < 0.0) return false;
  const double tt = (-bb - std::sqrt(disc)) / aa;
  if (tt < 0.0 || tt > kEnd) return false;
  const Vec3 p = a + std::min(tt, 1.0) * d;
  if (p.z() < -l || p.z() > l) return false;
  t = std::min(tt, 1.0);
  n = Vec3(p.x(), p.y(), 0.0).normalized();
  return true;
}

double distance_to_axis_segment(const Vec3& p, double l) noexcept {
  const double z = std::clamp(p.z(), -l, l);
  return (p - Vec3(0.0, 0.0, z)).norm();
}

Mat3 rotation_rpy_deg(const std::array<double, 3>& rpy) {
  const double k = std::numbers::pi / 180.0;
  return (Eigen::AngleAxisd(rpy[2] * k, Vec3::UnitZ()) *
          Eigen::AngleAxisd(rpy[1] * k, Vec3::UnitY()) *
          Eigen::AngleAxisd(rpy[0] * k, Vec3::UnitX()))
      .toRotationMatrix();
}

}  // namespace

const char* to_string(ShapeKind kind) noexcept {
  switch (kind) {
    case ShapeKind::kPlane:
      return "plane";
    case ShapeKind::kSphere:
      return "sphere";
    case ShapeKind::kBox:
      return "box";
    case ShapeKind::kCapsule:
      return "capsule";
    case ShapeKind::kMesh:
      return "mesh";
  }
  return "?";
}

// ---------------------------------------------------------------------------------------
// TriangleMesh

std::shared_ptr<const TriangleMesh> TriangleMesh::make(std::vector<Vec3> vertices,
                                                       const std::vector<Triangle>& triangles,
                                                       const std::string& what) {
  auto mesh = std::shared_ptr<TriangleMesh>(new TriangleMesh());
  for (const Vec3& v : vertices) {
    if (!v.allFinite()) throw ConfigError(what, "a vertex is not finite");
  }
  mesh->vertex_count_ = vertices.size();
  mesh->tris_.reserve(triangles.size());
  for (const Triangle& tri : triangles) {
    for (std::uint32_t i : tri) {
      if (i >= vertices.size()) {
        throw ConfigError(what, "triangle index " + std::to_string(i) + " out of range (" +
                                    std::to_string(vertices.size()) + " vertices)");
      }
    }
    Tri t;
    t.v0 = vertices[tri[0]];
    t.e1 = vertices[tri[1]] - t.v0;
    t.e2 = vertices[tri[2]] - t.v0;
    const Vec3 n = t.e1.cross(t.e2);
    const double scale = std::max(t.e1.squaredNorm(), t.e2.squaredNorm());
    if (n.norm() <= 1e-12 * scale || scale <= 0.0) continue;  // degenerate
    t.n = n.normalized();
    mesh->tris_.push_back(t);
  }
  if (mesh->tris_.empty()) throw ConfigError(what, "no (non-degenerate) triangles");
  std::vector<std::uint32_t> ids(mesh->tris_.size());
  mesh->centroids_.resize(mesh->tris_.size());
  for (std::uint32_t i = 0; i < ids.size(); ++i) {
    ids[i] = i;
    const Tri& t = mesh->tris_[i];
    mesh->centroids_[i] = t.v0 + (t.e1 + t.e2) / 3.0;
  }
  mesh->nodes_.reserve(2 * ids.size());
  mesh->build(ids, 0, ids.size(), 1);
  mesh->order_ = std::move(ids);
  mesh->centroids_.clear();
  mesh->centroids_.shrink_to_fit();
  mesh->bounds_ = mesh->nodes_.front().box;
  if (mesh->depth_ > kMaxMeshDepth) throw ConfigError(what, "tree too deep");
  return mesh;
}

int TriangleMesh::build(std::vector<std::uint32_t>& ids, std::size_t lo, std::size_t hi,
                        int level) {
  depth_ = std::max(depth_, level);
  const int index = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  Eigen::AlignedBox3d box;
  Eigen::AlignedBox3d cbox;
  for (std::size_t i = lo; i < hi; ++i) {
    const Tri& t = tris_[ids[i]];
    box.extend(t.v0).extend(Vec3(t.v0 + t.e1)).extend(Vec3(t.v0 + t.e2));
    cbox.extend(centroids_[ids[i]]);
  }
  nodes_[static_cast<std::size_t>(index)].box = box;
  if (hi - lo <= 4) {
    Node& n = nodes_[static_cast<std::size_t>(index)];
    n.first = static_cast<std::uint32_t>(lo);
    n.count = static_cast<std::uint32_t>(hi - lo);
    return index;
  }
  int axis = 0;
  cbox.sizes().maxCoeff(&axis);
  const std::size_t mid = lo + (hi - lo) / 2;
  std::nth_element(ids.begin() + static_cast<std::ptrdiff_t>(lo),
                   ids.begin() + static_cast<std::ptrdiff_t>(mid),
                   ids.begin() + static_cast<std::ptrdiff_t>(hi),
                   [this, axis](std::uint32_t x, std::uint32_t y) {
                     return centroids_[x][axis] < centroids_[y][axis];
                   });
  const int left = build(ids, lo, mid, level + 1);
  const int right = build(ids, mid, hi, level + 1);
  nodes_[static_cast<std::size_t>(index)].left = left;
  nodes_[static_cast<std::size_t>(index)].right = right;
  return index;
}

bool TriangleMesh::segment_cast(const Vec3& a, const Vec3& b, SegmentHit& hit) const noexcept {
  const Vec3 d = b - a;
  double best = kInf;
  const Tri* best_tri = nullptr;
  std::array<std::int32_t, kMaxMeshDepth + 2> stack{};
  int top = 0;
  stack[top++] = 0;
  constexpr double kTol = 1e-9;  // barycentric slack: no leak through shared edges
  while (top > 0) {
    const Node& node = nodes_[static_cast<std::size_t>(stack[--top])];
    double t0 = 0.0;
    double t1 = std::min(kEnd, best);
    if (!clip_box(a, d, node.box.min(), node.box.max(), t0, t1)) continue;
    if (node.left < 0) {
      for (std::uint32_t k = 0; k < node.count; ++k) {
        const Tri& tri = tris_[order_[node.first + k]];
        const Vec3 p = d.cross(tri.e2);
        const double det = tri.e1.dot(p);
        if (std::abs(det) < 1e-30) continue;  // parallel
        const double inv = 1.0 / det;
        const Vec3 s = a - tri.v0;
        const double u = s.dot(p) * inv;
        if (u < -kTol || u > 1.0 + kTol) continue;
        const Vec3 q = s.cross(tri.e1);
        const double v = d.dot(q) * inv;
        if (v < -kTol || u + v > 1.0 + kTol) continue;
        const double t = std::min(tri.e2.dot(q) * inv, kEnd);
        if (t < 0.0 || t >= kEnd || t >= best) continue;
        best = t;
        best_tri = &tri;
      }
      continue;
    }
    stack[top++] = node.left;
    stack[top++] = node.right;
  }
  if (best_tri == nullptr) return false;
  hit.t = std::min(best, 1.0);
  hit.point = a + hit.t * d;
  hit.normal = best_tri->n.dot(d) <= 0.0 ? best_tri->n : Vec3(-best_tri->n);
  return true;
}

bool TriangleMesh::contains(const Vec3& p) const noexcept {
  // Parity of the crossings of a ray leaving the bounds (slightly tilted to avoid edges).
  const Vec3 dir = Vec3(1.0, 0.000123, 0.000371).normalized();
  const double reach = 2.0 * (bounds_.sizes().norm() + (p - bounds_.center()).norm()) + 1.0;
  const Vec3 d = dir * reach;
  std::array<std::int32_t, kMaxMeshDepth + 2> stack{};
  int top = 0;
  stack[top++] = 0;
  int crossings = 0;
  while (top > 0) {
    const Node& node = nodes_[static_cast<std::size_t>(stack[--top])];
    double t0 = 0.0;
    double t1 = 1.0;
    if (!clip_box(p, d, node.box.min(), node.box.max(), t0, t1)) continue;
    if (node.left < 0) {
      for (std::uint32_t k = 0; k < node.count; ++k) {
        const Tri& tri = tris_[order_[node.first + k]];
        const Vec3 pp = d.cross(tri.e2);
        const double det = tri.e1.dot(pp);
        if (std::abs(det) < 1e-30) continue;
        const double inv = 1.0 / det;
        const Vec3 s = p - tri.v0;
        const double u = s.dot(pp) * inv;
        if (u < 0.0 || u > 1.0) continue;
        const Vec3 q = s.cross(tri.e1);
        const double v = d.dot(q) * inv;
        if (v < 0.0 || u + v > 1.0) continue;
        const double t = tri.e2.dot(q) * inv;
        if (t > 0.0 && t <= 1.0) ++crossings;
      }
      continue;
    }
    stack[top++] = node.left;
    stack[top++] = node.right;
  }
  return (crossings % 2) == 1;
}

// ---------------------------------------------------------------------------------------
// SceneObject

bool SceneObject::segment_cast(const Vec3& a, const Vec3& b, SegmentHit& hit) const noexcept {
  const Vec3 al = rotation.transpose() * (a - position);
  const Vec3 bl = rotation.transpose() * (b - position);
  const Vec3 d = bl - al;
  double t = 0.0;
  Vec3 n = Vec3::UnitZ();
  bool found = false;
  switch (shape) {
    case ShapeKind::kPlane:
      if (al.z() > 0.0 && bl.z() <= 0.0) {
        t = al.z() / (al.z() - bl.z());
        n = Vec3::UnitZ();
        found = true;
      }
      break;
    case ShapeKind::kSphere:
      found = cast_sphere(al, d, Vec3::Zero(), radius, t, n);
      break;
    case ShapeKind::kBox: {
      const Vec3 lo = -half_extents;
      const Vec3 hi = half_extents;
      if ((al.array() >= lo.array()).all() && (al.array() <= hi.array()).all()) break;  // inside
      double t0 = 0.0;
      double t1 = kEnd;
      int axis = -1;
      if (clip_box(al, d, lo, hi, t0, t1, &axis) && axis >= 0) {
        t = std::min(t0, 1.0);
        n = Vec3::Zero();
        n[axis] = d[axis] > 0.0 ? -1.0 : 1.0;
        found = true;
      }
      break;
    }
    case ShapeKind::kCapsule: {
      if (distance_to_axis_segment(al, half_length) <= radius) break;  // inside
      double best = kInf;
      double tt = 0.0;
      Vec3 nn;
      if (cast_cylinder_side(al, d, radius, half_length, tt, nn) && tt < best) {
        best = tt;
        n = nn;
      }
      for (const double zc : {-half_length, half_length}) {
        if (cast_sphere(al, d, Vec3(0.0, 0.0, zc), radius, tt, nn) && tt < best) {
          best = tt;
          n = nn;
        }
      }
      if (best <= 1.0) {  // (the casts clamp to 1)
        t = best;
        found = true;
      }
      break;
    }
    case ShapeKind::kMesh: {
      SegmentHit local;
      if (mesh && mesh->segment_cast(al, bl, local)) {
        t = local.t;
        n = local.normal;
        found = true;
      }
      break;
    }
  }
  if (!found) return false;
  hit.t = t;
  hit.point = a + t * (b - a);
  hit.normal = (rotation * n).normalized();
  return true;
}

bool SceneObject::contains(const Vec3& p) const noexcept {
  const Vec3 l = rotation.transpose() * (p - position);
  switch (shape) {
    case ShapeKind::kPlane:
      return l.z() <= 0.0;
    case ShapeKind::kSphere:
      return l.norm() <= radius;
    case ShapeKind::kBox:
      return (l.array().abs() <= half_extents.array()).all();
    case ShapeKind::kCapsule:
      return distance_to_axis_segment(l, half_length) <= radius;
    case ShapeKind::kMesh:
      return mesh && mesh->contains(l);
  }
  return false;
}

void SceneObject::update_bounds() {
  bounded = shape != ShapeKind::kPlane;
  world_bounds.setEmpty();
  if (!bounded) return;
  Eigen::AlignedBox3d local;
  switch (shape) {
    case ShapeKind::kSphere:
      local = Eigen::AlignedBox3d(Vec3::Constant(-radius), Vec3::Constant(radius));
      break;
    case ShapeKind::kBox:
      local = Eigen::AlignedBox3d(-half_extents, half_extents);
      break;
    case ShapeKind::kCapsule:
      local = Eigen::AlignedBox3d(Vec3(-radius, -radius, -half_length - radius),
                                  Vec3(radius, radius, half_length + radius));
      break;
    case ShapeKind::kMesh:
      local = mesh->bounds();
      break;
    case ShapeKind::kPlane:
      break;
  }
  for (int i = 0; i < 8; ++i) {
    world_bounds.extend(
        Vec3(position + rotation * local.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i))));
  }
  // A little slack so that segments grazing the surface are not culled by rounding.
  world_bounds.min().array() -= 1e-6;
  world_bounds.max().array() += 1e-6;
}

// ---------------------------------------------------------------------------------------
// Scene

bool Scene::segment_cast(const Vec3& a, const Vec3& b, SegmentHit& hit,
                         int& object) const noexcept {
  bool found = false;
  const Eigen::AlignedBox3d seg(a.cwiseMin(b), a.cwiseMax(b));
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const SceneObject& o = objects[i];
    if (o.bounded && !o.world_bounds.intersects(seg)) continue;
    SegmentHit h;
    if (o.segment_cast(a, b, h) && (!found || h.t < hit.t)) {
      hit = h;
      object = static_cast<int>(i);
      found = true;
    }
  }
  return found;
}

std::size_t Scene::triangle_count() const noexcept {
  std::size_t n = 0;
  for (const SceneObject& o : objects) {
    if (o.mesh) n += o.mesh->triangle_count();
  }
  return n;
}

void Scene::validate() const {
  if (!tool_point.allFinite()) throw ConfigError("tool_point", "not finite");
  for (std::size_t i = 0; i < materials.size(); ++i) {
    const Material& m = materials[i];
    const std::string f = "materials[" + std::to_string(i) + "]";
    common::require_non_negative(f + ".stiffness", m.stiffness);
    common::require_non_negative(f + ".damping", m.damping);
    common::require_non_negative(f + ".static_friction", m.static_friction);
    common::require_non_negative(f + ".dynamic_friction", m.dynamic_friction);
    if (m.dynamic_friction > m.static_friction) {
      throw ConfigError(f + ".dynamic_friction", "must not exceed static_friction (" +
                                                     std::to_string(m.static_friction) + ")");
    }
  }
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const SceneObject& o = objects[i];
    const std::string f = "objects[" + std::to_string(i) + "]";
    if (o.material >= materials.size()) throw ConfigError(f + ".material", "index out of range");
    if (o.shape == ShapeKind::kMesh && !o.mesh) throw ConfigError(f + ".mesh", "no mesh");
    if (!o.position.allFinite()) throw ConfigError(f + ".position", "not finite");
  }
}

// ---------------------------------------------------------------------------------------
// Loading

std::shared_ptr<const TriangleMesh> load_mesh(const std::string& path, double scale,
                                              const std::string& field) {
  std::error_code ec;
  const auto type = std::filesystem::status(path, ec).type();
  if (type == std::filesystem::file_type::directory) {
    throw ConfigError(field, "mesh path '" + path + "' is a directory, not a mesh file");
  }
  if (type == std::filesystem::file_type::not_found) {
    throw ConfigError(field, "mesh file '" + path + "' does not exist");
  }
  if (type != std::filesystem::file_type::regular) {
    throw ConfigError(field, "mesh path '" + path + "' is not a regular file");
  }
  Assimp::Importer importer;
  const aiScene* s =
      importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                  aiProcess_PreTransformVertices | aiProcess_SortByPType);
  if (s == nullptr) {
    throw ConfigError(field, "cannot read mesh '" + path + "': " + importer.GetErrorString());
  }
  std::vector<Vec3> vertices;
  std::vector<TriangleMesh::Triangle> triangles;
  for (unsigned m = 0; m < s->mNumMeshes; ++m) {
    const aiMesh* mesh = s->mMeshes[m];
    const auto base = static_cast<std::uint32_t>(vertices.size());
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D& p = mesh->mVertices[v];
      vertices.emplace_back(scale * p.x, scale * p.y, scale * p.z);
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines
      triangles.push_back(
          {base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
    }
  }
  if (triangles.empty()) throw ConfigError(field, "mesh '" + path + "' holds no triangles");
  return TriangleMesh::make(std::move(vertices), triangles, field);
}

namespace {

struct MaterialSpec {
  Material m;
};

struct ObjectSpec {
  std::string name;
  ShapeKind shape = ShapeKind::kSphere;
  std::string material;
  std::array<double, 3> position{};
  std::array<double, 3> rpy_deg{};
  std::array<double, 3> normal{0.0, 0.0, 1.0};
  double radius = 0.01;
  std::array<double, 3> half_extents{0.01, 0.01, 0.01};
  double half_length = 0.01;
  std::string mesh;
  double scale = 1.0;
  bool has_rpy = false, has_normal = false, has_radius = false, has_half_extents = false,
       has_half_length = false, has_mesh = false, has_scale = false;
};

struct SceneSpec {
  std::string units = "m";
  std::array<double, 3> tool_point{};
  std::vector<MaterialSpec> materials;
  std::vector<ObjectSpec> objects;
};

const std::string kNamePattern = "[A-Za-z0-9_.+-]{1,64}";

void bind_scene(common::YamlSchema& s, SceneSpec& spec) {
  using Number = common::YamlNumber;
  s.choice<std::string>("units", &spec.units, {{"m", "m"}},
                        {.optional = true, .doc = "SI only: m, N/m, N*s/m"});
  s.numbers("tool_point", spec.tool_point,
            Number{.min = -1.0,
                   .max = 1.0,
                   .unit = "m",
                   .optional = true,
                   .doc = "the handle's contact point in the platform frame (handle centre: 0)"});
  s.list("materials", &spec.materials,
         [](common::YamlSchema& m, MaterialSpec& e) {
           m.text("name", &e.m.name, {.pattern = kNamePattern, .doc = "referenced by objects"});
           m.number("stiffness", &e.m.stiffness,
                    {.min = 0.0, .max = 20000.0, .unit = "N/m", .doc = "proxy spring"});
           m.number("damping", &e.m.damping,
                    {.min = 0.0,
                     .max = 200.0,
                     .unit = "N*s/m",
                     .optional = true,
                     .doc = "contact damping on the point's velocity (passive if >= stiffness * "
                            "period / 2)"});
           m.number(
               "static_friction", &e.m.static_friction,
               {.min = 0.0, .max = 3.0, .optional = true, .doc = "mu_s: stick inside the cone"});
           m.number(
               "dynamic_friction", &e.m.dynamic_friction,
               {.min = 0.0, .max = 3.0, .optional = true, .doc = "mu_d <= mu_s: sliding friction"});
         },
         {.min_size = 1, .max_size = 32, .doc = "contact materials"});
  s.list(
      "objects", &spec.objects,
      [](common::YamlSchema& o, ObjectSpec& e) {
        o.text("name", &e.name, {.pattern = kNamePattern, .doc = "unique"});
        o.choice<ShapeKind>("shape", &e.shape,
                            {{"plane", ShapeKind::kPlane},
                             {"sphere", ShapeKind::kSphere},
                             {"box", ShapeKind::kBox},
                             {"capsule", ShapeKind::kCapsule},
                             {"mesh", ShapeKind::kMesh}},
                            {.doc = "plane | sphere | box | capsule | mesh"});
        o.text("material", &e.material, {.pattern = kNamePattern, .doc = "a materials[].name"});
        o.numbers("position", e.position,
                  Number{.min = -5.0, .max = 5.0, .unit = "m", .doc = "object frame origin"});
        o.numbers("rpy_deg", e.rpy_deg,
                  Number{.min = -360.0,
                         .max = 360.0,
                         .unit = "deg",
                         .optional = true,
                         .doc = "orientation R = Rz(yaw) Ry(pitch) Rx(roll)",
                         .present = &e.has_rpy});
        o.numbers("normal", e.normal,
                  Number{.min = -1.0,
                         .max = 1.0,
                         .optional = true,
                         .doc = "plane only: outward normal (instead of rpy_deg)",
                         .present = &e.has_normal});
        o.number("radius", &e.radius,
                 {.min = 1e-4,
                  .max = 5.0,
                  .unit = "m",
                  .optional = true,
                  .doc = "sphere, capsule",
                  .present = &e.has_radius});
        o.numbers("half_extents", e.half_extents,
                  Number{.min = 1e-4,
                         .max = 5.0,
                         .unit = "m",
                         .optional = true,
                         .doc = "box",
                         .present = &e.has_half_extents});
        o.number("half_length", &e.half_length,
                 {.min = 0.0,
                  .max = 5.0,
                  .unit = "m",
                  .optional = true,
                  .doc = "capsule: half the axis segment (along the object's z)",
                  .present = &e.has_half_length});
        o.text("mesh", &e.mesh,
               {.optional = true,
                .doc = "mesh: file read by assimp (OBJ, STL, PLY, ...), relative to the scene "
                       "file",
                .present = &e.has_mesh});
        o.number("scale", &e.scale,
                 {.min = 1e-6,
                  .max = 1e6,
                  .optional = true,
                  .doc = "mesh: vertex scale to metres (0.001 for a file in mm)",
                  .present = &e.has_scale});
      },
      {.min_size = 0, .max_size = 64, .doc = "rigid objects (ContactSet object_id = index + 1)"});
}

void require_key(bool present, const std::string& field, ShapeKind shape) {
  if (!present) throw ConfigError(field, std::string("required for a ") + to_string(shape));
}
void refuse_key(bool present, const std::string& field, ShapeKind shape) {
  if (present) throw ConfigError(field, std::string("not used by a ") + to_string(shape));
}

}  // namespace

Scene parse_scene(const std::string& yaml_text, const std::string& origin,
                  const std::string& base_dir) {
  SceneSpec spec;
  common::YamlSchema schema;
  bind_scene(schema, spec);
  schema.read_text(yaml_text, origin);

  Scene scene;
  scene.origin = origin;
  scene.tool_point = Vec3(spec.tool_point[0], spec.tool_point[1], spec.tool_point[2]);
  for (std::size_t i = 0; i < spec.materials.size(); ++i) {
    const Material& m = spec.materials[i].m;
    const std::string f = "materials[" + std::to_string(i) + "]";
    for (std::size_t j = 0; j < i; ++j) {
      if (scene.materials[j].name == m.name) {
        throw ConfigError(f + ".name", "'" + m.name + "' defined twice");
      }
    }
    if (m.dynamic_friction > m.static_friction) {
      throw ConfigError(f + ".dynamic_friction", "must not exceed static_friction (mu_d <= mu_s)");
    }
    scene.materials.push_back(m);
  }
  for (std::size_t i = 0; i < spec.objects.size(); ++i) {
    const ObjectSpec& e = spec.objects[i];
    const std::string f = "objects[" + std::to_string(i) + "]";
    for (std::size_t j = 0; j < i; ++j) {
      if (scene.objects[j].name == e.name) {
        throw ConfigError(f + ".name", "'" + e.name + "' defined twice");
      }
    }
    SceneObject o;
    o.name = e.name;
    o.id = static_cast<std::uint32_t>(i + 1);
    o.shape = e.shape;
    auto mat = std::find_if(scene.materials.begin(), scene.materials.end(),
                            [&](const Material& m) { return m.name == e.material; });
    if (mat == scene.materials.end()) {
      std::string known;
      for (const Material& m : scene.materials) known += (known.empty() ? "" : ", ") + m.name;
      throw ConfigError(f + ".material",
                        "unknown material '" + e.material + "' (defined: " + known + ")");
    }
    o.material = static_cast<std::size_t>(mat - scene.materials.begin());
    o.position = Vec3(e.position[0], e.position[1], e.position[2]);
    o.rotation = rotation_rpy_deg(e.rpy_deg);
    const bool plane = e.shape == ShapeKind::kPlane;
    const bool round = e.shape == ShapeKind::kSphere || e.shape == ShapeKind::kCapsule;
    if (e.has_normal) {
      if (!plane) refuse_key(true, f + ".normal", e.shape);
      if (e.has_rpy) throw ConfigError(f + ".normal", "give either normal or rpy_deg, not both");
      const Vec3 n(e.normal[0], e.normal[1], e.normal[2]);
      if (n.norm() < 1e-6) throw ConfigError(f + ".normal", "zero vector");
      o.rotation =
          Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), n.normalized()).toRotationMatrix();
    }
    if (round) {
      require_key(e.has_radius, f + ".radius", e.shape);
    } else {
      refuse_key(e.has_radius, f + ".radius", e.shape);
    }
    o.radius = e.radius;
    if (e.shape == ShapeKind::kBox) {
      require_key(e.has_half_extents, f + ".half_extents", e.shape);
    } else {
      refuse_key(e.has_half_extents, f + ".half_extents", e.shape);
    }
    o.half_extents = Vec3(e.half_extents[0], e.half_extents[1], e.half_extents[2]);
    if (e.shape == ShapeKind::kCapsule) {
      require_key(e.has_half_length, f + ".half_length", e.shape);
    } else {
      refuse_key(e.has_half_length, f + ".half_length", e.shape);
    }
    o.half_length = e.half_length;
    if (e.shape == ShapeKind::kMesh) {
      require_key(e.has_mesh, f + ".mesh", e.shape);
      if (e.mesh.empty()) throw ConfigError(f + ".mesh", "empty path");
      std::filesystem::path p(e.mesh);
      if (p.is_relative()) p = std::filesystem::path(base_dir) / p;
      o.mesh_path = p.lexically_normal().string();
      o.mesh = load_mesh(o.mesh_path, e.scale, f + ".mesh");
    } else {
      refuse_key(e.has_mesh, f + ".mesh", e.shape);
      refuse_key(e.has_scale, f + ".scale", e.shape);
    }
    o.update_bounds();
    scene.objects.push_back(std::move(o));
  }
  scene.validate();
  return scene;
}

Scene load_scene(const std::string& path) {
  const std::string text = common::read_config_file(path, "scene");
  const std::filesystem::path p(path);
  return parse_scene(text, path, p.has_parent_path() ? p.parent_path().string() : ".");
}

std::string default_scene_path() {
  return common::deploy_file("scenes/default.yaml");
}

std::string scene_keys() {
  SceneSpec spec;
  common::YamlSchema schema;
  bind_scene(schema, spec);
  return schema.describe();
}

}  // namespace cdhd::remote
