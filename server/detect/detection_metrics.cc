#include "server/detect/detection_metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <numeric>
#include <sstream>

#include <Eigen/Core>

#include "common/angles.h"
#include "common/box_iou.h"
#include "common/error.h"
#include "common/hungarian.h"
#include "common/options.h"

namespace smnet::detect {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The probability `prediction` gives class `label`: from its class probabilities, or 1 for its own label
// and 0 for any other when it has none.
double LabelQuality(const Detection& prediction, int label) {
  if (prediction.class_probabilities.empty()) return prediction.label == label ? 1.0 : 0.0;
  return prediction.class_probabilities[label];
}

// The median of `values` (the mean of the two middle ones for an even count), NaN when empty.
double Median(std::vector<double> values) {
  if (values.empty()) return kNaN;
  const size_t half = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + half, values.end());
  const double upper = values[half];
  if (values.size() % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(values.begin(), values.begin() + half));
}

// What a false positive costs: its largest class probability, or 1 when it has none.
double LabelConfidence(const Detection& prediction) {
  if (prediction.class_probabilities.empty()) return 1.0;
  return *std::max_element(prediction.class_probabilities.begin(), prediction.class_probabilities.end());
}

// All-point interpolated average precision of a ranked list, given whether each rank is a true positive
// and the number of ground-truth boxes (> 0).
double AllPointAveragePrecision(const std::vector<char>& is_true_positive, int64_t num_ground_truth) {
  const size_t n = is_true_positive.size();
  std::vector<double> precision(n);
  int64_t true_positives = 0;
  for (size_t k = 0; k < n; ++k) {
    true_positives += is_true_positive[k];
    precision[k] = static_cast<double>(true_positives) / static_cast<double>(k + 1);
  }
  for (size_t k = n; k-- > 1;) precision[k - 1] = std::max(precision[k - 1], precision[k]);
  // Recall rises exactly at the true positives, each time by 1 / num_ground_truth.
  double area = 0.0;
  for (size_t k = 0; k < n; ++k) {
    if (is_true_positive[k]) area += precision[k];
  }
  return area / static_cast<double>(num_ground_truth);
}

double Ratio(double numerator, double denominator) { return denominator > 0.0 ? numerator / denominator : kNaN; }

// A metric with 4 decimals, or "-" when it is undefined (NaN).
std::string FormatMetric(double value) {
  if (std::isnan(value)) return "-";
  char text[32];
  std::snprintf(text, sizeof(text), "%.4f", value);
  return text;
}

// "25" for the IoU threshold 0.25.
std::string FormatThreshold(double iou_threshold) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", 100.0 * iou_threshold);
  return text;
}

}  // namespace

void DetectionEvalOptions::Check() const {
  CheckOptionPositive("DetectionEvalOptions", "num_classes", num_classes);
  if (iou_thresholds.empty()) throw OptionsError("DetectionEvalOptions.iou_thresholds: must not be empty");
  for (size_t i = 0; i < iou_thresholds.size(); ++i) {
    if (!(iou_thresholds[i] > 0.0 && iou_thresholds[i] <= 1.0)) {
      std::ostringstream message;
      message << "DetectionEvalOptions.iou_thresholds[" << i << "] = " << iou_thresholds[i] << ": must be in (0, 1]";
      throw OptionsError(message.str());
    }
  }
}

void ReadOptions(const OptionsNode& node, DetectionEvalOptions* options) {
  node.Get("num_classes", &options->num_classes);
  node.Get("iou_thresholds", &options->iou_thresholds);
  node.Get("per_class_proposals", &options->per_class_proposals);
}

DetectionEvaluator::DetectionEvaluator(const DetectionEvalOptions& options) : options_(options) {
  options_.Check();
  num_ground_truth_.assign(options_.num_classes, 0);
  predictions_.resize(options_.num_classes);
  label_found_.assign(options_.num_classes, 0);
  confusion_.assign(options_.num_classes, std::vector<int64_t>(options_.num_classes, 0));
}

void DetectionEvaluator::AddScene(const std::vector<Detection>& predictions, const std::vector<GroundTruthBox>& truth) {
  const int num_classes = options_.num_classes;
  const std::string scene = "DetectionEvaluator::AddScene: scene " + std::to_string(num_scenes_);
  const auto fail = [&](const char* kind, size_t index, const std::string& what) {
    throw InputError(scene + ", " + kind + " " + std::to_string(index) + ": " + what);
  };
  const std::string label_range = " is not in [0, " + std::to_string(num_classes) + ")";
  for (size_t d = 0; d < predictions.size(); ++d) {
    const Detection& p = predictions[d];
    if (p.label < 0 || p.label >= num_classes) fail("prediction", d, "label " + std::to_string(p.label) + label_range);
    if (!p.box.IsValid()) fail("prediction", d, "invalid box (non-finite, or a size <= 0)");
    if (!std::isfinite(p.score)) fail("prediction", d, "score is not finite");
    if (!p.class_probabilities.empty()) {
      if (p.class_probabilities.size() != static_cast<size_t>(num_classes)) {
        fail("prediction", d,
             std::to_string(p.class_probabilities.size()) + " class probabilities for " + std::to_string(num_classes) +
                 " classes");
      }
      for (const float probability : p.class_probabilities) {
        if (!(probability >= 0.0f && probability <= 1.0f)) {
          fail("prediction", d, "a class probability is not in [0, 1]");
        }
      }
    }
  }
  for (size_t g = 0; g < truth.size(); ++g) {
    const GroundTruthBox& t = truth[g];
    if (t.label < 0 || t.label >= num_classes) {
      fail("ground-truth box", g, "label " + std::to_string(t.label) + label_range);
    }
    if (!t.box.IsValid()) fail("ground-truth box", g, "invalid box (non-finite, or a size <= 0)");
  }

  const Eigen::Index num_predictions = static_cast<Eigen::Index>(predictions.size());
  const Eigen::Index num_truth = static_cast<Eigen::Index>(truth.size());
  Eigen::MatrixXd iou(num_predictions, num_truth);
  for (Eigen::Index d = 0; d < num_predictions; ++d) {
    for (Eigen::Index g = 0; g < num_truth; ++g) iou(d, g) = BoxIoU3D(predictions[d].box, truth[g].box);
  }

  // Average precision: each prediction joins the ranking of its class (or of every class) with its
  // overlaps of that class.
  for (Eigen::Index d = 0; d < num_predictions; ++d) {
    const Detection& p = predictions[d];
    const bool every_class = options_.per_class_proposals && !p.class_probabilities.empty();
    const int first_class = every_class ? 0 : p.label;
    const int end_class = every_class ? num_classes : p.label + 1;
    for (int c = first_class; c < end_class; ++c) {
      RankedPrediction ranked;
      ranked.score = every_class ? p.score * p.class_probabilities[c] : p.score;
      for (Eigen::Index g = 0; g < num_truth; ++g) {
        if (truth[g].label == c && iou(d, g) > 0.0) ranked.overlaps.emplace_back(num_truth_boxes_ + g, iou(d, g));
      }
      predictions_[c].push_back(std::move(ranked));
    }
  }
  for (const GroundTruthBox& t : truth) ++num_ground_truth_[t.label];
  num_truth_boxes_ += num_truth;

  // Labels: the best-scoring prediction of any label found each box.
  for (Eigen::Index g = 0; g < num_truth; ++g) {
    Eigen::Index best = -1;
    for (Eigen::Index d = 0; d < num_predictions; ++d) {
      if (iou(d, g) >= options_.iou_thresholds.front() && (best < 0 || predictions[d].score > predictions[best].score)) {
        best = d;
      }
    }
    if (best < 0) continue;
    ++label_found_[truth[g].label];
    ++confusion_[truth[g].label][predictions[best].label];
    const Box3& found = predictions[best].box;
    const Box3& true_box = truth[g].box;
    const double yaw_error = std::abs(WrapAngle(found.yaw - true_box.yaw));
    yaw_errors_deg_.push_back(std::min(yaw_error, M_PI - yaw_error) * kRadiansToDegrees);
    center_errors_.push_back((found.center - true_box.center).norm());
    size_errors_.push_back((found.size.array() / true_box.size.array()).log().abs().mean());
  }

  // OMQ: the one-to-one assignment of highest total pairwise quality.
  Eigen::MatrixXd quality(num_predictions, num_truth);
  for (Eigen::Index d = 0; d < num_predictions; ++d) {
    for (Eigen::Index g = 0; g < num_truth; ++g) {
      quality(d, g) = std::sqrt(LabelQuality(predictions[d], truth[g].label) * iou(d, g));
    }
  }
  const std::vector<int> assignment = SolveAssignment(Eigen::MatrixXd::Ones(num_predictions, num_truth) - quality);
  int64_t true_positives = 0;
  double quality_sum = 0.0, false_positive_cost = 0.0;
  for (Eigen::Index d = 0; d < num_predictions; ++d) {
    const int g = assignment[d];
    if (g >= 0 && quality(d, g) > 0.0) {
      ++true_positives;
      quality_sum += quality(d, g);
      omq_spatial_sum_ += iou(d, g);
      omq_label_sum_ += LabelQuality(predictions[d], truth[g].label);
    } else {
      ++omq_totals_.false_positives;
      false_positive_cost += LabelConfidence(predictions[d]);
    }
  }
  const int64_t false_negatives = num_truth - true_positives;
  omq_totals_.true_positives += true_positives;
  omq_totals_.false_negatives += false_negatives;
  omq_totals_.false_positive_cost += false_positive_cost;
  omq_quality_sum_ += quality_sum;
  const double denominator = static_cast<double>(true_positives + false_negatives) + false_positive_cost;
  if (denominator > 0.0) scene_omq_.push_back(quality_sum / denominator);
  ++num_scenes_;
}

DetectionEvalSummary DetectionEvaluator::Summarize() const {
  const int num_classes = options_.num_classes;
  DetectionEvalSummary summary;
  summary.num_scenes = num_scenes_;
  summary.num_ground_truth = num_ground_truth_;
  int64_t total_predictions = 0;
  std::vector<std::vector<size_t>> ranking(num_classes);
  for (int c = 0; c < num_classes; ++c) {
    const std::vector<RankedPrediction>& ranked = predictions_[c];
    summary.num_predictions.push_back(static_cast<int64_t>(ranked.size()));
    total_predictions += static_cast<int64_t>(ranked.size());
    ranking[c].resize(ranked.size());
    std::iota(ranking[c].begin(), ranking[c].end(), size_t{0});
    std::stable_sort(ranking[c].begin(), ranking[c].end(),
                     [&](size_t a, size_t b) { return ranked[a].score > ranked[b].score; });
  }

  for (const double threshold : options_.iou_thresholds) {
    ThresholdSummary result;
    result.iou_threshold = threshold;
    result.average_precision.assign(num_classes, kNaN);
    std::vector<char> used(static_cast<size_t>(num_truth_boxes_), 0);
    double ap_sum = 0.0;
    int classes_with_truth = 0;
    for (int c = 0; c < num_classes; ++c) {
      std::vector<char> is_true_positive;
      is_true_positive.reserve(ranking[c].size());
      for (const size_t index : ranking[c]) {
        int64_t best = -1;
        double best_iou = 0.0;
        for (const auto& [box, overlap] : predictions_[c][index].overlaps) {
          if (!used[box] && overlap > best_iou) {
            best = box;
            best_iou = overlap;
          }
        }
        const bool hit = best >= 0 && best_iou >= threshold;
        if (hit) used[best] = 1;
        is_true_positive.push_back(hit);
        ++(hit ? result.true_positives : result.false_positives);
      }
      if (num_ground_truth_[c] > 0) {
        result.average_precision[c] = AllPointAveragePrecision(is_true_positive, num_ground_truth_[c]);
        ap_sum += result.average_precision[c];
        ++classes_with_truth;
      }
    }
    result.mean_average_precision = Ratio(ap_sum, classes_with_truth);
    result.precision = Ratio(static_cast<double>(result.true_positives), static_cast<double>(total_predictions));
    result.recall = Ratio(static_cast<double>(result.true_positives), static_cast<double>(num_truth_boxes_));
    summary.thresholds.push_back(std::move(result));
  }

  LabelSummary& labels = summary.labels;
  labels.iou_threshold = options_.iou_thresholds.front();
  labels.found = label_found_;
  labels.confusion = confusion_;
  int64_t found = 0, correct = 0;
  for (int c = 0; c < num_classes; ++c) {
    found += label_found_[c];
    correct += confusion_[c][c];
  }
  labels.accuracy = Ratio(static_cast<double>(correct), static_cast<double>(found));
  labels.median_yaw_error_deg = Median(yaw_errors_deg_);
  labels.median_center_error = Median(center_errors_);
  labels.median_size_error = Median(size_errors_);

  OmqSummary& omq = summary.omq;
  omq = omq_totals_;
  const double true_positives = static_cast<double>(omq.true_positives);
  omq.omq =
      Ratio(omq_quality_sum_, true_positives + static_cast<double>(omq.false_negatives) + omq.false_positive_cost);
  omq.mean_scene_omq =
      Ratio(std::accumulate(scene_omq_.begin(), scene_omq_.end(), 0.0), static_cast<double>(scene_omq_.size()));
  omq.average_pairwise_quality = Ratio(omq_quality_sum_, true_positives);
  omq.average_spatial_quality = Ratio(omq_spatial_sum_, true_positives);
  omq.average_label_quality = Ratio(omq_label_sum_, true_positives);
  return summary;
}

std::string DetectionEvalSummary::BriefReport(const std::vector<std::string>& class_names) const {
  const size_t num_classes = num_ground_truth.size();
  if (!class_names.empty() && class_names.size() != num_classes) {
    throw InputError("DetectionEvalSummary::BriefReport: " + std::to_string(class_names.size()) + " class names for " +
                     std::to_string(num_classes) + " classes");
  }
  std::vector<std::string> names = class_names;
  if (names.empty()) {
    for (size_t c = 0; c < num_classes; ++c) names.push_back("class " + std::to_string(c));
  }
  size_t name_width = 5;
  for (const std::string& name : names) name_width = std::max(name_width, name.size());
  const int width = static_cast<int>(name_width);

  const int64_t total_truth = std::accumulate(num_ground_truth.begin(), num_ground_truth.end(), int64_t{0});
  const int64_t total_predictions = std::accumulate(num_predictions.begin(), num_predictions.end(), int64_t{0});
  std::ostringstream report;
  report << "Detection evaluation: " << num_scenes << " scenes, " << total_truth << " ground-truth boxes, "
         << total_predictions << " predictions\n\n";
  report << std::left << std::setw(width) << "class" << std::right << std::setw(9) << "#gt";
  for (const ThresholdSummary& t : thresholds) report << std::setw(9) << "AP@" + FormatThreshold(t.iou_threshold);
  const std::string label_at = "@" + FormatThreshold(labels.iou_threshold);
  report << std::setw(10) << "found" + label_at << std::setw(10) << "label" + label_at << "\n";
  int classes_with_truth = 0;
  for (size_t c = 0; c < num_classes; ++c) {
    classes_with_truth += num_ground_truth[c] > 0;
    report << std::left << std::setw(width) << names[c] << std::right << std::setw(9) << num_ground_truth[c];
    for (const ThresholdSummary& t : thresholds) report << std::setw(9) << FormatMetric(t.average_precision[c]);
    report << std::setw(10)
           << FormatMetric(Ratio(static_cast<double>(labels.found[c]), static_cast<double>(num_ground_truth[c])))
           << std::setw(10)
           << FormatMetric(Ratio(static_cast<double>(labels.confusion[c][c]), static_cast<double>(labels.found[c])))
           << "\n";
  }
  // One "label   value" line, the values aligned in one column.
  const auto row = [&report](const std::string& label) -> std::ostream& {
    return report << std::left << std::setw(32) << label << std::right;
  };
  report << "\n";
  for (const ThresholdSummary& t : thresholds) {
    const std::string at = "@" + FormatThreshold(t.iou_threshold);
    row("mAP" + at) << FormatMetric(t.mean_average_precision) << "  (over " << classes_with_truth << " of "
                    << num_classes << " classes)\n";
    row("precision / recall" + at) << FormatMetric(t.precision) << " / " << FormatMetric(t.recall) << "  (TP "
                                   << t.true_positives << ", FP " << t.false_positives << ")\n";
  }
  int64_t found = 0;
  for (int64_t n : labels.found) found += n;
  row("label accuracy" + label_at) << FormatMetric(labels.accuracy) << "  (of " << found
                                   << " boxes found by a prediction of any label)\n";
  // Each class's most frequent wrong label among its found boxes.
  std::string confused;
  for (size_t t = 0; t < num_classes; ++t) {
    size_t worst = t;
    for (size_t p = 0; p < num_classes; ++p) {
      if (p != t && labels.confusion[t][p] > 0 && (worst == t || labels.confusion[t][p] > labels.confusion[t][worst])) {
        worst = p;
      }
    }
    if (worst == t) continue;
    confused += (confused.empty() ? "" : ", ") + names[t] + " as " + names[worst] + " " +
                std::to_string(labels.confusion[t][worst]) + "/" + std::to_string(labels.found[t]);
  }
  row("most frequent wrong label") << (confused.empty() ? "none" : confused) << "\n";
  row("median error of found boxes") << "yaw " << FormatMetric(labels.median_yaw_error_deg) << " deg, centre "
                                     << FormatMetric(labels.median_center_error) << " m, size "
                                     << FormatMetric(labels.median_size_error) << " (|ln ratio|)\n";
  report << "\n";
  row("OMQ") << FormatMetric(omq.omq) << "\n";
  row("mean scene OMQ") << FormatMetric(omq.mean_scene_omq) << "\n";
  row("avg pairwise / spatial / label") << FormatMetric(omq.average_pairwise_quality) << " / "
                                        << FormatMetric(omq.average_spatial_quality) << " / "
                                        << FormatMetric(omq.average_label_quality) << "\n";
  row("TP / FP / FN") << omq.true_positives << " / " << omq.false_positives << " / " << omq.false_negatives << "\n";
  row("FP cost") << FormatMetric(omq.false_positive_cost) << "\n";
  return report.str();
}

}  // namespace smnet::detect
