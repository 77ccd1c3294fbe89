#include "common/nms.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "common/box_iou.h"
#include "common/error.h"

namespace smnet {
namespace {

// The bird's-eye axis-aligned bounds and vertical extent of a box, for rejecting pairs cheaply.
struct Bounds {
  Eigen::Vector2d min;
  Eigen::Vector2d max;
  double z_min;
  double z_max;
};

// Bounds of `box`, grown by a relative margin so that round-off never rejects a pair BoxIoU3D
// would find overlapping.
Bounds ComputeBounds(const Box3& box) {
  const double c = std::abs(std::cos(box.yaw)), s = std::abs(std::sin(box.yaw));
  const double hx = 0.5 * box.size.x(), hy = 0.5 * box.size.y();
  const Eigen::Vector2d half(c * hx + s * hy, s * hx + c * hy);
  const Eigen::Vector2d grown = half + Eigen::Vector2d::Constant(1e-9 * (half.norm() + box.center.head<2>().norm()));
  return {box.center.head<2>() - grown, box.center.head<2>() + grown, box.ZMin(), box.ZMax()};
}

bool BoundsOverlap(const Bounds& a, const Bounds& b) {
  return a.min.x() < b.max.x() && b.min.x() < a.max.x() && a.min.y() < b.max.y() && b.min.y() < a.max.y() &&
         a.z_min < b.z_max && b.z_min < a.z_max;
}

}  // namespace

void NmsOptions::Check() const { CheckOptionRange("NmsOptions", "iou_threshold", iou_threshold, 0.0, 1.0); }

void ReadOptions(const OptionsNode& node, NmsOptions* options) {
  node.Get("iou_threshold", &options->iou_threshold);
  node.Get("class_aware", &options->class_aware);
}

std::vector<size_t> NonMaxSuppression3D(const std::vector<Box3>& boxes, const std::vector<double>& scores,
                                        const NmsOptions& options, const std::vector<int>* labels) {
  options.Check();
  const size_t n = boxes.size();
  if (scores.size() != n) {
    throw InputError("NonMaxSuppression3D: " + std::to_string(n) + " boxes but " + std::to_string(scores.size()) +
                     " scores");
  }
  if (options.class_aware && labels == nullptr) {
    throw InputError("NonMaxSuppression3D: NmsOptions.class_aware is set but no labels were given");
  }
  if (labels != nullptr && labels->size() != n) {
    throw InputError("NonMaxSuppression3D: " + std::to_string(n) + " boxes but " + std::to_string(labels->size()) +
                     " labels");
  }
  for (size_t i = 0; i < n; ++i) {
    if (std::isnan(scores[i])) throw InputError("NonMaxSuppression3D: score " + std::to_string(i) + " is NaN");
  }

  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t i, size_t j) { return scores[i] > scores[j]; });

  std::vector<Bounds> bounds(n);
  for (size_t i = 0; i < n; ++i) bounds[i] = ComputeBounds(boxes[i]);

  std::vector<size_t> kept;
  for (const size_t candidate : order) {
    bool suppressed = false;
    for (const size_t k : kept) {
      if (options.class_aware && (*labels)[k] != (*labels)[candidate]) continue;
      if (!BoundsOverlap(bounds[k], bounds[candidate])) continue;
      if (BoxIoU3D(boxes[k], boxes[candidate]) > options.iou_threshold) {
        suppressed = true;
        break;
      }
    }
    if (!suppressed) kept.push_back(candidate);
  }
  return kept;
}

}  // namespace smnet
