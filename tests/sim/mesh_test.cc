#include "sim/mesh.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <utility>

#include "common/error.h"

namespace smnet::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Signed volume of a mesh (positive when closed with outward counter-clockwise triangles).
double SignedVolume(const TriangleMesh& mesh) {
  double volume = 0.0;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>(), b = mesh.vertices[t[1]].cast<double>(),
                          c = mesh.vertices[t[2]].cast<double>();
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return volume;
}

// True when every directed edge is matched by exactly one opposite edge (closed, consistently wound).
bool IsClosedAndConsistent(const TriangleMesh& mesh) {
  std::map<std::pair<int, int>, int> edges;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) ++edges[{t[k], t[(k + 1) % 3]}];
  }
  for (const auto& [edge, count] : edges) {
    if (count != 1) return false;
    const auto opposite = edges.find({edge.second, edge.first});
    if (opposite == edges.end() || opposite->second != 1) return false;
  }
  return true;
}

// Minimum over triangles of the dot product of the unit normal with the direction from `centre` to the
// triangle centroid: positive when every face of a convex shape around `centre` points outward.
double MinOutwardness(const TriangleMesh& mesh, const Eigen::Vector3d& centre) {
  double worst = 1.0;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>(), b = mesh.vertices[t[1]].cast<double>(),
                          c = mesh.vertices[t[2]].cast<double>();
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    worst = std::min(worst, n.dot(((a + b + c) / 3.0 - centre).normalized()));
  }
  return worst;
}

Rigid3d RandomPose(std::mt19937_64* rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  const Eigen::Quaterniond q(gauss(*rng), gauss(*rng), gauss(*rng), gauss(*rng));
  return Rigid3d(q.normalized(), Eigen::Vector3d(gauss(*rng), gauss(*rng), gauss(*rng)));
}

TEST(MeshBuilders, BoxIsClosedOutwardWithExactVolumeAndBounds) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    TriangleMesh mesh;
    const uint16_t m = mesh.AddMaterial(Material());
    const Eigen::Vector3f size(0.3f + trial, 1.2f, 0.45f);
    const Rigid3d pose = trial == 0 ? Rigid3d() : RandomPose(&rng);
    AddBox(&mesh, size, m, pose);
    mesh.Check();
    EXPECT_EQ(mesh.vertices.size(), 8u);
    EXPECT_EQ(mesh.num_triangles(), 12u);
    EXPECT_TRUE(IsClosedAndConsistent(mesh));
    EXPECT_NEAR(SignedVolume(mesh), size.prod(), 1e-5 * size.prod());
    EXPECT_GT(MinOutwardness(mesh, pose.translation), 0.0);
    if (trial == 0) {
      EXPECT_TRUE(mesh.MinBound().isApprox(-0.5f * size));
      EXPECT_TRUE(mesh.MaxBound().isApprox(0.5f * size));
    }
  }
}

TEST(MeshBuilders, CylinderAndConeAreClosedOutwardWithPolygonalFrustumVolume) {
  const struct {
    float r0, r1, h;
    int segments;
  } cases[] = {{0.5f, 0.5f, 2.0f, 32}, {0.4f, 0.1f, 0.7f, 12}, {0.3f, 0.0f, 1.0f, 24}, {0.0f, 0.6f, 0.5f, 5}};
  std::mt19937_64 rng(11);
  for (const auto& c : cases) {
    TriangleMesh mesh;
    const uint16_t m = mesh.AddMaterial(Material());
    const Rigid3d pose = RandomPose(&rng);
    AddCylinder(&mesh, c.r0, c.r1, c.h, c.segments, m, pose);
    mesh.Check();
    EXPECT_TRUE(IsClosedAndConsistent(mesh)) << c.r0 << " " << c.r1;
    // Cross-sections are similar regular polygons, so the frustum formula is exact for the mesh.
    const double area_factor = 0.5 * c.segments * std::sin(2.0 * kPi / c.segments);
    const double a0 = area_factor * c.r0 * c.r0, a1 = area_factor * c.r1 * c.r1;
    const double polygon_volume = c.h / 3.0 * (a0 + a1 + std::sqrt(a0 * a1));
    EXPECT_NEAR(SignedVolume(mesh), polygon_volume, 1e-5);
    const double analytic = kPi * c.h / 3.0 * (c.r0 * c.r0 + c.r1 * c.r1 + c.r0 * c.r1);
    EXPECT_NEAR(SignedVolume(mesh), analytic, analytic * 2.0 * (1.0 - area_factor / kPi) + 1e-6);
    EXPECT_GT(MinOutwardness(mesh, pose * Eigen::Vector3d(0, 0, c.h / 2.0)), 0.0);
  }
}

TEST(MeshBuilders, EllipsoidIsClosedOutwardWithVolumeConvergingToAnalytic) {
  const Eigen::Vector3f radii(0.5f, 0.3f, 0.8f);
  const double analytic = 4.0 / 3.0 * kPi * radii.cast<double>().prod();
  double previous_error = 1e9;
  for (int n : {8, 16, 48}) {
    TriangleMesh mesh;
    const uint16_t m = mesh.AddMaterial(Material());
    const Rigid3d pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized())),
                       Eigen::Vector3d(1, -2, 0.5));
    AddEllipsoid(&mesh, radii, n, 2 * n, m, pose);
    mesh.Check();
    EXPECT_EQ(mesh.vertices.size(), static_cast<size_t>(2 + (n - 1) * 2 * n));
    EXPECT_TRUE(IsClosedAndConsistent(mesh));
    const double volume = SignedVolume(mesh);
    EXPECT_GT(volume, 0.0);
    EXPECT_LT(volume, analytic);  // An inscribed polyhedron.
    const double error = analytic - volume;
    EXPECT_LT(error, previous_error);
    previous_error = error;
    EXPECT_GT(MinOutwardness(mesh, pose.translation), 0.0);
  }
  EXPECT_LT(previous_error, 0.005 * analytic);
}

TEST(MeshBuilders, RejectBadArguments) {
  TriangleMesh mesh;
  const uint16_t m = mesh.AddMaterial(Material());
  EXPECT_THROW(AddBox(&mesh, Eigen::Vector3f(1, 0, 1), m), InputError);
  EXPECT_THROW(AddBox(&mesh, Eigen::Vector3f(1, 1, 1), 3), InputError);
  EXPECT_THROW(AddCylinder(&mesh, 0.0f, 0.0f, 1.0f, 8, m), InputError);
  EXPECT_THROW(AddCylinder(&mesh, 1.0f, 1.0f, 1.0f, 2, m), InputError);
  EXPECT_THROW(AddEllipsoid(&mesh, Eigen::Vector3f(1, 1, 1), 1, 8, m), InputError);
  EXPECT_TRUE(mesh.triangles.empty());
}

TEST(TriangleMesh, AppendMovesVerticesAndOffsetsIndicesAndMaterials) {
  TriangleMesh a;
  const Material red{Rgb(255, 0, 0)};
  AddBox(&a, Eigen::Vector3f(1, 1, 1), a.AddMaterial(red));
  TriangleMesh b;
  const Material blue{Rgb(0, 0, 255)};
  b.AddMaterial(Material());
  AddBox(&b, Eigen::Vector3f(1, 2, 1), b.AddMaterial(blue));
  const Rigid3d a_from_b(Eigen::Quaterniond(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ())),
                         Eigen::Vector3d(5, 0, 0));
  a.Append(b, a_from_b);
  a.Check();
  ASSERT_EQ(a.num_triangles(), 24u);
  ASSERT_EQ(a.materials.size(), 3u);
  EXPECT_EQ(a.triangle_materials[0], 0);
  EXPECT_EQ(a.triangle_materials[12], 2);
  EXPECT_EQ(a.ColorAt(12, 0.2f, 0.2f, Eigen::Vector3f::Zero()), Rgb(0, 0, 255));
  EXPECT_TRUE(IsClosedAndConsistent(a));
  EXPECT_NEAR(SignedVolume(a), 1.0 + 2.0, 1e-5);
  // b spans y in [-1, 1]; rotated a quarter turn it spans x in [4, 6].
  EXPECT_TRUE(a.MaxBound().isApprox(Eigen::Vector3f(6, 0.5, 0.5)));
  EXPECT_TRUE(a.MinBound().isApprox(Eigen::Vector3f(-0.5, -0.5, -0.5)));
}

TEST(TriangleMesh, AppendOfColouredToUncolouredKeepsColoursPerVertex) {
  TriangleMesh plain;
  AddBox(&plain, Eigen::Vector3f(1, 1, 1), plain.AddMaterial(Material{Rgb(10, 20, 30)}));
  TriangleMesh coloured;
  AddBox(&coloured, Eigen::Vector3f(1, 1, 1), coloured.AddMaterial(Material()));
  coloured.vertex_colors.assign(coloured.vertices.size(), Rgb(200, 100, 0));
  plain.Append(coloured);
  plain.Check();
  ASSERT_EQ(plain.vertex_colors.size(), 16u);
  EXPECT_EQ(plain.ColorAt(0, 0.3f, 0.3f, Eigen::Vector3f::Zero()), Rgb(10, 20, 30));
  EXPECT_EQ(plain.ColorAt(12, 0.3f, 0.3f, Eigen::Vector3f::Zero()), Rgb(200, 100, 0));
}

TEST(TriangleMesh, CheckRejectsEachKindOfInconsistency) {
  TriangleMesh good;
  AddBox(&good, Eigen::Vector3f(1, 1, 1), good.AddMaterial(Material()));
  good.Check();
  TriangleMesh bad = good;
  bad.triangles[3][1] = 8;
  EXPECT_THROW(bad.Check(), InputError);
  bad = good;
  bad.triangles[3][1] = -1;
  EXPECT_THROW(bad.Check(), InputError);
  bad = good;
  bad.triangle_materials.pop_back();
  EXPECT_THROW(bad.Check(), InputError);
  bad = good;
  bad.triangle_materials[5] = 1;
  EXPECT_THROW(bad.Check(), InputError);
  bad = good;
  bad.vertices[2].y() = std::nanf("");
  EXPECT_THROW(bad.Check(), InputError);
  bad = good;
  bad.vertex_colors.assign(7, Rgb::Zero());
  EXPECT_THROW(bad.Check(), InputError);
}

TEST(TriangleMesh, VertexColoursInterpolateByBarycentrics) {
  TriangleMesh mesh;
  mesh.vertices = {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(1, 0, 0), Eigen::Vector3f(0, 1, 0)};
  mesh.triangles = {Eigen::Vector3i(0, 1, 2)};
  mesh.triangle_materials = {mesh.AddMaterial(Material())};
  mesh.vertex_colors = {Rgb(0, 0, 0), Rgb(200, 0, 0), Rgb(0, 100, 0)};
  mesh.Check();
  EXPECT_EQ(mesh.ColorAt(0, 0.0f, 0.0f, Eigen::Vector3f::Zero()), Rgb(0, 0, 0));
  EXPECT_EQ(mesh.ColorAt(0, 1.0f, 0.0f, Eigen::Vector3f::Zero()), Rgb(200, 0, 0));
  EXPECT_EQ(mesh.ColorAt(0, 0.5f, 0.5f, Eigen::Vector3f::Zero()), Rgb(100, 50, 0));
  EXPECT_EQ(mesh.ColorAt(0, 0.25f, 0.0f, Eigen::Vector3f::Zero()), Rgb(50, 0, 0));
}

TEST(Material, PatternsAlternateWithThePeriodAndNoiseIsSmoothAndBounded) {
  Material m;
  m.base = Rgb(200, 200, 200);
  m.accent = Rgb(20, 40, 60);
  m.period = 0.2f;
  m.pattern = Pattern::kSolid;
  EXPECT_EQ(m.ColorAt(Eigen::Vector3f(0.37f, -4, 2)), m.base);

  m.pattern = Pattern::kChecker;
  const Eigen::Vector3f p(0.01f, 0.02f, 0.03f);
  const Rgb c0 = m.ColorAt(p);
  EXPECT_TRUE(c0 == m.base || c0 == m.accent);
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::Vector3f step = Eigen::Vector3f::Unit(axis) * m.period;
    EXPECT_NE(m.ColorAt(p + step), c0) << axis;
    EXPECT_EQ(m.ColorAt(p + 2 * step), c0) << axis;
  }

  m.pattern = Pattern::kStripes;
  const Eigen::Vector3f across = Eigen::Vector3f::Ones().normalized() * m.period;
  const Rgb s0 = m.ColorAt(p);
  EXPECT_NE(m.ColorAt(p + across), s0);
  EXPECT_EQ(m.ColorAt(p + 2 * across), s0);
  // Along a direction perpendicular to the stripe direction the colour stays.
  EXPECT_EQ(m.ColorAt(p + Eigen::Vector3f(1, -1, 0) * 3.0f), s0);

  m.pattern = Pattern::kNoise;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> coord(-10.0f, 10.0f);
  int distinct_from_base = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3f q(coord(rng), coord(rng), coord(rng));
    const Rgb a = m.ColorAt(q);
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(a[k], std::min(m.base[k], m.accent[k]));
      EXPECT_LE(a[k], std::max(m.base[k], m.accent[k]));
    }
    // A step of 1% of the period changes each channel by little (continuity).
    const Rgb b = m.ColorAt(q + Eigen::Vector3f(0.002f, 0.0f, 0.0f));
    EXPECT_LE(std::abs(int(a[0]) - int(b[0])), 8);
    EXPECT_EQ(a, m.ColorAt(q));  // Deterministic.
    distinct_from_base += a != m.base;
  }
  EXPECT_GT(distinct_from_base, 150);
}

}  // namespace
}  // namespace smnet::sim

namespace smnet::sim {
namespace {

// A 2x2 texture: red, green on the top row, blue, white on the bottom.
std::shared_ptr<const Texture> FourTexels() {
  auto texture = std::make_shared<Texture>();
  texture->width = 2;
  texture->height = 2;
  texture->texels = {Rgb(255, 0, 0), Rgb(0, 255, 0), Rgb(0, 0, 255), Rgb(255, 255, 255)};
  return texture;
}

TEST(TriangleMesh, TexturedMaterialGivesTheTexelAtTheInterpolatedUv) {
  TriangleMesh mesh;
  Material material;
  material.texture = FourTexels();
  const uint16_t m = mesh.AddMaterial(material);
  AddBox(&mesh, Eigen::Vector3f(1, 1, 1), m);
  // Every vertex in the bottom-left quarter of the image, then one triangle's corners in the top-right.
  mesh.vertex_uvs.assign(mesh.vertices.size(), Eigen::Vector2f(0.25f, 0.25f));
  mesh.Check();
  EXPECT_EQ(mesh.ColorAt(0, 0.2f, 0.3f, Eigen::Vector3f::Zero()), Rgb(0, 0, 255));
  for (int k = 0; k < 3; ++k) mesh.vertex_uvs[mesh.triangles[0][k]] = Eigen::Vector2f(0.75f, 0.75f);
  EXPECT_EQ(mesh.ColorAt(0, 0.2f, 0.3f, Eigen::Vector3f::Zero()), Rgb(0, 255, 0));
  // Texture coordinates repeat outside [0, 1].
  for (int k = 0; k < 3; ++k) mesh.vertex_uvs[mesh.triangles[0][k]] = Eigen::Vector2f(1.75f, -0.75f);
  EXPECT_EQ(mesh.ColorAt(0, 0.2f, 0.3f, Eigen::Vector3f::Zero()), Rgb(255, 255, 255));
}

TEST(TriangleMesh, CheckRejectsBadTextureCoordinatesAndTexels) {
  TriangleMesh mesh;
  Material material;
  material.texture = FourTexels();
  AddBox(&mesh, Eigen::Vector3f(1, 1, 1), mesh.AddMaterial(material));
  mesh.vertex_uvs.assign(mesh.vertices.size() - 1, Eigen::Vector2f::Zero());
  EXPECT_THROW(mesh.Check(), InputError);
  mesh.vertex_uvs.assign(mesh.vertices.size(), Eigen::Vector2f::Zero());
  mesh.vertex_uvs[3].x() = NAN;
  EXPECT_THROW(mesh.Check(), InputError);
  mesh.vertex_uvs[3].x() = 0.0f;
  auto broken = std::make_shared<Texture>(*FourTexels());
  broken->texels.pop_back();
  mesh.materials[0].texture = broken;
  try {
    mesh.Check();
    FAIL() << "accepted 3 texels for a 2x2 texture";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("2x2 texture of 3 texels"));
  }
}

TEST(TriangleMesh, AppendKeepsTextureCoordinatesAndPadsUntexturedParts) {
  TriangleMesh plain, textured;
  AddBox(&plain, Eigen::Vector3f(1, 1, 1), plain.AddMaterial(Material()));
  Material material;
  material.texture = FourTexels();
  AddBox(&textured, Eigen::Vector3f(1, 1, 1), textured.AddMaterial(material));
  textured.vertex_uvs.assign(textured.vertices.size(), Eigen::Vector2f(0.75f, 0.75f));
  TriangleMesh joined = plain;
  joined.Append(textured);
  joined.Append(plain);
  joined.Check();
  ASSERT_EQ(joined.vertex_uvs.size(), joined.vertices.size());
  EXPECT_EQ(joined.vertex_uvs.front(), Eigen::Vector2f::Zero());
  EXPECT_EQ(joined.vertex_uvs[plain.vertices.size()], Eigen::Vector2f(0.75f, 0.75f));
  EXPECT_EQ(joined.ColorAt(static_cast<int>(plain.num_triangles()), 0.2f, 0.2f, Eigen::Vector3f::Zero()), Rgb(0, 255, 0));
  EXPECT_EQ(joined.ColorAt(0, 0.2f, 0.2f, Eigen::Vector3f::Zero()), Material().base);
}

}  // namespace
}  // namespace smnet::sim
