#include "sim/renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <thread>

#include "common/error.h"

namespace smnet::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::shared_ptr<const TriangleMesh> BoxMesh(const Eigen::Vector3f& size, const Material& material = Material()) {
  auto mesh = std::make_shared<TriangleMesh>();
  AddBox(mesh.get(), size, mesh->AddMaterial(material));
  return mesh;
}

// A floor slab with its top at z = 0, a ceiling at z = 2.6, three boxes, a cone frustum and an ellipsoid.
Scene TinyScene() {
  Scene scene;
  auto floor = std::make_shared<TriangleMesh>();
  AddBox(floor.get(), Eigen::Vector3f(12, 12, 0.1f), floor->AddMaterial(Material()),
         Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, -0.05)));
  scene.instances.push_back({floor, Yaw3d(), -1, false});
  scene.instances.push_back(
      {BoxMesh(Eigen::Vector3f(12, 12, 0.1f)), Yaw3d(0.0, Eigen::Vector3d(0, 0, 2.65)), -1, true});
  scene.instances.push_back(
      {BoxMesh(Eigen::Vector3f(1.0f, 0.5f, 0.8f)), Yaw3d(0.3, Eigen::Vector3d(2, 1, 0.4)), 7, false});
  scene.instances.push_back(
      {BoxMesh(Eigen::Vector3f(0.4f, 0.4f, 0.4f)), Yaw3d(-1.1, Eigen::Vector3d(-1.5, 2, 0.2)), 8, false});
  scene.instances.push_back(
      {BoxMesh(Eigen::Vector3f(0.3f, 2.0f, 1.5f)), Yaw3d(2.0, Eigen::Vector3d(-2, -2, 0.75)), -1, false});
  auto cylinder = std::make_shared<TriangleMesh>();
  AddCylinder(cylinder.get(), 0.3f, 0.15f, 1.1f, 16, cylinder->AddMaterial(Material()));
  scene.instances.push_back({cylinder, Yaw3d(0.5, Eigen::Vector3d(1.5, -1.5, 0)), 9, false});
  auto ellipsoid = std::make_shared<TriangleMesh>();
  AddEllipsoid(ellipsoid.get(), Eigen::Vector3f(0.3f, 0.2f, 0.25f), 8, 16, ellipsoid->AddMaterial(Material()));
  scene.instances.push_back({ellipsoid, Yaw3d(0.0, Eigen::Vector3d(2, 1, 1.05)), 10, false});
  return scene;
}

// Moller-Trumbore: the distance along `dir` to triangle (a, b, c), or infinity when the ray misses it.
double RayTriangle(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, const Eigen::Vector3d& a,
                   const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d p = dir.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-15) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d s = origin - a;
  const double u = s.dot(p) / det;
  if (u < 0.0 || u > 1.0) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d q = s.cross(e1);
  const double v = dir.dot(q) / det;
  if (v < 0.0 || u + v > 1.0) return std::numeric_limits<double>::infinity();
  const double t = e2.dot(q) / det;
  return t > 0.0 ? t : std::numeric_limits<double>::infinity();
}

Eigen::Vector3d PixelRay(const PinholeCamera& camera, const Rigid3d& world_from_camera, int u, int v) {
  return world_from_camera.rotation * Eigen::Vector3d((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
}

TEST(EmbreeRenderer, DepthAndInstanceMatchBruteForceOnEveryPixel) {
  const Scene scene = TinyScene();
  const EmbreeRenderer renderer(scene);
  const PinholeCamera camera = PinholeCamera::FromFov(50, 38, 80.0);
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> position(-3.0, 3.0), angle(-kPi, kPi), tilt(-10.0, 60.0), height(0.3, 2.2);
  int hits = 0;
  for (int trial = 0; trial < 4; ++trial) {
    const Rigid3d pose = AgentCameraPose(position(rng), position(rng), angle(rng), 0.0, height(rng), tilt(rng));
    const RgbdFrame frame = renderer.Render(camera, pose);
    ASSERT_EQ(frame.depth.size(), 50u * 38u);
    for (int v = 0; v < camera.height; ++v) {
      for (int u = 0; u < camera.width; ++u) {
        const Eigen::Vector3d dir = PixelRay(camera, pose, u, v);
        double best = std::numeric_limits<double>::infinity();
        int best_instance = -1;
        for (size_t i = 0; i < scene.instances.size(); ++i) {
          const SceneInstance& instance = scene.instances[i];
          for (const Eigen::Vector3i& t : instance.mesh->triangles) {
            const double d = RayTriangle(pose.translation, dir,
                                         instance.world_from_mesh * instance.mesh->vertices[t[0]].cast<double>(),
                                         instance.world_from_mesh * instance.mesh->vertices[t[1]].cast<double>(),
                                         instance.world_from_mesh * instance.mesh->vertices[t[2]].cast<double>());
            if (d < best) {
              best = d;
              best_instance = static_cast<int>(i);
            }
          }
        }
        const size_t index = static_cast<size_t>(v) * camera.width + u;
        if (std::isinf(best)) {
          EXPECT_EQ(frame.depth[index], 0.0f) << u << "," << v;
          EXPECT_EQ(frame.instance[index], -1);
        } else {
          ++hits;
          EXPECT_NEAR(frame.depth[index], best, 1e-4) << "pose " << trial << " pixel " << u << "," << v;
          EXPECT_EQ(frame.instance[index], best_instance) << "pose " << trial << " pixel " << u << "," << v;
        }
      }
    }
  }
  EXPECT_GT(hits, 4 * 50 * 38 / 2);
}

TEST(EmbreeRenderer, PlaneFacingTheCameraHasDepthEqualToItsDistance) {
  // The camera looks along +x from the origin, level; a wall's face is at x = 3.
  Scene scene;
  const Material material{Rgb(200, 100, 50)};
  scene.instances.push_back(
      {BoxMesh(Eigen::Vector3f(0.2f, 40, 40), material), Yaw3d(0.0, Eigen::Vector3d(3.1, 0, 0)), -1, false});
  const EmbreeRenderer renderer(scene);
  const PinholeCamera camera = PinholeCamera::FromFov(64, 48, 90.0);
  const Rigid3d pose = AgentCameraPose(0.0, 0.0, 0.0, -1.5, 1.5, 0.0);
  const RgbdFrame frame = renderer.Render(camera, pose);
  for (size_t i = 0; i < frame.depth.size(); ++i) {
    ASSERT_NEAR(frame.depth[i], 3.0f, 1e-5) << i;
    ASSERT_EQ(frame.instance[i], 0);
  }
  // The headlight shading: full albedo on axis, darker off axis by the cosine of the ray angle.
  const Eigen::Vector3d corner_ray = PixelRay(camera, pose, 0, 0).normalized();
  const double shade = 0.35 + 0.65 * corner_ray.x();
  const Rgb center = frame.color[24 * 64 + 32];
  EXPECT_NEAR(center[0], 200, 1);
  EXPECT_NEAR(center[1], 100, 1);
  EXPECT_NEAR(frame.color[0][0], 200 * shade, 1.0);
  EXPECT_NEAR(frame.color[0][2], 50 * shade, 1.0);
}

TEST(EmbreeRenderer, ColourIsTheMaterialPatternInTheMeshFrame) {
  Material checker{Rgb(250, 250, 250), Rgb(0, 0, 0), Pattern::kChecker, 0.3f};
  Scene scene;
  const Yaw3d world_from_mesh(0.7, Eigen::Vector3d(1.0, 2.0, -0.05));
  scene.instances.push_back({BoxMesh(Eigen::Vector3f(20, 20, 0.1f), checker), world_from_mesh, -1, false});
  const EmbreeRenderer renderer(scene);
  const PinholeCamera camera = PinholeCamera::FromFov(80, 60, 90.0);
  const Rigid3d pose = AgentCameraPose(0.3, -0.2, 1.0, 0.0, 1.5, 60.0);
  const RgbdFrame frame = renderer.Render(camera, pose);
  const Yaw3d mesh_from_world = world_from_mesh.Inverse();
  int checked = 0, mismatched = 0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const size_t index = static_cast<size_t>(v) * camera.width + u;
      ASSERT_GT(frame.depth[index], 0.0f);
      const Eigen::Vector3d ray = PixelRay(camera, pose, u, v);
      const Eigen::Vector3d world = pose.translation + frame.depth[index] * ray;
      const Rgb albedo = checker.ColorAt((mesh_from_world * world).cast<float>());
      const double shade = 0.35 + 0.65 * std::abs(ray.normalized().z());
      ++checked;
      mismatched += std::abs(frame.color[index][0] - albedo[0] * shade) > 1.0;
    }
  }
  // Only pixels within float error of a cell border may disagree.
  EXPECT_LT(mismatched, checked / 100);
}

TEST(UnprojectFrame, FloorPointsLieOnTheFloorInsideTheFrustum) {
  Scene scene;
  const double floor_z = 0.3;
  scene.instances.push_back(
      {BoxMesh(Eigen::Vector3f(30, 30, 0.2f)), Yaw3d(0.4, Eigen::Vector3d(0, 0, floor_z - 0.1)), -1, false});
  const EmbreeRenderer renderer(scene);
  const PinholeCamera camera = PinholeCamera::FromFov(64, 48, 90.0);
  const Rigid3d pose = AgentCameraPose(1.0, -2.0, 2.5, floor_z, 1.5, 40.0);
  const RgbdFrame frame = renderer.Render(camera, pose);
  size_t valid = 0;
  for (float d : frame.depth) valid += d > 0.0f;
  ASSERT_GT(valid, frame.depth.size() / 2);
  std::vector<int32_t> instances;
  const PointCloud cloud = UnprojectFrame(frame, camera, pose, 0.5, &instances);
  ASSERT_EQ(cloud.size(), valid);
  ASSERT_EQ(cloud.colors.size(), valid);
  ASSERT_EQ(instances.size(), valid);
  const Rigid3d camera_from_world = pose.Inverse();
  for (size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_NEAR(cloud.positions[i].z(), floor_z, 1e-4);
    EXPECT_EQ(instances[i], 0);
    const Eigen::Vector3d p = camera_from_world * cloud.positions[i].cast<double>();
    ASSERT_GT(p.z(), 0.0);
    const double u = camera.fx * p.x() / p.z() + camera.cx, v = camera.fy * p.y() / p.z() + camera.cy;
    EXPECT_GT(u, -0.5);
    EXPECT_LT(u, camera.width - 0.5);
    EXPECT_GT(v, -0.5);
    EXPECT_LT(v, camera.height - 0.5);
  }
}

TEST(UnprojectFrame, MaxHeightAboveCameraDropsExactlyTheHigherPoints) {
  const Scene scene = TinyScene();
  const EmbreeRenderer renderer(scene);
  const PinholeCamera camera = PinholeCamera::FromFov(64, 48, 100.0);
  const Rigid3d pose = AgentCameraPose(0.0, 0.0, 0.8, 0.0, 1.5, 0.0);
  const RgbdFrame frame = renderer.Render(camera, pose);
  const PointCloud all = UnprojectFrame(frame, camera, pose, std::numeric_limits<double>::infinity());
  const PointCloud kept = UnprojectFrame(frame, camera, pose, 0.5);
  const float limit = static_cast<float>(pose.translation.z() + 0.5);
  size_t expected = 0;
  for (const Eigen::Vector3f& p : all.positions) expected += p.z() <= limit;
  EXPECT_EQ(kept.size(), expected);
  EXPECT_GT(all.size() - kept.size(), 100u);  // The ceiling is in view.
  EXPECT_GT(kept.size(), 100u);
  size_t j = 0;
  for (const Eigen::Vector3f& p : all.positions) {
    if (p.z() <= limit) {
      ASSERT_LT(j, kept.size());
      EXPECT_EQ(kept.positions[j++], p);
    }
  }
  EXPECT_THROW(UnprojectFrame(frame, PinholeCamera::FromFov(32, 48, 90.0), pose), InputError);
}

TEST(AgentCameraPose, OpticalAxisPointsAlongHeadingAndDownByTilt) {
  for (double heading : {0.0, 0.9, -2.5, 3.1}) {
    for (double tilt : {0.0, 22.5, 45.0, 90.0}) {
      const Rigid3d pose = AgentCameraPose(1.5, -0.5, heading, 0.2, 1.3, tilt);
      const Eigen::Matrix3d r = pose.rotation.toRotationMatrix();
      const double t = tilt * kPi / 180.0;
      const Eigen::Vector3d forward(std::cos(heading) * std::cos(t), std::sin(heading) * std::cos(t), -std::sin(t));
      EXPECT_TRUE(r.col(2).isApprox(forward, 1e-9)) << heading << " " << tilt;
      // Image x is horizontal and to the right of the heading, image y points down.
      EXPECT_NEAR(r.col(0).z(), 0.0, 1e-12);
      EXPECT_NEAR(r.col(0).dot(Eigen::Vector3d(-std::sin(heading), std::cos(heading), 0)), -1.0, 1e-9);
      EXPECT_LT(r.col(1).z(), 0.0);
      EXPECT_NEAR(r.determinant(), 1.0, 1e-9);
      EXPECT_TRUE(pose.translation.isApprox(Eigen::Vector3d(1.5, -0.5, 1.5)));
    }
  }
}

TEST(EmbreeRenderer, DepthNoiseIsDeterministicPerSeedAndFrameWithQuadraticSigma) {
  Scene scene;
  scene.instances.push_back(
      {BoxMesh(Eigen::Vector3f(0.2f, 40, 40)), Yaw3d(0.0, Eigen::Vector3d(2.1, 0, 0)), -1, false});
  const EmbreeRenderer renderer(scene);
  const PinholeCamera camera = PinholeCamera::FromFov(64, 48, 60.0);
  const Rigid3d pose = AgentCameraPose(0.0, 0.0, 0.0, -1.5, 1.5, 0.0);
  SensorOptions noise;
  noise.enabled = true;
  noise.sigma_at_1m = 0.01;
  noise.seed = 5;
  const RgbdFrame a = renderer.Render(camera, pose, noise, 3);
  const RgbdFrame b = renderer.Render(camera, pose, noise, 3);
  EXPECT_EQ(a.depth, b.depth);
  EXPECT_NE(renderer.Render(camera, pose, noise, 4).depth, a.depth);
  SensorOptions other = noise;
  other.seed = 6;
  EXPECT_NE(renderer.Render(camera, pose, other, 3).depth, a.depth);
  EXPECT_EQ(renderer.Render(camera, pose).depth, std::vector<float>(a.depth.size(), 2.0f));
  // Deviation statistics: mean ~0, standard deviation sigma_at_1m * z^2 = 0.04 m at z = 2 m.
  double sum = 0.0, sum_sq = 0.0;
  for (float d : a.depth) {
    ASSERT_GT(d, 0.0f);
    sum += d - 2.0;
    sum_sq += (d - 2.0) * (d - 2.0);
  }
  const double n = static_cast<double>(a.depth.size());
  EXPECT_NEAR(sum / n, 0.0, 0.004);
  EXPECT_NEAR(std::sqrt(sum_sq / n), 0.04, 0.003);
  // Colour and instance do not depend on the noise.
  EXPECT_EQ(a.color, renderer.Render(camera, pose).color);
}

TEST(EmbreeRenderer, DepthDropsOutExactlyWhereTheFloorIsSeenBeyondTheGrazingAngle) {
  Scene scene;
  scene.instances.push_back(
      {BoxMesh(Eigen::Vector3f(400, 400, 0.2f)), Yaw3d(0.0, Eigen::Vector3d(0, 0, -0.1)), -1, false});
  const EmbreeRenderer renderer(scene);
  const PinholeCamera camera = PinholeCamera::FromFov(64, 48, 90.0);
  const Rigid3d pose = AgentCameraPose(0.0, 0.0, 0.3, 0.0, 1.5, 10.0);
  SensorOptions noise;
  noise.enabled = true;
  noise.sigma_at_1m = 0.0;
  noise.dropout_grazing_degrees = 75.0;
  const RgbdFrame clean = renderer.Render(camera, pose);
  const RgbdFrame noisy = renderer.Render(camera, pose, noise);
  int dropped = 0, kept = 0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const size_t index = static_cast<size_t>(v) * camera.width + u;
      if (clean.depth[index] == 0.0f) continue;
      const double angle = std::acos(std::abs(PixelRay(camera, pose, u, v).normalized().z())) * 180.0 / kPi;
      if (std::abs(angle - 75.0) < 0.05) continue;
      if (angle > 75.0) {
        EXPECT_EQ(noisy.depth[index], 0.0f) << u << "," << v;
        EXPECT_EQ(noisy.instance[index], 0);
        ++dropped;
      } else {
        EXPECT_FLOAT_EQ(noisy.depth[index], clean.depth[index]);
        ++kept;
      }
    }
  }
  EXPECT_GT(dropped, 100);
  EXPECT_GT(kept, 100);
}

TEST(EmbreeRenderer, ConcurrentRendersGiveIdenticalFrames) {
  const EmbreeRenderer renderer(TinyScene());
  const PinholeCamera camera = PinholeCamera::FromFov(96, 72, 90.0);
  const Rigid3d pose_a = AgentCameraPose(0.5, 0.5, 0.2, 0.0, 1.5, 22.5);
  const Rigid3d pose_b = AgentCameraPose(-1.0, 0.0, -2.0, 0.0, 1.2, 30.0);
  SensorOptions noise;
  noise.enabled = true;
  const RgbdFrame ref_a = renderer.Render(camera, pose_a, noise, 1);
  const RgbdFrame ref_b = renderer.Render(camera, pose_b, noise, 2);
  std::vector<RgbdFrame> a(20), b(20);
  std::thread ta([&] {
    for (auto& f : a) f = renderer.Render(camera, pose_a, noise, 1);
  });
  std::thread tb([&] {
    for (auto& f : b) f = renderer.Render(camera, pose_b, noise, 2);
  });
  ta.join();
  tb.join();
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].depth, ref_a.depth);
    EXPECT_EQ(a[i].color, ref_a.color);
    EXPECT_EQ(a[i].instance, ref_a.instance);
    EXPECT_EQ(b[i].depth, ref_b.depth);
    EXPECT_EQ(b[i].color, ref_b.color);
    EXPECT_EQ(b[i].instance, ref_b.instance);
  }
}

TEST(EmbreeRenderer, CeilingsAreLeftOutWhenAsked) {
  const Scene scene = TinyScene();
  const PinholeCamera camera = PinholeCamera::FromFov(16, 12, 60.0);
  const Rigid3d up = AgentCameraPose(0.0, 0.0, 0.0, 0.0, 1.5, -90.0);
  const RgbdFrame with = EmbreeRenderer(scene, true).Render(camera, up);
  const RgbdFrame without = EmbreeRenderer(scene, false).Render(camera, up);
  for (size_t i = 0; i < with.depth.size(); ++i) {
    EXPECT_NEAR(with.depth[i], 1.1f, 1e-5);
    EXPECT_EQ(with.instance[i], 1);
    EXPECT_EQ(without.depth[i], 0.0f);
    EXPECT_EQ(without.instance[i], -1);
  }
}

TEST(EmbreeRenderer, CastRayGivesDistanceInstanceAndOutwardNormal) {
  const EmbreeRenderer renderer(TinyScene());
  double t = 0.0;
  int32_t instance = -2;
  Eigen::Vector3d normal;
  // Straight down from 1 m above the floor, direction of length 2: t is in direction units.
  ASSERT_TRUE(renderer.CastRay(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, -2), 10.0, &t, &instance, &normal));
  EXPECT_NEAR(t, 0.5, 1e-6);
  EXPECT_EQ(instance, 0);
  EXPECT_TRUE(normal.isApprox(Eigen::Vector3d::UnitZ(), 1e-6));
  // Up into the ceiling's underside, whose outward normal points down.
  ASSERT_TRUE(renderer.CastRay(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, 1), 10.0, &t, &instance, &normal));
  EXPECT_NEAR(t, 1.6, 1e-5);
  EXPECT_EQ(instance, 1);
  EXPECT_TRUE(normal.isApprox(-Eigen::Vector3d::UnitZ(), 1e-6));
  // The top of the 0.4 m box at (-1.5, 2); max_t short of it misses.
  ASSERT_TRUE(renderer.CastRay(Eigen::Vector3d(-1.5, 2, 2), Eigen::Vector3d(0, 0, -1), 10.0, &t, nullptr, nullptr));
  EXPECT_NEAR(t, 1.6, 1e-5);
  EXPECT_FALSE(renderer.CastRay(Eigen::Vector3d(-1.5, 2, 2), Eigen::Vector3d(0, 0, -1), 1.5, &t, nullptr, nullptr));
  EXPECT_FALSE(renderer.CastRay(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, 1), 1.5, nullptr, nullptr, nullptr));
  // Above the ceiling, looking up, nothing is hit.
  EXPECT_FALSE(renderer.CastRay(Eigen::Vector3d(0, 0, 5), Eigen::Vector3d(0, 0, 1), 100.0, nullptr, nullptr, nullptr));
}

TEST(PinholeCamera, FromFovGivesTheFieldOfViewAndCheckNamesBadFields) {
  const PinholeCamera camera = PinholeCamera::FromFov(320, 240, 90.0);
  EXPECT_NEAR(camera.fx, 160.0, 1e-9);
  EXPECT_NEAR(camera.fy, 160.0, 1e-9);
  EXPECT_NEAR(camera.cx, 159.5, 1e-12);
  EXPECT_NEAR(camera.cy, 119.5, 1e-12);
  const PinholeCamera narrow = PinholeCamera::FromFov(100, 50, 60.0);
  // The left edge of pixel 0 and the right edge of the last pixel span the field of view.
  EXPECT_NEAR(2.0 * std::atan((narrow.cx + 0.5) / narrow.fx) * 180.0 / kPi, 60.0, 1e-9);
  camera.Check();
  PinholeCamera bad = camera;
  EXPECT_TRUE(bad == camera);
  bad.cy += 1e-9;  // equality is to the last bit: a tour's views share one camera exactly
  EXPECT_TRUE(bad != camera);
  bad.width = 0;
  EXPECT_THROW(bad.Check(), OptionsError);
  bad = camera;
  bad.height = 17000;
  EXPECT_THROW(bad.Check(), OptionsError);
  // InImage: in front of the camera and within the pixels' outer edges.
  EXPECT_TRUE(camera.InImage(Eigen::Vector3d(0.0, 0.0, 1.0)));
  EXPECT_FALSE(camera.InImage(Eigen::Vector3d(0.0, 0.0, -1.0)));
  EXPECT_TRUE(camera.InImage(Eigen::Vector3d(0.99, 0.0, 1.0)));    // u = 317.9
  EXPECT_FALSE(camera.InImage(Eigen::Vector3d(1.001, 0.0, 1.0)));  // u = 319.66, past 319.5
  EXPECT_TRUE(camera.InImage(Eigen::Vector3d(0.0, -0.74, 1.0)));   // v = 1.1, in the top row
  EXPECT_FALSE(camera.InImage(Eigen::Vector3d(0.0, -0.76, 1.0)));  // v = -2.1
  bad = camera;
  bad.fy = -1.0;
  try {
    bad.Check();
    FAIL();
  } catch (const OptionsError& e) {
    EXPECT_NE(std::string(e.what()).find("fy"), std::string::npos);
  }
  EXPECT_THROW(PinholeCamera::FromFov(320, 240, 180.0), OptionsError);
  SensorOptions noise;
  noise.Check();
  noise.dropout_grazing_degrees = 95.0;
  EXPECT_THROW(noise.Check(), OptionsError);
  noise = SensorOptions();
  noise.sigma_at_1m = -0.1;
  EXPECT_THROW(noise.Check(), OptionsError);
}

}  // namespace
}  // namespace smnet::sim
