#include "server/detect/training_crops.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/options.h"

namespace smnet::detect {
namespace {

constexpr double kFloorZ = 0.25;
// The colour of the scene box with each label.
const Rgb kBoxColors[] = {Rgb(255, 0, 0), Rgb(0, 255, 0), Rgb(0, 0, 255), Rgb(255, 255, 0)};

struct Scene {
  PointCloud cloud;
  std::vector<LabeledBox> boxes;
};

// Adds `count` points uniformly on the surface of `box` (its six faces, area-weighted), coloured `color`.
void AddBoxSurface(const Box3& box, const Rgb& color, int count, std::mt19937_64* rng, PointCloud* cloud) {
  std::uniform_real_distribution<double> unit(-0.5, 0.5);
  const Eigen::Vector3d s = box.size;
  const double areas[3] = {s.y() * s.z(), s.x() * s.z(), s.x() * s.y()};
  std::discrete_distribution<int> axis_pick({areas[0], areas[1], areas[2]});
  const double c = std::cos(box.yaw), sn = std::sin(box.yaw);
  for (int i = 0; i < count; ++i) {
    Eigen::Vector3d local(unit(*rng) * s.x(), unit(*rng) * s.y(), unit(*rng) * s.z());
    const int axis = axis_pick(*rng);
    local[axis] = (unit(*rng) < 0.0 ? -0.5 : 0.5) * s[axis];
    const Eigen::Vector3d p(box.center.x() + c * local.x() - sn * local.y(),
                            box.center.y() + sn * local.x() + c * local.y(), box.center.z() + local.z());
    cloud->Add(p.cast<float>(), color);
  }
}

// A 10 x 10 m floor at kFloorZ (grey points every 5 cm) and four rotated coloured boxes standing on it.
Scene MakeScene(uint64_t seed) {
  std::mt19937_64 rng(seed);
  Scene scene;
  for (int i = 0; i < 200; ++i) {
    for (int j = 0; j < 200; ++j) {
      scene.cloud.Add(Eigen::Vector3f(-5.0f + 0.05f * i, -5.0f + 0.05f * j, static_cast<float>(kFloorZ)),
                      Rgb(128, 128, 128));
    }
  }
  const struct {
    double x, y, sx, sy, sz, yaw;
  } specs[] = {{0.5, 0.3, 1.2, 0.6, 0.8, 0.4},
               {-1.0, 1.2, 0.5, 0.5, 1.5, -1.1},
               {1.6, -1.2, 0.8, 1.6, 0.5, 2.5},
               {-3.0, -3.0, 1.0, 1.0, 1.0, 0.0}};
  int label = 0;
  for (const auto& spec : specs) {
    Box3 box;
    box.center = Eigen::Vector3d(spec.x, spec.y, kFloorZ + 0.5 * spec.sz);
    box.size = Eigen::Vector3d(spec.sx, spec.sy, spec.sz);
    box.yaw = spec.yaw;
    AddBoxSurface(box, kBoxColors[label], 3000, &rng, &scene.cloud);
    scene.boxes.push_back({box, label});
    ++label;
  }
  return scene;
}

const float* Row(const TrainingCrop& crop, size_t r) { return crop.points.data() + r * kCropColumns; }

// Scene indices of the points inside the crop `transform` describes, by brute force.
std::set<size_t> PointsInside(const PointCloud& cloud, const CropTransform& transform, const CropOptions& options) {
  std::set<size_t> inside;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d q = transform.Apply(cloud.positions[i].cast<double>());
    if (std::abs(q.x()) <= 0.5 * options.size.x() && std::abs(q.y()) <= 0.5 * options.size.y() && q.z() >= 0.0 &&
        q.z() <= options.size.z()) {
      inside.insert(i);
    }
  }
  return inside;
}

TEST(TrainingCrops, ExactPointCountWithAndWithoutReplacement) {
  const Scene scene = MakeScene(1);
  std::mt19937_64 rng(7);
  CropOptions options;
  options.num_points = 2000;
  const TrainingCrop few = MakeObjectCentredCrop(scene.cloud, kFloorZ, scene.boxes, 0, options, &rng);
  ASSERT_EQ(few.size(), 2000u);
  EXPECT_EQ(few.points.size(), 2000u * kCropColumns);
  EXPECT_EQ(few.point_instance.size(), 2000u);
  EXPECT_EQ(std::set<size_t>(few.point_sources.begin(), few.point_sources.end()).size(), 2000u);
  EXPECT_FALSE(std::is_sorted(few.point_sources.begin(), few.point_sources.end()));

  options.num_points = 100000;
  const TrainingCrop many = MakeObjectCentredCrop(scene.cloud, kFloorZ, scene.boxes, 0, options, &rng);
  ASSERT_EQ(many.size(), 100000u);
  EXPECT_EQ(many.points.size(), 100000u * kCropColumns);
  // With replacement every point of the crop appears at least once and no other point does.
  const std::set<size_t> distinct(many.point_sources.begin(), many.point_sources.end());
  EXPECT_EQ(distinct, PointsInside(scene.cloud, many.transform, options));
  // Ball query prefers low rows, so the rows that hold each point once must be shuffled too.
  EXPECT_FALSE(std::is_sorted(many.point_sources.begin(), many.point_sources.begin() + distinct.size()));
}

TEST(TrainingCrops, PointsLieInsideCropBoundsAndMatchTheirSources) {
  const Scene scene = MakeScene(2);
  std::mt19937_64 rng(11);
  CropOptions options;
  options.num_points = 3000;
  for (int trial = 0; trial < 12; ++trial) {
    const size_t anchor = trial % 3;
    const TrainingCrop crop = MakeObjectCentredCrop(scene.cloud, kFloorZ, scene.boxes, anchor, options, &rng);
    EXPECT_LE((crop.transform.center - scene.boxes[anchor].box.center.head<2>()).cwiseAbs().maxCoeff(),
              options.center_jitter);
    for (size_t r = 0; r < crop.size(); ++r) {
      const float* row = Row(crop, r);
      ASSERT_LE(std::abs(row[0]), 0.5 * options.size.x());
      ASSERT_LE(std::abs(row[1]), 0.5 * options.size.y());
      ASSERT_GE(row[2], 0.0f);
      ASSERT_LE(row[2], options.size.z());
      ASSERT_EQ(row[6], row[2]);
      const Eigen::Vector3d expected =
          crop.transform.Apply(scene.cloud.positions[crop.point_sources[r]].cast<double>());
      ASSERT_NEAR(row[0], expected.x(), 1e-5);
      ASSERT_NEAR(row[1], expected.y(), 1e-5);
      ASSERT_NEAR(row[2], expected.z(), 1e-5);
    }
  }
}

TEST(TrainingCrops, AugmentationKeepsPointsInsideTheirBoxes) {
  const Scene scene = MakeScene(3);
  std::mt19937_64 rng(13);
  CropOptions options;
  options.num_points = 6000;
  int mirrored = 0, checked = 0;
  for (int trial = 0; trial < 16; ++trial) {
    const TrainingCrop crop = MakeObjectCentredCrop(scene.cloud, kFloorZ, scene.boxes, trial % 3, options, &rng);
    mirrored += crop.transform.mirror_x != crop.transform.mirror_y;
    ASSERT_EQ(crop.boxes.size(), crop.box_sources.size());
    for (size_t b = 0; b < crop.boxes.size(); ++b) {
      const LabeledBox& scene_box = scene.boxes[crop.box_sources[b]];
      EXPECT_EQ(crop.boxes[b].label, scene_box.label);
      for (size_t r = 0; r < crop.size(); ++r) {
        const Eigen::Vector3d source = scene.cloud.positions[crop.point_sources[r]].cast<double>();
        const float* row = Row(crop, r);
        const Eigen::Vector3d q(row[0], row[1], row[2]);
        if (scene_box.box.Contains(source, 1e-4)) {
          ++checked;
          ASSERT_TRUE(crop.boxes[b].box.Contains(q, 2e-4)) << "trial " << trial << " box " << b << " row " << r;
          ASSERT_NE(crop.point_instance[r], -1);
        } else if (!scene_box.box.Contains(source, 0.02)) {
          ASSERT_FALSE(crop.boxes[b].box.Contains(q, 0.01)) << "trial " << trial << " box " << b << " row " << r;
        }
      }
    }
  }
  EXPECT_GT(mirrored, 0);
  EXPECT_GT(checked, 1000);
}

// True when every point of `a` is within `tolerance` of some point of `b` and the other way round.
bool SameCornerSet(const std::array<Eigen::Vector3d, 8>& a, const std::array<Eigen::Vector3d, 8>& b,
                   double tolerance) {
  auto covered = [tolerance](const std::array<Eigen::Vector3d, 8>& from, const std::array<Eigen::Vector3d, 8>& to) {
    for (const auto& p : from) {
      bool found = false;
      for (const auto& q : to) found = found || (p - q).norm() < tolerance;
      if (!found) return false;
    }
    return true;
  };
  return covered(a, b) && covered(b, a);
}

TEST(TrainingCrops, FlipsAndRotationsMapYawAsDocumented) {
  Box3 box;
  box.center = Eigen::Vector3d(0.7, -0.4, 1.1);
  box.size = Eigen::Vector3d(1.4, 0.5, 0.9);
  for (double yaw : {0.3, -1.2, 2.9}) {
    box.yaw = yaw;
    for (int mirrors = 0; mirrors < 4; ++mirrors) {
      for (double rotation : {0.0, 0.8, -2.6}) {
        CropTransform transform;
        transform.center = Eigen::Vector2d(0.2, 0.1);
        transform.floor_z = 0.3;
        transform.mirror_x = mirrors & 1;
        transform.mirror_y = mirrors & 2;
        transform.rotation = rotation;
        const Box3 mapped = transform.Apply(box);
        double expected_yaw = yaw;
        if (transform.mirror_x) expected_yaw = M_PI - expected_yaw;
        if (transform.mirror_y) expected_yaw = -expected_yaw;
        EXPECT_NEAR(std::remainder(mapped.yaw - (expected_yaw + rotation), 2.0 * M_PI), 0.0, 1e-12);
        EXPECT_GE(mapped.yaw, -M_PI);
        EXPECT_LT(mapped.yaw, M_PI);
        std::array<Eigen::Vector3d, 8> corners = box.Corners();
        for (auto& corner : corners) corner = transform.Apply(corner);
        EXPECT_TRUE(SameCornerSet(corners, mapped.Corners(), 1e-9))
            << "yaw " << yaw << " mirrors " << mirrors << " rotation " << rotation;
        // A wrong yaw convention would still give the right centre; the corners catch it.
        Box3 wrong = mapped;
        wrong.yaw = WrapAngle(yaw + rotation);
        if (mirrors == 1 || mirrors == 2) {
          EXPECT_FALSE(SameCornerSet(corners, wrong.Corners(), 1e-6));
        }
      }
    }
  }
}

TEST(TrainingCrops, SameSeedGivesTheSameCrop) {
  const Scene scene = MakeScene(4);
  CropOptions options;
  options.num_points = 4000;
  std::mt19937_64 a(99), b(99), c(100);
  const TrainingCrop first = MakeObjectCentredCrop(scene.cloud, kFloorZ, scene.boxes, 1, options, &a);
  const TrainingCrop second = MakeObjectCentredCrop(scene.cloud, kFloorZ, scene.boxes, 1, options, &b);
  const TrainingCrop other = MakeObjectCentredCrop(scene.cloud, kFloorZ, scene.boxes, 1, options, &c);
  EXPECT_EQ(first.points, second.points);
  EXPECT_EQ(first.point_sources, second.point_sources);
  EXPECT_EQ(first.point_instance, second.point_instance);
  ASSERT_EQ(first.boxes.size(), second.boxes.size());
  for (size_t i = 0; i < first.boxes.size(); ++i) {
    EXPECT_EQ(first.boxes[i].box.center, second.boxes[i].box.center);
    EXPECT_EQ(first.boxes[i].box.yaw, second.boxes[i].box.yaw);
  }
  EXPECT_NE(first.points, other.points);
}

TEST(TrainingCrops, KeepsBoxesByVisibleFraction) {
  const Scene scene = MakeScene(5);
  auto unit_box = [](double x, double y, double z_min, int label) {
    LabeledBox labeled;
    labeled.box.center = Eigen::Vector3d(x, y, kFloorZ + z_min + 0.5);
    labeled.box.size = Eigen::Vector3d(1.0, 1.0, 1.0);
    labeled.label = label;
    return labeled;
  };
  // A 4 x 4 x 3 m window at the origin spans x, y in [-2, 2] and z_min in [0, 3] above the floor.
  const std::vector<LabeledBox> boxes = {unit_box(0.0, 0.0, 0.0, 10),   // fully inside
                                         unit_box(2.3, 0.0, 0.0, 11),   // 20% inside
                                         unit_box(1.8, 0.0, 0.0, 12),   // 70% inside
                                         unit_box(0.0, 0.0, 2.7, 13),   // 30% inside (too high)
                                         unit_box(-2.4, 1.9, 0.0, 14),  // 10% x 60%: 6% inside
                                         unit_box(4.0, 4.0, 0.0, 15)};  // outside
  CropOptions options;
  options.num_points = 500;
  options.flip = false;
  options.rotate = false;
  std::mt19937_64 rng(3);
  auto labels = [&](const TrainingCrop& crop) {
    std::vector<int> out;
    for (const auto& b : crop.boxes) out.push_back(b.label);
    return out;
  };
  const TrainingCrop half = MakeWindowCrop(scene.cloud, kFloorZ, boxes, Eigen::Vector2d::Zero(), options, &rng);
  EXPECT_EQ(labels(half), (std::vector<int>{10, 12}));
  EXPECT_EQ(half.box_sources, (std::vector<size_t>{0, 2}));
  options.min_visible_fraction = 0.15;
  const TrainingCrop low = MakeWindowCrop(scene.cloud, kFloorZ, boxes, Eigen::Vector2d::Zero(), options, &rng);
  EXPECT_EQ(labels(low), (std::vector<int>{10, 11, 12, 13}));
  options.min_visible_fraction = 0.0;
  const TrainingCrop any = MakeWindowCrop(scene.cloud, kFloorZ, boxes, Eigen::Vector2d::Zero(), options, &rng);
  EXPECT_EQ(labels(any), (std::vector<int>{10, 11, 12, 13, 14}));
  options.min_visible_fraction = 1.0;
  const TrainingCrop full = MakeWindowCrop(scene.cloud, kFloorZ, boxes, Eigen::Vector2d::Zero(), options, &rng);
  EXPECT_EQ(labels(full), (std::vector<int>{10}));
  // The box's centre stays in the window frame: the window is at the origin, the floor at height 0.
  EXPECT_NEAR(full.boxes[0].box.center.z(), 0.5, 1e-12);
}

TEST(TrainingCrops, EmptyCropThrows) {
  Scene scene = MakeScene(6);
  LabeledBox far;
  far.box.center = Eigen::Vector3d(40.0, 40.0, kFloorZ + 0.5);
  scene.boxes.push_back(far);
  CropOptions options;
  options.num_points = 100;
  std::mt19937_64 rng(1);
  try {
    MakeObjectCentredCrop(scene.cloud, kFloorZ, scene.boxes, 4, options, &rng);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "crop around box 4 holds no points");
  }
  EXPECT_THROW(MakeWindowCrop(scene.cloud, kFloorZ, scene.boxes, Eigen::Vector2d(-30.0, 0.0), options, &rng),
               InputError);
  // Points below the floor or above the crop do not count either.
  EXPECT_THROW(MakeWindowCrop(scene.cloud, kFloorZ + 5.0, scene.boxes, Eigen::Vector2d::Zero(), options, &rng),
               InputError);
  EXPECT_THROW(MakeObjectCentredCrop(scene.cloud, kFloorZ, scene.boxes, 5, options, &rng), InputError);
}

TEST(TrainingCrops, ColoursAreMappedToTheUnitRange) {
  PointCloud cloud;
  cloud.Add(Eigen::Vector3f(0.1f, 0.2f, 1.0f), Rgb(255, 0, 51));
  LabeledBox box;
  box.box.center = Eigen::Vector3d(0.0, 0.0, 0.5);
  CropOptions options;
  options.num_points = 5;
  std::mt19937_64 rng(2);
  const TrainingCrop crop = MakeObjectCentredCrop(cloud, 0.0, {box}, 0, options, &rng);
  ASSERT_EQ(crop.size(), 5u);
  for (size_t r = 0; r < crop.size(); ++r) {
    EXPECT_FLOAT_EQ(Row(crop, r)[3], 1.0f);
    EXPECT_FLOAT_EQ(Row(crop, r)[4], 0.0f);
    EXPECT_FLOAT_EQ(Row(crop, r)[5], 0.2f);
    EXPECT_FLOAT_EQ(Row(crop, r)[6], 1.0f);
  }
  PointCloud grey;
  grey.positions = cloud.positions;
  const TrainingCrop plain = MakeObjectCentredCrop(grey, 0.0, {box}, 0, options, &rng);
  for (size_t r = 0; r < plain.size(); ++r) EXPECT_EQ(Row(plain, r)[3] + Row(plain, r)[4] + Row(plain, r)[5], 0.0f);

  const Scene scene = MakeScene(8);
  const TrainingCrop coloured = MakeObjectCentredCrop(scene.cloud, kFloorZ, scene.boxes, 0, options, &rng);
  for (size_t r = 0; r < coloured.size(); ++r) {
    for (int c = 3; c < 6; ++c) {
      EXPECT_GE(Row(coloured, r)[c], 0.0f);
      EXPECT_LE(Row(coloured, r)[c], 1.0f);
    }
  }
}

TEST(TrainingCrops, PointInstancesNameTheSmallestContainingBox) {
  const Scene scene = MakeScene(9);
  CropOptions options;
  options.num_points = 5000;
  std::mt19937_64 rng(21);
  const TrainingCrop crop = MakeObjectCentredCrop(scene.cloud, kFloorZ, scene.boxes, 0, options, &rng);
  int on_objects = 0;
  for (size_t r = 0; r < crop.size(); ++r) {
    const float* row = Row(crop, r);
    const Eigen::Vector3d q(row[0], row[1], row[2]);
    const int32_t k = crop.point_instance[r];
    if (k >= 0) {
      ++on_objects;
      EXPECT_TRUE(crop.boxes[k].box.Contains(q, options.instance_margin + 1e-4));
      // A coloured point lies on the surface of the box of its colour (floor points may sit under a box).
      const Rgb& color = scene.cloud.colors[crop.point_sources[r]];
      if (color != Rgb(128, 128, 128)) {
        EXPECT_EQ(color, kBoxColors[crop.boxes[k].label]);
      }
    } else {
      for (const auto& b : crop.boxes) EXPECT_FALSE(b.box.Contains(q, options.instance_margin - 1e-4));
    }
  }
  EXPECT_GT(on_objects, 500);

  // Nested boxes, inner first: points of the inner box belong to it, the rest of the outer box to the outer one.
  std::vector<LabeledBox> nested(2);
  nested[0].box.center = Eigen::Vector3d(0.5, 0.3, kFloorZ + 0.4);
  nested[0].box.size = Eigen::Vector3d(1.2, 0.6, 0.8);
  nested[0].box.yaw = 0.4;
  nested[1].box.center = Eigen::Vector3d(0.0, 0.0, kFloorZ + 1.0);
  nested[1].box.size = Eigen::Vector3d(3.0, 3.0, 2.0);
  const TrainingCrop inner = MakeWindowCrop(scene.cloud, kFloorZ, nested, Eigen::Vector2d::Zero(), options, &rng);
  ASSERT_EQ(inner.boxes.size(), 2u);
  int in_inner = 0, in_outer = 0;
  for (size_t r = 0; r < inner.size(); ++r) {
    const float* row = Row(inner, r);
    const Eigen::Vector3d q(row[0], row[1], row[2]);
    if (inner.boxes[0].box.Contains(q, 1e-4)) {
      ++in_inner;
      EXPECT_EQ(inner.point_instance[r], 0);
    } else if (inner.boxes[1].box.Contains(q, -1e-4) && !inner.boxes[0].box.Contains(q, 0.03)) {
      ++in_outer;
      EXPECT_EQ(inner.point_instance[r], 1);
    }
  }
  EXPECT_GT(in_inner, 100);
  EXPECT_GT(in_outer, 100);
}

TEST(TrainingCrops, OptionsAreCheckedAndRead) {
  CropOptions options;
  EXPECT_NO_THROW(options.Check());
  CropOptions bad = options;
  bad.size.z() = 0.0;
  EXPECT_THROW(bad.Check(), OptionsError);
  bad = options;
  bad.num_points = 0;
  EXPECT_THROW(bad.Check(), OptionsError);
  bad = options;
  bad.min_visible_fraction = 1.5;
  EXPECT_THROW(bad.Check(), OptionsError);
  bad = options;
  bad.max_rotation = 4.0;
  EXPECT_THROW(bad.Check(), OptionsError);

  CropOptions read;
  LoadOptions(OptionsNode::Parse("size: [3, 5, 2.5]\nnum_points: 1234\nflip: false\nmin_visible_fraction: 0.3\n",
                                 "crop.yaml"),
              &read);
  EXPECT_EQ(read.size, Eigen::Vector3d(3.0, 5.0, 2.5));
  EXPECT_EQ(read.num_points, 1234);
  EXPECT_FALSE(read.flip);
  EXPECT_TRUE(read.rotate);
  EXPECT_DOUBLE_EQ(read.min_visible_fraction, 0.3);
  CropOptions wrong;
  EXPECT_THROW(LoadOptions(OptionsNode::Parse("size: [3, 5]\n", "crop.yaml"), &wrong), OptionsError);
  EXPECT_THROW(LoadOptions(OptionsNode::Parse("num_point: 5\n", "crop.yaml"), &wrong), OptionsError);
}

}  // namespace
}  // namespace smnet::detect
