// Detection metrics over a set of scenes: VOC-style average precision per class at several 3D IoU
// thresholds, and the Object Map Quality (OMQ) of the Robotic Vision Scene Understanding Challenge
// (Hall et al. 2020), which the paper reports beside mAP@25 and mAP@50.
//
// Frames and units: in each scene the predicted and the ground-truth boxes share one frame (metres, z up);
// overlap is the rotated 3D IoU of common/box_iou.h. Torch-free.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/box3.h"
#include "server/detect/detection.h"

namespace smnet {
class OptionsNode;
}  // namespace smnet

namespace smnet::detect {

// A ground-truth box and the index of its class.
struct GroundTruthBox {
  Box3 box;
  int label = 0;
};

struct DetectionEvalOptions {
  // Number of classes; labels are in [0, num_classes). The default is the 15 classes of
  // configs/categories.yaml.
  int num_classes = 15;
  // 3D IoU thresholds, each in (0, 1], at which average precision is computed; a prediction is a true
  // positive at threshold t when its IoU with its matched ground-truth box is >= t.
  std::vector<double> iou_thresholds = {0.25, 0.5};
  // VoteNet's evaluation protocol (its `per_class_proposal`): a prediction with class probabilities joins
  // the AP ranking of every class c with score * class_probabilities[c], not only that of its label with its
  // score. OMQ is unaffected.
  bool per_class_proposals = false;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};

// Reads the keys num_classes, iou_thresholds and per_class_proposals of `node` into `options`.
void ReadOptions(const OptionsNode& node, DetectionEvalOptions* options);

// Average precision at one IoU threshold.
struct ThresholdSummary {
  double iou_threshold = 0.0;
  // Per class; NaN for a class with no ground-truth box.
  std::vector<double> average_precision;
  // Mean of average_precision over the classes with at least one ground-truth box; NaN when none has.
  double mean_average_precision = 0.0;
  // Over all classes and scenes at the end of the ranked lists (every prediction kept).
  int64_t true_positives = 0;
  int64_t false_positives = 0;
  // true_positives / predictions (NaN without predictions) and / ground-truth boxes (NaN without any).
  double precision = 0.0;
  double recall = 0.0;
};

// Object Map Quality: per scene, predictions are assigned one-to-one to ground-truth boxes maximising the
// summed pairwise quality q = sqrt(label quality * spatial quality), where the label quality is the
// prediction's probability of the box's class and the spatial quality the 3D IoU.
struct OmqSummary {
  // Sum of q over true positives / (true positives + false negatives + false-positive cost), pooled over
  // all scenes; NaN when the denominator is 0 (no ground truth and no costly prediction anywhere).
  double omq = 0.0;
  // Mean of the per-scene OMQ over the scenes where it is defined (NaN when it is defined in none).
  double mean_scene_omq = 0.0;
  // Means over the true positives of q, of the IoU and of the label quality; NaN without true positives.
  double average_pairwise_quality = 0.0;
  double average_spatial_quality = 0.0;
  double average_label_quality = 0.0;
  // An assigned pair with q > 0 is a true positive; every other ground-truth box is a false negative and
  // every other prediction a false positive costing its label confidence (its largest class probability).
  int64_t true_positives = 0;
  int64_t false_positives = 0;
  int64_t false_negatives = 0;
  double false_positive_cost = 0.0;
};

// Localisation apart from labelling: for each ground-truth box, the highest-scoring prediction of any
// label that overlaps it at 3D IoU at least iou_threshold (the first of DetectionEvalOptions'), if any.
// Whether that prediction carries the box's label separates class confusion from missed boxes.
struct LabelSummary {
  double iou_threshold = 0.0;
  // Per ground-truth class, the boxes with such a prediction.
  std::vector<int64_t> found;
  // confusion[t][p]: boxes of class t found by a prediction labelled p (the diagonal: labelled right).
  std::vector<std::vector<int64_t>> confusion;
  // Over all classes: the diagonal's sum / the sum of found (NaN when nothing was found).
  double accuracy = 0.0;
  // Medians over the found boxes of the finding prediction's errors, NaN when nothing was found: yaw in
  // degrees modulo 180 (a box turned by half a turn is the same box), the centre distance in metres, and
  // the size error as the mean over the box's x, y and z extents of |ln(predicted / true)|.
  double median_yaw_error_deg = 0.0;
  double median_center_error = 0.0;
  double median_size_error = 0.0;
};

struct DetectionEvalSummary {
  int num_scenes = 0;
  // Per class: ground-truth boxes and predictions over all scenes.
  std::vector<int64_t> num_ground_truth;
  std::vector<int64_t> num_predictions;
  // One per DetectionEvalOptions::iou_thresholds, in that order.
  std::vector<ThresholdSummary> thresholds;
  LabelSummary labels;
  OmqSummary omq;

  // A compact table (class, #gt, AP at each threshold, share of boxes found and label accuracy), then the
  // mAP, precision and recall lines, the label accuracy with each class's most frequent wrong label, the
  // found boxes' median errors, and the OMQ block. `class_names` names the classes in index order; when
  // empty the classes are numbered.
  // Throws InputError when it is neither empty nor of num_ground_truth.size() names.
  std::string BriefReport(const std::vector<std::string>& class_names) const;
};

// Accumulates scenes and computes the metrics over all of them.
//
// Average precision (VOC style, per class and threshold): the predictions of the class (with
// per_class_proposals, every prediction with class probabilities, at score * probability) over all scenes are
// ranked by descending score (ties keep the order of AddScene calls, then of the predictions within a
// scene); in rank order each is matched to the still unused ground-truth box of its class in its scene with
// the highest IoU (ties: the lower index), and is a true positive, using that box up, when that IoU is
// >= the threshold, else a false positive. AP is the area under the precision-recall curve with precision
// made monotone (each precision replaced by the largest at equal or higher recall), summed at every
// change of recall (all-point interpolation).
class DetectionEvaluator {
 public:
  // Throws OptionsError for bad options.
  explicit DetectionEvaluator(const DetectionEvalOptions& options);

  // Adds one scene: its predictions and ground-truth boxes, in one frame. A prediction's label quality for
  // class c is class_probabilities[c], or 1 when c is its label and 0 otherwise when class_probabilities is
  // empty; its score ranks it for AP and is not used by OMQ. Throws InputError, adding nothing, for a label
  // outside [0, num_classes), an invalid box, a non-finite score, or class probabilities that are not
  // num_classes values in [0, 1].
  void AddScene(const std::vector<Detection>& predictions, const std::vector<GroundTruthBox>& truth);

  DetectionEvalSummary Summarize() const;

 private:
  // One prediction in the ranking of its class: its score, and the ground-truth boxes of its class in its
  // scene that it overlaps, as (index over all scenes' boxes, IoU > 0).
  struct RankedPrediction {
    double score = 0.0;
    std::vector<std::pair<int64_t, double>> overlaps;
  };

  DetectionEvalOptions options_;
  int num_scenes_ = 0;
  int64_t num_truth_boxes_ = 0;
  std::vector<int64_t> num_ground_truth_;
  // Per class, in the order added.
  std::vector<std::vector<RankedPrediction>> predictions_;
  // OMQ sums over all scenes, and the OMQ of each scene where it is defined.
  OmqSummary omq_totals_;
  double omq_quality_sum_ = 0.0;
  double omq_spatial_sum_ = 0.0;
  double omq_label_sum_ = 0.0;
  std::vector<double> scene_omq_;
  // LabelSummary counts so far.
  std::vector<int64_t> label_found_;
  std::vector<std::vector<int64_t>> confusion_;
  std::vector<double> yaw_errors_deg_;
  std::vector<double> center_errors_;
  std::vector<double> size_errors_;
};

}  // namespace smnet::detect
