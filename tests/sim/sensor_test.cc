#include "sim/sensor.h"

#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "common/error.h"
#include "sim/reconstruction.h"
#include "sim/renderer.h"
#include "tests/sim/scene_fixtures.h"

namespace smnet::sim {
namespace {

// A wall 2 m in front of the camera (x = 2.1 face at 2.0), grey or dark.
Scene WallScene(const Rgb& albedo) {
  Scene scene;
  auto mesh = std::make_shared<TriangleMesh>();
  Material material;
  material.base = albedo;
  AddBox(mesh.get(), Eigen::Vector3f(0.2f, 40, 40), mesh->AddMaterial(material));
  scene.instances.push_back({mesh, Yaw3d(0.0, Eigen::Vector3d(2.1, 0, 0)), -1, false});
  return scene;
}

const PinholeCamera kCamera = PinholeCamera::FromFov(64, 48, 60.0);
const Rigid3d kPose = AgentCameraPose(0.0, 0.0, 0.0, -1.5, 1.5, 0.0);

TEST(Sensor, QuantisesDepthInStepsGrowingWithTheRangeSquared) {
  const EmbreeRenderer renderer(WallScene(Rgb(160, 160, 160)));
  SensorOptions sensor;
  sensor.enabled = true;
  sensor.sigma_at_1m = 0.002;
  sensor.quantization_at_1m = 0.003;  // 12 mm steps at 2 m
  const RgbdFrame frame = renderer.Render(kCamera, kPose, sensor, 1);
  int off_centre = 0;
  for (float d : frame.depth) {
    ASSERT_GT(d, 0.0f);
    const double steps = d / 0.012;
    EXPECT_NEAR(steps, std::round(steps), 1e-3);
    off_centre += std::abs(d - 2.0f) > 1e-4 ? 1 : 0;
  }
  EXPECT_GT(off_centre, 0);  // noise moves some pixels by a step
}

TEST(Sensor, RangeDarkAndRandomDropouts) {
  SensorOptions sensor;
  sensor.enabled = true;
  sensor.sigma_at_1m = 0.0;
  sensor.max_range = 1.5;
  const RgbdFrame far = EmbreeRenderer(WallScene(Rgb(160, 160, 160))).Render(kCamera, kPose, sensor, 1);
  for (float d : far.depth) EXPECT_EQ(d, 0.0f);
  sensor.max_range = 0.0;
  sensor.dark_luminance = 40;
  sensor.dark_dropout = 1.0;
  const RgbdFrame dark = EmbreeRenderer(WallScene(Rgb(20, 25, 20))).Render(kCamera, kPose, sensor, 1);
  for (size_t i = 0; i < dark.depth.size(); ++i) {
    EXPECT_EQ(dark.depth[i], 0.0f);
    EXPECT_EQ(dark.instance[i], 0);  // the RGB camera still sees it
  }
  const RgbdFrame bright = EmbreeRenderer(WallScene(Rgb(200, 200, 200))).Render(kCamera, kPose, sensor, 1);
  for (float d : bright.depth) EXPECT_FLOAT_EQ(d, 2.0f);
  sensor.random_dropout = 0.2;
  const RgbdFrame speckled = EmbreeRenderer(WallScene(Rgb(200, 200, 200))).Render(kCamera, kPose, sensor, 1);
  int dropped = 0;
  for (float d : speckled.depth) dropped += d == 0.0f ? 1 : 0;
  EXPECT_NEAR(static_cast<double>(dropped) / speckled.depth.size(), 0.2, 0.03);
}

TEST(Sensor, FlyingPixelsOnlyAtDepthEdges) {
  Scene scene = WallScene(Rgb(160, 160, 160));
  fixtures::AddBoxInstance(&scene, Eigen::Vector3d(1.0, 0.0, 0.0), Eigen::Vector3d(0.2, 0.4, 0.4));  // a box 1 m closer
  const EmbreeRenderer renderer(scene);
  const RgbdFrame ideal = renderer.Render(kCamera, kPose);
  SensorOptions sensor;
  sensor.enabled = true;
  sensor.sigma_at_1m = 0.0;
  sensor.flying_probability = 1.0;
  const RgbdFrame frame = renderer.Render(kCamera, kPose, sensor, 2);
  int flying = 0;
  for (int v = 1; v + 1 < kCamera.height; ++v) {
    for (int u = 1; u + 1 < kCamera.width; ++u) {
      const size_t i = static_cast<size_t>(v) * kCamera.width + u;
      bool edge = false;
      for (size_t j : {i - 1, i + 1, i - kCamera.width, i + kCamera.width}) edge |= std::abs(ideal.depth[j] - ideal.depth[i]) > 0.1f;
      if (!edge) {
        EXPECT_FLOAT_EQ(frame.depth[i], ideal.depth[i]);
      } else if (std::abs(frame.depth[i] - ideal.depth[i]) > 1e-4f) {
        ++flying;
        EXPECT_GT(frame.depth[i], 0.89f);
        EXPECT_LT(frame.depth[i], 2.0f);
      }
    }
  }
  EXPECT_GT(flying, 20);
}

TEST(Sensor, ExposureAndWhiteBalanceDriftSmoothlyOverFrames) {
  const EmbreeRenderer renderer(WallScene(Rgb(120, 120, 120)));
  const RgbdFrame ideal = renderer.Render(kCamera, kPose);
  SensorOptions sensor;
  sensor.enabled = true;
  sensor.sigma_at_1m = 0.0;
  sensor.exposure_stops = 0.4;
  sensor.white_balance = 0.08;
  sensor.color_period_frames = 20;
  sensor.seed = 3;
  const auto mean_red = [&](uint64_t index) {
    const RgbdFrame frame = renderer.Render(kCamera, kPose, sensor, index);
    EXPECT_EQ(frame.depth, ideal.depth);
    double sum = 0.0;
    for (const Rgb& c : frame.color) sum += c.x();
    return sum / frame.color.size();
  };
  double base = 0.0;
  for (const Rgb& c : ideal.color) base += c.x();
  base /= ideal.color.size();
  double lo = 1e9, hi = 0.0, largest_step = 0.0, previous = mean_red(0);
  for (uint64_t f = 1; f <= 200; ++f) {
    const double m = mean_red(f);
    lo = std::min(lo, m);
    hi = std::max(hi, m);
    largest_step = std::max(largest_step, std::abs(m - previous));
    previous = m;
  }
  EXPECT_LT(lo, 0.9 * base);
  EXPECT_GT(hi, 1.1 * base);
  EXPECT_LT(largest_step, 0.08 * base);  // smooth: no jump between neighbouring frames
  EXPECT_EQ(mean_red(17), mean_red(17));
}

TEST(Sensor, PoseErrorsWanderSmoothlyAndStayBounded) {
  std::vector<Rigid3d> path;
  for (int i = 0; i <= 2000; ++i) path.push_back(Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.25 * i, 0, 1.5)));
  PoseDriftOptions options;
  EXPECT_EQ(DriftPoses(path, options, 0)[400].translation, path[400].translation);
  options.translation_sigma = 0.05;
  options.yaw_sigma_degrees = 1.0;
  options.correlation_length = 10.0;
  double far_sq = 0.0, near_sq = 0.0, yaw_sq = 0.0;
  const int runs = 100;
  for (int s = 0; s < runs; ++s) {
    options.seed = static_cast<uint32_t>(s);
    const std::vector<Rigid3d> drifted = DriftPoses(path, options, 1);
    EXPECT_EQ(drifted[0].translation, path[0].translation);
    // 500 m walked, 50 correlation lengths: the error is at its bound, not sqrt(500) times the step noise.
    far_sq += (drifted[2000].translation - path[2000].translation).head<1>().squaredNorm();
    // Neighbouring frames (25 cm apart) nearly agree.
    near_sq += (drifted[1001].translation - drifted[1000].translation - Eigen::Vector3d(0.25, 0, 0)).squaredNorm();
    const Eigen::Vector3d heading = drifted[2000].rotation * Eigen::Vector3d::UnitX();
    yaw_sq += std::pow(std::atan2(heading.y(), heading.x()), 2);
  }
  EXPECT_NEAR(std::sqrt(far_sq / runs), 0.05, 0.012);
  EXPECT_NEAR(std::sqrt(yaw_sq / runs) * 180.0 / M_PI, 1.0, 0.25);
  EXPECT_LT(std::sqrt(near_sq / runs), 0.02);
  options.translation_sigma = -1.0;
  EXPECT_THROW(options.Check(), OptionsError);
}

TEST(Reconstruction, FusedVerticesLieOnTheSurfacesAtAboutTheVoxelSpacing) {
  const Environment room = fixtures::WalledRoom(4.0, 3.0, false);
  const EmbreeRenderer renderer(room.scene);
  const PinholeCamera camera = PinholeCamera::FromFov(160, 120, 90.0);
  FusionOptions options;
  options.every_nth_frame = 1;
  TsdfFusion fusion(camera, options);
  for (int k = 0; k < 12; ++k) {
    const Rigid3d pose = AgentCameraPose(2.0, 1.5, k * M_PI / 6.0, 0.0, 1.5, 22.5);
    fusion.Integrate(renderer.Render(camera, pose), pose, static_cast<size_t>(k));
  }
  const PointCloud vertices = fusion.ExtractVertices();
  ASSERT_GT(vertices.size(), 5000u);
  ASSERT_TRUE(vertices.HasColors());
  size_t near = 0;
  for (const Eigen::Vector3f& p : vertices.positions) {
    const float d = std::min({std::abs(p.z()), std::abs(p.x()), std::abs(p.x() - 4.0f), std::abs(p.y()), std::abs(p.y() - 3.0f)});
    near += d < 0.02f ? 1 : 0;
  }
  EXPECT_GT(static_cast<double>(near), 0.97 * static_cast<double>(vertices.size()));
  FusionOptions bad;
  bad.sdf_truncation = 0.001;
  EXPECT_THROW(TsdfFusion(camera, bad), OptionsError);
}

}  // namespace
}  // namespace smnet::sim
