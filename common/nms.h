// Greedy non-maximum suppression of scored 3D boxes by their rotated 3D IoU.
#pragma once

#include <cstddef>
#include <vector>

#include "common/box3.h"
#include "common/options.h"

namespace smnet {

struct NmsOptions {
  // A box is suppressed when its rotated 3D IoU with a kept, higher-scored box is above this, in [0, 1].
  double iou_threshold = 0.25;
  // When true, only boxes with the same label suppress each other.
  bool class_aware = false;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};

// Reads the keys iou_threshold and class_aware of `node` into `options`.
void ReadOptions(const OptionsNode& node, NmsOptions* options);

// Indices of the boxes kept by greedy suppression, in the order kept: by descending score, ties by
// lower index. `boxes` share one frame; `labels` is required when options.class_aware. Throws
// OptionsError for bad options and InputError when the sizes differ or a score is NaN.
std::vector<size_t> NonMaxSuppression3D(const std::vector<Box3>& boxes, const std::vector<double>& scores,
                                        const NmsOptions& options, const std::vector<int>* labels = nullptr);

// `box` turned by a multiple of a quarter turn, sizes swapped to match, so that its yaw lies within
// 45 degrees of `reference_yaw` (radians); the solid box is unchanged.
Box3 AlignBoxYaw(const Box3& box, double reference_yaw);

// For each of `kept` (indices into `boxes`), the indices of the boxes whose rotated 3D IoU with it is at
// least `iou_threshold` in (0, 1], itself first; with `labels`, only boxes of its label. A box may join
// several groups. Throws InputError for a bad index or size and OptionsError for the threshold.
std::vector<std::vector<size_t>> FusionGroups(const std::vector<Box3>& boxes, const std::vector<size_t>& kept,
                                              double iou_threshold, const std::vector<int>* labels = nullptr);

// Weighted box fusion: the `weights`-weighted mean centre, size and yaw of boxes[members], each box first
// aligned to the first member's yaw (AlignBoxYaw). Throws InputError when `members` is empty, an index is
// out of range or the weights are not positive and finite.
Box3 FuseBoxes(const std::vector<Box3>& boxes, const std::vector<double>& weights, const std::vector<size_t>& members);

}  // namespace smnet
