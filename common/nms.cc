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

Box3 AlignBoxYaw(const Box3& box, double reference_yaw) {
  const double quarter = 0.5 * M_PI;
  const double turns = std::round(WrapAngle(reference_yaw - box.yaw) / quarter);
  Box3 aligned = box;
  aligned.yaw = reference_yaw - WrapAngle(reference_yaw - box.yaw - turns * quarter);
  if (std::abs(static_cast<long>(turns)) % 2 == 1) std::swap(aligned.size.x(), aligned.size.y());
  return aligned;
}

std::vector<std::vector<size_t>> FusionGroups(const std::vector<Box3>& boxes, const std::vector<size_t>& kept,
                                              double iou_threshold, const std::vector<int>* labels) {
  if (!(iou_threshold > 0.0 && iou_threshold <= 1.0)) {
    throw OptionsError("FusionGroups: iou_threshold is " + std::to_string(iou_threshold) + ", not in (0, 1]");
  }
  if (labels != nullptr && labels->size() != boxes.size()) {
    throw InputError("FusionGroups: " + std::to_string(boxes.size()) + " boxes but " + std::to_string(labels->size()) +
                     " labels");
  }
  std::vector<Bounds> bounds(boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) bounds[i] = ComputeBounds(boxes[i]);
  std::vector<std::vector<size_t>> groups;
  groups.reserve(kept.size());
  for (const size_t k : kept) {
    if (k >= boxes.size()) throw InputError("FusionGroups: kept index " + std::to_string(k) + " is out of range");
    std::vector<size_t> group = {k};
    for (size_t j = 0; j < boxes.size(); ++j) {
      if (j == k || (labels != nullptr && (*labels)[j] != (*labels)[k])) continue;
      if (!BoundsOverlap(bounds[k], bounds[j])) continue;
      if (BoxIoU3D(boxes[k], boxes[j]) >= iou_threshold) group.push_back(j);
    }
    groups.push_back(std::move(group));
  }
  return groups;
}

Box3 FuseBoxes(const std::vector<Box3>& boxes, const std::vector<double>& weights, const std::vector<size_t>& members) {
  if (members.empty()) throw InputError("FuseBoxes: no members");
  if (weights.size() != boxes.size()) {
    throw InputError("FuseBoxes: " + std::to_string(boxes.size()) + " boxes but " + std::to_string(weights.size()) +
                     " weights");
  }
  const size_t first = members.front();
  Eigen::Vector3d center = Eigen::Vector3d::Zero(), size = Eigen::Vector3d::Zero();
  double yaw_offset = 0.0, total = 0.0;
  for (const size_t m : members) {
    if (m >= boxes.size()) throw InputError("FuseBoxes: member " + std::to_string(m) + " is out of range");
    if (!(std::isfinite(weights[m]) && weights[m] > 0.0)) {
      throw InputError("FuseBoxes: weight " + std::to_string(m) + " is not positive and finite");
    }
    const Box3 aligned = AlignBoxYaw(boxes[m], boxes[first].yaw);
    center += weights[m] * aligned.center;
    size += weights[m] * aligned.size;
    yaw_offset += weights[m] * (aligned.yaw - boxes[first].yaw);
    total += weights[m];
  }
  Box3 fused;
  fused.center = center / total;
  fused.size = size / total;
  fused.yaw = boxes[first].yaw + yaw_offset / total;
  return fused;
}

}  // namespace smnet
