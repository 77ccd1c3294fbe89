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

}  // namespace smnet
