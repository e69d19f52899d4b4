// The virtual environment's scene: the shipped scene, config errors naming the field, mesh
// loading through assimp, the mesh tree against a brute-force search, the shapes' casts
// against their inside tests.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cdhd/common/config_error.hpp>
#include <cdhd/remote/scene.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <string>

namespace cdhd::test {
namespace {

using remote::Scene;
using remote::SceneObject;
using remote::SegmentHit;
using remote::ShapeKind;
using remote::TriangleMesh;
using remote::Vec3;

std::filesystem::path temp_dir() {
  auto dir =
      std::filesystem::temp_directory_path() / ("cdhd_scene_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

std::string write_file(const std::string& name, const std::string& text) {
  const auto path = temp_dir() / name;
  std::ofstream(path) << text;
  return path.string();
}

// A closed torus (major radius R, minor r) around the local z axis.
std::shared_ptr<const TriangleMesh> torus(double R, double r, int nu, int nv) {
  std::vector<Vec3> v;
  std::vector<TriangleMesh::Triangle> t;
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const double u = 2.0 * std::numbers::pi * i / nu;
      const double w = 2.0 * std::numbers::pi * j / nv;
      v.emplace_back((R + r * std::cos(w)) * std::cos(u), (R + r * std::cos(w)) * std::sin(u),
                     r * std::sin(w));
    }
  }
  auto id = [&](int i, int j) { return static_cast<std::uint32_t>((i % nu) * nv + (j % nv)); };
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      t.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      t.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return TriangleMesh::make(std::move(v), t, "torus");
}

const char* kCubeObj = R"(# unit cube, 1 x 1 x 1, centred
v -0.5 -0.5 -0.5
v 0.5 -0.5 -0.5
v 0.5 0.5 -0.5
v -0.5 0.5 -0.5
v -0.5 -0.5 0.5
v 0.5 -0.5 0.5
v 0.5 0.5 0.5
v -0.5 0.5 0.5
f 1 3 2
f 1 4 3
f 5 6 7
f 5 7 8
f 1 2 6
f 1 6 5
f 2 3 7
f 2 7 6
f 3 4 8
f 3 8 7
f 4 1 5
f 4 5 8
)";

std::string scene_text(const std::string& objects,
                       const std::string& materials =
                           "  - {name: soft, stiffness: 500, damping: 1, static_friction: 0.5, "
                           "dynamic_friction: 0.3}\n") {
  return "units: m\nmaterials:\n" + materials + "objects:\n" + objects;
}

// The field named by the ConfigError parse_scene throws for `text`.
std::string error_field(const std::string& text) {
  try {
    (void)remote::parse_scene(text, "test.yaml", temp_dir().string());
  } catch (const common::ConfigError& e) {
    return e.what();
  }
  return "<no error>";
}

TEST(Scene, ShippedSceneLoadsWithAMesh) {
  const Scene s = remote::load_scene(CDHD_SOURCE_DIR "/deploy/scenes/default.yaml");
  ASSERT_GE(s.objects.size(), 5u);
  bool mesh = false;
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    EXPECT_EQ(s.objects[i].id, i + 1);
    if (s.objects[i].shape == ShapeKind::kMesh) {
      mesh = true;
      EXPECT_EQ(s.objects[i].mesh->triangle_count(), 512u);  // 16 x 16 cells, 2 each
      // 60 mm patch in mm, scaled to metres.
      EXPECT_NEAR(s.objects[i].mesh->bounds().sizes().x(), 0.060, 1e-9);
    }
  }
  EXPECT_TRUE(mesh);
  for (ShapeKind k : {ShapeKind::kPlane, ShapeKind::kSphere, ShapeKind::kBox, ShapeKind::kCapsule,
                      ShapeKind::kMesh}) {
    EXPECT_TRUE(std::any_of(s.objects.begin(), s.objects.end(), [k](const SceneObject& o) {
      return o.shape == k;
    })) << remote::to_string(k);
  }
  // Passive at 1 kHz: damping >= stiffness * T / 2 for every shipped material.
  for (const auto& m : s.materials) EXPECT_GE(m.damping, m.stiffness * 0.001 / 2.0) << m.name;
}

TEST(Scene, ConfigErrorsNameTheField) {
  const std::string sphere = "  - {name: a, shape: sphere, material: soft, position: [0, 0, 0]";
  EXPECT_NE(error_field(scene_text(sphere + ", radius: 0.01}\n")).find("<no error>"),
            std::string::npos);
  struct Case {
    std::string text;
    std::string field;
    std::string reason;
  };
  const std::vector<Case> cases = {
      {scene_text(sphere + "}\n"), "objects[0].radius", "required for a sphere"},
      {scene_text(sphere + ", radius: -1}\n"), "objects[0].radius", ""},
      {scene_text(sphere + ", radius: 0.01, half_extents: [1, 1, 1]}\n"), "objects[0].half_extents",
       "not used by a sphere"},
      {scene_text("  - {name: a, shape: sphere, material: hard, position: [0, 0, 0], radius: "
                  "0.01}\n"),
       "objects[0].material", "unknown material 'hard'"},
      {scene_text(sphere + ", radius: 0.01}\n" + sphere + ", radius: 0.02}\n"), "objects[1].name",
       "twice"},
      {scene_text(sphere + ", radius: 0.01, colour: red}\n"), "objects[0].colour", ""},
      {scene_text("  - {name: a, shape: cone, material: soft, position: [0, 0, 0]}\n"),
       "objects[0].shape", ""},
      {scene_text("  - {name: a, shape: box, material: soft, position: [0, 0, 0]}\n"),
       "objects[0].half_extents", "required for a box"},
      {scene_text("  - {name: a, shape: capsule, material: soft, position: [0, 0, 0], radius: "
                  "0.01}\n"),
       "objects[0].half_length", "required for a capsule"},
      {scene_text("  - {name: a, shape: plane, material: soft, position: [0, 0, 0], normal: [0, "
                  "0, 0]}\n"),
       "objects[0].normal", "zero"},
      {scene_text("  - {name: a, shape: plane, material: soft, position: [0, 0, 0], normal: [0, "
                  "0, 1], rpy_deg: [0, 0, 0]}\n"),
       "objects[0].normal", "not both"},
      {scene_text("  - {name: a, shape: mesh, material: soft, position: [0, 0, 0], mesh: "
                  "missing.obj}\n"),
       "objects[0].mesh", "does not exist"},
      {scene_text("  - {name: a, shape: mesh, material: soft, position: [0, 0, 0]}\n"),
       "objects[0].mesh", "required for a mesh"},
      {scene_text(sphere + ", radius: 0.01, mesh: x.obj}\n"), "objects[0].mesh", "not used"},
      {scene_text(sphere + ", radius: 0.01}\n",
                  "  - {name: soft, stiffness: 500, static_friction: 0.2, dynamic_friction: "
                  "0.5}\n"),
       "materials[0].dynamic_friction", "static_friction"},
      {scene_text(sphere + ", radius: 0.01}\n", "  - {name: soft, stiffness: -5}\n"),
       "materials[0].stiffness", ""},
      {scene_text(sphere + ", radius: 0.01}\n", "  - {name: soft}\n"), "materials[0].stiffness",
       ""},
      {scene_text(sphere + ", radius: 0.01}\n",
                  "  - {name: soft, stiffness: 5}\n  - {name: soft, stiffness: 6}\n"),
       "materials[1].name", "twice"},
      {scene_text(sphere + ", radius: 0.01, position: [0, 0, 0]}\n"), "position", ""},
      {"units: mm\nmaterials:\n  - {name: soft, stiffness: 5}\nobjects: []\n", "units", ""},
      {"", "test.yaml", ""},
  };
  for (const Case& c : cases) {
    const std::string e = error_field(c.text);
    EXPECT_NE(e.find(c.field), std::string::npos) << "expected field " << c.field << ": " << e;
    if (!c.reason.empty()) {
      EXPECT_NE(e.find(c.reason), std::string::npos) << "expected '" << c.reason << "': " << e;
    }
  }
}

TEST(Scene, MeshIsReadThroughAssimpRelativeToTheSceneFile) {
  write_file("cube.obj", kCubeObj);
  const std::string path = write_file(
      "cube_scene.yaml",
      scene_text("  - {name: c, shape: mesh, material: soft, position: [0.1, 0, 0], mesh: "
                 "cube.obj, scale: 0.02}\n"));
  const Scene s = remote::load_scene(path);
  ASSERT_EQ(s.objects.size(), 1u);
  const auto& mesh = *s.objects[0].mesh;
  EXPECT_EQ(mesh.triangle_count(), 12u);
  EXPECT_NEAR(mesh.bounds().sizes().x(), 0.02, 1e-12);
  // Closed: the parity test agrees with the box it is.
  EXPECT_TRUE(s.objects[0].contains(Vec3(0.1, 0.0, 0.0)));
  EXPECT_TRUE(s.objects[0].contains(Vec3(0.109, 0.009, -0.009)));
  EXPECT_FALSE(s.objects[0].contains(Vec3(0.111, 0.0, 0.0)));
  EXPECT_FALSE(s.objects[0].contains(Vec3(0.0, 0.0, 0.0)));
  // A file that is not a mesh.
  write_file("junk.obj", "this is not a mesh\n");
  const std::string e = error_field(scene_text(
      "  - {name: c, shape: mesh, material: soft, position: [0, 0, 0], mesh: junk.obj}\n"));
  EXPECT_NE(e.find("objects[0].mesh"), std::string::npos) << e;
}

// A mesh path naming a directory says so (it was reported as "does not exist", sending the
// user to look for a missing file).
TEST(Scene, MeshPathThatIsADirectoryIsNamedAsOne) {
  std::filesystem::create_directories(temp_dir() / "meshes.obj");
  const std::string e = error_field(scene_text(
      "  - {name: c, shape: mesh, material: soft, position: [0, 0, 0], mesh: meshes.obj}\n"));
  EXPECT_NE(e.find("objects[0].mesh"), std::string::npos) << e;
  EXPECT_NE(e.find("is a directory"), std::string::npos) << e;
  EXPECT_EQ(e.find("does not exist"), std::string::npos) << e;
}

// The tree's first hit equals the first hit of a brute-force search over every triangle.
TEST(Scene, MeshTreeFindsTheSameFirstHitAsBruteForce) {
  const auto mesh = torus(0.05, 0.015, 60, 30);
  ASSERT_EQ(mesh->triangle_count(), 3600u);
  EXPECT_LE(mesh->depth(), 14);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.08, 0.08);
  int hits = 0;
  for (int k = 0; k < 2000; ++k) {
    const Vec3 a(u(rng), u(rng), u(rng));
    const Vec3 b(u(rng), u(rng), u(rng));
    double best = 2.0;
    for (const auto& t : mesh->triangles()) {
      // Plane crossing inside the triangle (barycentric), independent of Möller-Trumbore.
      const Vec3 d = b - a;
      const double den = t.n.dot(d);
      if (std::abs(den) < 1e-15) continue;
      const double s = t.n.dot(t.v0 - a) / den;
      if (s < 0.0 || s > 1.0) continue;
      const Vec3 p = a + s * d - t.v0;
      const double d00 = t.e1.dot(t.e1), d01 = t.e1.dot(t.e2), d11 = t.e2.dot(t.e2);
      const double d20 = p.dot(t.e1), d21 = p.dot(t.e2);
      const double den2 = d00 * d11 - d01 * d01;
      const double v = (d11 * d20 - d01 * d21) / den2;
      const double w = (d00 * d21 - d01 * d20) / den2;
      if (v < 0.0 || w < 0.0 || v + w > 1.0) continue;
      best = std::min(best, s);
    }
    SegmentHit h;
    const bool hit = mesh->segment_cast(a, b, h);
    EXPECT_EQ(hit, best <= 1.0) << k;
    if (hit && best <= 1.0) {
      ++hits;
      EXPECT_NEAR(h.t, best, 1e-9) << k;
      EXPECT_LE(h.normal.dot(b - a), 0.0) << "normal faces the segment's origin";
    }
  }
  EXPECT_GT(hits, 200);
}

// For every primitive: a segment from an outside point to an inside point hits the surface;
// the hit lies on the boundary (just outside one side, just inside the other), the normal
// points back out; a segment starting inside never hits.
TEST(Scene, PrimitiveCastsAgreeWithTheirInsideTests) {
  std::vector<SceneObject> objects(5);
  objects[0].shape = ShapeKind::kPlane;
  objects[1].shape = ShapeKind::kSphere;
  objects[1].radius = 0.03;
  objects[2].shape = ShapeKind::kBox;
  objects[2].half_extents = Vec3(0.02, 0.03, 0.01);
  objects[3].shape = ShapeKind::kCapsule;
  objects[3].radius = 0.015;
  objects[3].half_length = 0.02;
  objects[4].shape = ShapeKind::kMesh;
  objects[4].mesh = torus(0.04, 0.015, 48, 24);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.07, 0.07);
  for (auto& o : objects) {
    o.position = Vec3(0.01, -0.02, 0.005);
    o.rotation = Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized()).toRotationMatrix();
    o.update_bounds();
    int checked = 0;
    for (int k = 0; k < 4000 && checked < 300; ++k) {
      const Vec3 a = o.position + Vec3(u(rng), u(rng), u(rng));
      const Vec3 b = o.position + Vec3(u(rng), u(rng), u(rng)) * 0.5;
      if (o.contains(a) || !o.contains(b)) continue;
      ++checked;
      SegmentHit h;
      ASSERT_TRUE(o.segment_cast(a, b, h)) << remote::to_string(o.shape) << " " << k;
      EXPECT_FALSE(o.contains(h.point + 1e-7 * h.normal)) << remote::to_string(o.shape);
      if (o.shape != ShapeKind::kMesh) {  // the faceted torus is not its smooth inside test
        EXPECT_TRUE(o.contains(h.point - 1e-7 * h.normal)) << remote::to_string(o.shape);
      }
      EXPECT_LT(h.normal.dot(b - a), 0.0);
      EXPECT_NEAR(h.normal.norm(), 1.0, 1e-12);
      // Nothing is crossed before the hit.
      SegmentHit before;
      if (h.t > 1e-6) {
        EXPECT_FALSE(o.segment_cast(a, a + (h.t - 1e-6) * (b - a), before));
      }
      if (o.shape != ShapeKind::kMesh) {
        SegmentHit out;
        EXPECT_FALSE(o.segment_cast(b, a, out)) << "a point inside leaves freely";
      }
    }
    EXPECT_GE(checked, 100) << remote::to_string(o.shape);
  }
}

}  // namespace
}  // namespace cdhd::test
