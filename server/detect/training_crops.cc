#include "server/detect/training_crops.h"

#include <algorithm>
#include <limits>
#include <string>
#include <utility>

#include "common/box_iou.h"
#include "common/error.h"
#include "common/options.h"

namespace smnet::detect {
namespace {

// Draws the mirrors and rotation of one crop; the order of draws is fixed so a seed gives one crop.
CropTransform DrawTransform(const Eigen::Vector2d& center, double floor_z, const CropOptions& options,
                            std::mt19937_64* rng) {
  CropTransform transform;
  transform.center = center;
  transform.floor_z = floor_z;
  if (options.flip) {
    std::bernoulli_distribution coin(0.5);
    transform.mirror_x = coin(*rng);
    transform.mirror_y = coin(*rng);
  }
  if (options.rotate) {
    transform.rotation = std::uniform_real_distribution<double>(-options.max_rotation, options.max_rotation)(*rng);
  }
  return transform;
}

// Share of `box`'s volume inside the crop region [-sx/2, sx/2] x [-sy/2, sy/2] x [0, sz], both in the crop frame.
double VisibleFraction(const Box3& box, const Eigen::Vector3d& size) {
  Box3 region;
  region.center = Eigen::Vector3d(0.0, 0.0, 0.5 * size.z());
  region.size = size;
  const double z_overlap = std::min(box.ZMax(), size.z()) - std::max(box.ZMin(), 0.0);
  if (z_overlap <= 0.0) return 0.0;
  return BevIntersectionArea(box, region) * z_overlap / box.Volume();
}

// Indices of `count` rows drawn from `inside`: a partial shuffle without replacement when there are enough,
// otherwise every point once plus uniform draws, shuffled so that no index range is favoured.
std::vector<size_t> SampleRows(std::vector<size_t> inside, size_t count, std::mt19937_64* rng) {
  const size_t m = inside.size();
  if (m >= count) {
    for (size_t i = 0; i < count; ++i) {
      const size_t j = std::uniform_int_distribution<size_t>(i, m - 1)(*rng);
      std::swap(inside[i], inside[j]);
    }
    inside.resize(count);
    return inside;
  }
  std::uniform_int_distribution<size_t> pick(0, m - 1);
  inside.reserve(count);
  for (size_t i = m; i < count; ++i) inside.push_back(inside[pick(*rng)]);
  std::shuffle(inside.begin(), inside.end(), *rng);
  return inside;
}

TrainingCrop MakeCrop(const PointCloud& cloud, const std::vector<LabeledBox>& boxes, const CropTransform& transform,
                      const CropOptions& options, const std::string& what, std::mt19937_64* rng) {
  // Crop region in the crop frame: |x| <= bound.x, |y| <= bound.y, 0 <= z <= bound.z.
  const Eigen::Vector3d bound(0.5 * options.size.x(), 0.5 * options.size.y(), options.size.z());
  const double reach2 = bound.x() * bound.x() + bound.y() * bound.y();
  std::vector<size_t> inside;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = cloud.positions[i].cast<double>();
    // The crop rectangle lies within its half diagonal of the centre whatever the rotation.
    if ((p.head<2>() - transform.center).squaredNorm() > reach2) continue;
    const Eigen::Vector3d q = transform.Apply(p);
    if (std::abs(q.x()) <= bound.x() && std::abs(q.y()) <= bound.y() && q.z() >= 0.0 && q.z() <= bound.z()) {
      inside.push_back(i);
    }
  }
  if (inside.empty()) throw InputError(what + " holds no points");

  TrainingCrop crop;
  crop.transform = transform;
  for (size_t b = 0; b < boxes.size(); ++b) {
    const Box3 box = transform.Apply(boxes[b].box);
    const double visible = VisibleFraction(box, options.size);
    if (visible > 0.0 && visible >= options.min_visible_fraction) {
      crop.boxes.push_back({box, boxes[b].label});
      crop.box_sources.push_back(b);
    }
  }

  crop.point_sources = SampleRows(std::move(inside), static_cast<size_t>(options.num_points), rng);
  const size_t n = crop.point_sources.size();
  crop.points.resize(n * kCropColumns);
  crop.point_instance.assign(n, -1);
  for (size_t r = 0; r < n; ++r) {
    const size_t i = crop.point_sources[r];
    const Eigen::Vector3d q = transform.Apply(cloud.positions[i].cast<double>());
    float* row = crop.points.data() + r * kCropColumns;
    row[0] = static_cast<float>(q.x());
    row[1] = static_cast<float>(q.y());
    row[2] = static_cast<float>(q.z());
    for (int c = 0; c < 3; ++c) row[3 + c] = cloud.HasColors() ? cloud.colors[i][c] / 255.0f : 0.0f;
    row[6] = row[2];
    double best_volume = std::numeric_limits<double>::infinity();
    for (size_t b = 0; b < crop.boxes.size(); ++b) {
      const Box3& box = crop.boxes[b].box;
      if (box.Volume() < best_volume && box.Contains(q, options.instance_margin)) {
        best_volume = box.Volume();
        crop.point_instance[r] = static_cast<int32_t>(b);
      }
    }
  }
  return crop;
}

void CheckInputs(const PointCloud& cloud, double floor_z, const std::vector<LabeledBox>& boxes,
                 const CropOptions& options) {
  options.Check();
  cloud.CheckConsistent();
  if (!std::isfinite(floor_z)) throw InputError("training crop: floor_z is not finite");
  for (size_t b = 0; b < boxes.size(); ++b) {
    if (!boxes[b].box.IsValid()) throw InputError("training crop: box " + std::to_string(b) + " is not a valid box");
  }
}

}  // namespace

void CropOptions::Check() const {
  CheckOptionPositive("CropOptions", "size.x", size.x());
  CheckOptionPositive("CropOptions", "size.y", size.y());
  CheckOptionPositive("CropOptions", "size.z", size.z());
  CheckOptionRange("CropOptions", "num_points", num_points, 1, 10000000);
  CheckOptionRange("CropOptions", "center_jitter", center_jitter, 0.0, 100.0);
  CheckOptionRange("CropOptions", "max_rotation", max_rotation, 0.0, M_PI);
  CheckOptionRange("CropOptions", "min_visible_fraction", min_visible_fraction, 0.0, 1.0);
  CheckOptionRange("CropOptions", "instance_margin", instance_margin, 0.0, 1.0);
}

void ReadOptions(const OptionsNode& node, CropOptions* options) {
  if (node.Has("size")) {
    std::vector<double> size;
    node.Get("size", &size);
    if (size.size() != 3) throw OptionsError(node.Where("size") + "expected three numbers (x, y, z)");
    options->size = Eigen::Vector3d(size[0], size[1], size[2]);
  }
  node.Get("num_points", &options->num_points);
  node.Get("center_jitter", &options->center_jitter);
  node.Get("flip", &options->flip);
  node.Get("rotate", &options->rotate);
  node.Get("max_rotation", &options->max_rotation);
  node.Get("min_visible_fraction", &options->min_visible_fraction);
  node.Get("instance_margin", &options->instance_margin);
}

Eigen::Vector3d CropTransform::Apply(const Eigen::Vector3d& scene_point) const {
  double x = scene_point.x() - center.x();
  double y = scene_point.y() - center.y();
  if (mirror_x) x = -x;
  if (mirror_y) y = -y;
  const double c = std::cos(rotation), s = std::sin(rotation);
  return Eigen::Vector3d(c * x - s * y, s * x + c * y, scene_point.z() - floor_z);
}

Box3 CropTransform::Apply(const Box3& scene_box) const {
  Box3 box = scene_box;
  box.center = Apply(scene_box.center);
  double yaw = scene_box.yaw;
  if (mirror_x) yaw = M_PI - yaw;
  if (mirror_y) yaw = -yaw;
  box.yaw = WrapAngle(yaw + rotation);
  return box;
}

TrainingCrop MakeObjectCentredCrop(const PointCloud& cloud, double floor_z, const std::vector<LabeledBox>& boxes,
                                   size_t anchor, const CropOptions& options, std::mt19937_64* rng) {
  CheckInputs(cloud, floor_z, boxes, options);
  if (anchor >= boxes.size()) {
    throw InputError("object-centred crop: anchor " + std::to_string(anchor) + " is not one of the " +
                     std::to_string(boxes.size()) + " boxes");
  }
  std::uniform_real_distribution<double> jitter(-options.center_jitter, options.center_jitter);
  const double dx = jitter(*rng);
  const double dy = jitter(*rng);
  const Eigen::Vector2d center = boxes[anchor].box.center.head<2>() + Eigen::Vector2d(dx, dy);
  return MakeCrop(cloud, boxes, DrawTransform(center, floor_z, options, rng), options,
                  "crop around box " + std::to_string(anchor), rng);
}

TrainingCrop MakeWindowCrop(const PointCloud& cloud, double floor_z, const std::vector<LabeledBox>& boxes,
                            const Eigen::Vector2d& center, const CropOptions& options, std::mt19937_64* rng) {
  CheckInputs(cloud, floor_z, boxes, options);
  if (!center.allFinite()) throw InputError("window crop: centre is not finite");
  return MakeCrop(cloud, boxes, DrawTransform(center, floor_z, options, rng), options,
                  "window crop at (" + std::to_string(center.x()) + ", " + std::to_string(center.y()) + ")", rng);
}

}  // namespace smnet::detect
