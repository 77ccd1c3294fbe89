#include "server/match/reid_metrics.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "common/angles.h"
#include "common/box_iou.h"
#include "common/error.h"
#include "common/hungarian.h"
#include "common/options.h"

namespace smnet::match {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// An empty side of a tuple (identities are uids >= 0 or -1).
constexpr int64_t kNull = -2;

constexpr ReidGroup kAllGroups[kNumReidGroups] = {ReidGroup::kAll, ReidGroup::kUnchanged, ReidGroup::kMoved,
                                                  ReidGroup::kAdded, ReidGroup::kRemoved, ReidGroup::kUnobserved};

double Ratio(double numerator, double denominator) { return denominator > 0.0 ? numerator / denominator : kNaN; }

// Sums of one per-item value of an episode (a hit, a correct match) in "all" and in the group of the
// item's ground-truth state.
class GroupMean {
 public:
  void Add(ObjectState state, double value) {
    for (const ReidGroup g : {ReidGroup::kAll, GroupOf(state)}) {
      sum_[static_cast<int>(g)] += value;
      ++count_[static_cast<int>(g)];
    }
  }
  void Store(ReidMetric metric, EpisodeMetrics* metrics) const {
    for (const ReidGroup g : kAllGroups) {
      metrics->at(metric, g) = Ratio(sum_[static_cast<int>(g)], count_[static_cast<int>(g)]);
    }
  }

 private:
  std::array<double, kNumReidGroups> sum_{};
  std::array<int, kNumReidGroups> count_{};
};

bool InLayoutA(ObjectState state) { return state != ObjectState::kAdded; }
bool InLayoutB(ObjectState state) { return state != ObjectState::kRemoved; }

// uid -> detection index of one tour's identities, after checking each is -1 or the uid of an object of
// that tour's layout, and no uid repeats.
std::map<int64_t, int> DetectionOfUid(const std::vector<int64_t>& identities,
                                      const std::map<int64_t, const TruthObject*>& truth, bool tour_a) {
  const std::string name = tour_a ? "identity_a" : "identity_b";
  std::map<int64_t, int> detection_of_uid;
  for (size_t k = 0; k < identities.size(); ++k) {
    const int64_t uid = identities[k];
    if (uid == -1) continue;
    const std::string where = "EvaluateEpisode: " + name + "[" + std::to_string(k) + "] = " + std::to_string(uid);
    const auto it = truth.find(uid);
    if (it == truth.end()) throw InputError(where + ": not -1 and not the uid of a ground-truth object");
    if (!(tour_a ? InLayoutA(it->second->state) : InLayoutB(it->second->state))) {
      throw InputError(where + ": the object is " + ObjectStateName(it->second->state) + ", not in layout " +
                       (tour_a ? "A" : "B"));
    }
    const auto [previous, inserted] = detection_of_uid.emplace(uid, static_cast<int>(k));
    if (!inserted) throw InputError(where + ": also " + name + "[" + std::to_string(previous->second) + "]");
  }
  return detection_of_uid;
}

// Whether a change's state fits the sides it has: a pair is unchanged or moved, an object of A alone removed
// or unobserved, an object of B alone added or unobserved.
bool StateFitsIndices(const ObjectChange& c) {
  if (c.index_a >= 0 && c.index_b >= 0) return c.state == ObjectState::kUnchanged || c.state == ObjectState::kMoved;
  if (c.index_a >= 0) return c.state == ObjectState::kRemoved || c.state == ObjectState::kUnobserved;
  return c.index_b >= 0 && (c.state == ObjectState::kAdded || c.state == ObjectState::kUnobserved);
}

// The predicted state of each detection of A and of B from `changes`, checked to cover each exactly once.
void ChangeStates(const std::vector<ObjectChange>& changes, int num_a, int num_b, std::vector<int>* state_a,
                  std::vector<int>* state_b) {
  state_a->assign(num_a, -1);
  state_b->assign(num_b, -1);
  for (size_t k = 0; k < changes.size(); ++k) {
    const ObjectChange& c = changes[k];
    const std::string where = "EvaluateEpisode: changes[" + std::to_string(k) + "]: ";
    if (c.index_a < -1 || c.index_a >= num_a || c.index_b < -1 || c.index_b >= num_b) {
      throw InputError(where + "index out of range");
    }
    if (!StateFitsIndices(c)) {
      throw InputError(where + "state " + ObjectStateName(c.state) + " does not fit its indices");
    }
    if (c.index_a >= 0) {
      if ((*state_a)[c.index_a] >= 0) throw InputError(where + "A detection " + std::to_string(c.index_a) + " again");
      (*state_a)[c.index_a] = static_cast<int>(c.state);
    }
    if (c.index_b >= 0) {
      if ((*state_b)[c.index_b] >= 0) throw InputError(where + "B detection " + std::to_string(c.index_b) + " again");
      (*state_b)[c.index_b] = static_cast<int>(c.state);
    }
  }
  for (int i = 0; i < num_a; ++i) {
    if ((*state_a)[i] < 0) throw InputError("EvaluateEpisode: changes: no state for A detection " + std::to_string(i));
  }
  for (int j = 0; j < num_b; ++j) {
    if ((*state_b)[j] < 0) throw InputError("EvaluateEpisode: changes: no state for B detection " + std::to_string(j));
  }
}

// "42.32 ± 0.12" (rates in percent), the mean alone without a standard error, "-" without a mean.
std::string FormatCell(ReidMetric metric, const MeanStderr& value) {
  if (std::isnan(value.mean)) return "-";
  const bool rate = IsRate(metric);
  const double scale = rate ? 100.0 : 1.0;
  char text[64];
  if (std::isnan(value.standard_error)) {
    std::snprintf(text, sizeof(text), rate ? "%.2f" : "%.3f", scale * value.mean);
  } else {
    std::snprintf(text, sizeof(text), rate ? "%.2f ± %.2f" : "%.3f ± %.3f", scale * value.mean,
                  scale * value.standard_error);
  }
  return text;
}

// `text` padded with spaces to `width` characters (UTF-8 code points).
std::string Pad(const std::string& text, size_t width) {
  size_t length = 0;
  for (const char c : text) length += (static_cast<unsigned char>(c) & 0xC0) != 0x80;
  return text + std::string(width > length ? width - length : 0, ' ');
}

// The checked ground truth of an episode and where each uid was detected.
struct EpisodeIndex {
  std::map<int64_t, const TruthObject*> truth;
  std::map<int64_t, int> a_of_uid;
  std::map<int64_t, int> b_of_uid;

  ObjectState StateOf(int64_t uid) const { return truth.at(uid)->state; }
};

EpisodeIndex IndexEpisode(const ReidEpisode& episode) {
  EpisodeIndex index;
  for (size_t t = 0; t < episode.truth.size(); ++t) {
    const TruthObject& object = episode.truth[t];
    const std::string where =
        "EvaluateEpisode: truth[" + std::to_string(t) + "] (uid " + std::to_string(object.uid) + ")";
    if (object.uid < 0) throw InputError(where + ": uid must be >= 0");
    if (!index.truth.emplace(object.uid, &object).second) throw InputError(where + ": uid repeats");
    if (object.state == ObjectState::kUnobserved) {
      throw InputError(where + ": unobserved is not a ground-truth state (the truth says what happened)");
    }
    if ((object.observed_a && !InLayoutA(object.state)) || (object.observed_b && !InLayoutB(object.state))) {
      throw InputError(where + ": " + ObjectStateName(object.state) + " but observed by the other tour");
    }
  }
  try {
    episode.match.Check(static_cast<int>(episode.identity_a.size()), static_cast<int>(episode.identity_b.size()));
  } catch (const InputError& e) {
    throw InputError(std::string("EvaluateEpisode: ") + e.what());
  }
  index.a_of_uid = DetectionOfUid(episode.identity_a, index.truth, true);
  index.b_of_uid = DetectionOfUid(episode.identity_b, index.truth, false);
  return index;
}

// rank@1, rank@5, mAP and the matching accuracy, all over the B detections with a uid.
void QueryMetrics(const ReidEpisode& episode, const EpisodeIndex& index, EpisodeMetrics* metrics) {
  const int num_a = static_cast<int>(episode.identity_a.size());
  const int num_b = static_cast<int>(episode.identity_b.size());
  std::vector<int> partner_of_b(num_b, -1);
  for (const auto& [i, j] : episode.match.pairs) partner_of_b[j] = i;
  const Eigen::MatrixXd& scores = episode.match.scores;
  GroupMean rank1, rank5, average_precision, matching;
  for (int j = 0; j < num_b; ++j) {
    const int64_t uid = episode.identity_b[j];
    if (uid < 0) continue;
    const ObjectState state = index.StateOf(uid);
    const auto counterpart = index.a_of_uid.find(uid);
    if (counterpart == index.a_of_uid.end()) {
      matching.Add(state, partner_of_b[j] == -1);
      continue;
    }
    const int true_a = counterpart->second;
    matching.Add(state, partner_of_b[j] == true_a);
    int rank = 1;
    for (int i = 0; i < num_a; ++i) {
      rank += scores(i, j) > scores(true_a, j) || (scores(i, j) == scores(true_a, j) && i < true_a);
    }
    rank1.Add(state, rank <= 1);
    rank5.Add(state, rank <= 5);
    average_precision.Add(state, 1.0 / rank);
  }
  rank1.Store(ReidMetric::kRank1, metrics);
  rank5.Store(ReidMetric::kRank5, metrics);
  average_precision.Store(ReidMetric::kMeanAveragePrecision, metrics);
  matching.Store(ReidMetric::kMatchingAccuracy, metrics);
}

// Joint detection and re-identification accuracy, precision and recall over tuples.
void JointMetrics(const ReidEpisode& episode, const EpisodeIndex& index, EpisodeMetrics* metrics) {
  // Per group: ground-truth tuples, true and false positives.
  std::array<int, kNumReidGroups> truth_tuples{}, true_positives{}, false_positives{};
  std::map<int64_t, std::pair<bool, bool>> sides_of_uid;
  for (const TruthObject& object : episode.truth) {
    const bool side_a = InLayoutA(object.state) && (object.observed_a || index.a_of_uid.count(object.uid) > 0);
    const bool side_b = InLayoutB(object.state) && (object.observed_b || index.b_of_uid.count(object.uid) > 0);
    if (!side_a && !side_b) continue;
    sides_of_uid.emplace(object.uid, std::make_pair(side_a, side_b));
    ++truth_tuples[static_cast<int>(ReidGroup::kAll)];
    ++truth_tuples[static_cast<int>(GroupOf(object.state))];
  }
  // A predicted tuple (x, y) is true when neither side is a false positive, its sides name one uid, and that
  // uid's ground-truth tuple has exactly its non-empty sides.
  const auto add_predicted = [&](int64_t x, int64_t y) {
    bool hit = x != -1 && y != -1 && (x == kNull || y == kNull || x == y);
    if (hit) {
      const auto it = sides_of_uid.find(x != kNull ? x : y);
      hit = it != sides_of_uid.end() && it->second == std::make_pair(x != kNull, y != kNull);
    }
    std::array<int, kNumReidGroups>& counts = hit ? true_positives : false_positives;
    ++counts[static_cast<int>(ReidGroup::kAll)];
    if (y >= 0) {
      ++counts[static_cast<int>(GroupOf(index.StateOf(y)))];
    } else if (x >= 0) {
      ++counts[static_cast<int>(GroupOf(index.StateOf(x)))];
    }
  };
  for (const auto& [i, j] : episode.match.pairs) add_predicted(episode.identity_a[i], episode.identity_b[j]);
  for (const int i : episode.match.unmatched_a) add_predicted(episode.identity_a[i], kNull);
  for (const int j : episode.match.unmatched_b) add_predicted(kNull, episode.identity_b[j]);
  for (const ReidGroup g : kAllGroups) {
    const double tp = true_positives[static_cast<int>(g)], fp = false_positives[static_cast<int>(g)];
    const double fn = truth_tuples[static_cast<int>(g)] - tp;
    metrics->at(ReidMetric::kJointAccuracy, g) = Ratio(tp, tp + fp + fn);
    metrics->at(ReidMetric::kJointPrecision, g) = Ratio(tp, tp + fp);
    metrics->at(ReidMetric::kJointRecall, g) = Ratio(tp, tp + fn);
  }
}

// Change-state accuracy over the B detections with a uid and the A detections of removed objects.
void StateMetrics(const ReidEpisode& episode, const EpisodeIndex& index, EpisodeMetrics* metrics) {
  const int num_a = static_cast<int>(episode.identity_a.size());
  const int num_b = static_cast<int>(episode.identity_b.size());
  std::vector<int> state_a, state_b;
  ChangeStates(episode.changes, num_a, num_b, &state_a, &state_b);
  GroupMean states;
  for (int j = 0; j < num_b; ++j) {
    const int64_t uid = episode.identity_b[j];
    if (uid >= 0) states.Add(index.StateOf(uid), state_b[j] == static_cast<int>(index.StateOf(uid)));
  }
  for (int i = 0; i < num_a; ++i) {
    const int64_t uid = episode.identity_a[i];
    if (uid >= 0 && index.StateOf(uid) == ObjectState::kRemoved) {
      states.Add(ObjectState::kRemoved, state_a[i] == static_cast<int>(ObjectState::kRemoved));
    }
  }
  states.Store(ReidMetric::kStateAccuracy, metrics);
}

}  // namespace

void IdentityOptions::Check() const {
  if (!(iou_threshold > 0.0 && iou_threshold <= 1.0)) {
    throw OptionsError("IdentityOptions.iou_threshold = " + std::to_string(iou_threshold) + ": must be in (0, 1]");
  }
}

std::vector<int64_t> AssignIdentities(const std::vector<Detection>& detections, const std::vector<IdentityTruth>& truth,
                                      const IdentityOptions& options) {
  options.Check();
  std::map<int64_t, size_t> seen;
  for (size_t g = 0; g < truth.size(); ++g) {
    const std::string where = "AssignIdentities: truth[" + std::to_string(g) + "]";
    if (!truth[g].box.IsValid()) throw InputError(where + ": invalid box (non-finite, or a size <= 0)");
    if (truth[g].uid < 0) throw InputError(where + ": uid " + std::to_string(truth[g].uid) + " is negative");
    const auto [it, inserted] = seen.emplace(truth[g].uid, g);
    if (!inserted) {
      throw InputError(where + ": uid " + std::to_string(truth[g].uid) + " also truth[" + std::to_string(it->second) +
                       "]");
    }
  }
  for (size_t d = 0; d < detections.size(); ++d) {
    if (!detections[d].box.IsValid()) {
      throw InputError("AssignIdentities: detections[" + std::to_string(d) +
                       "]: invalid box (non-finite, or a size <= 0)");
    }
  }
  // Eligible pairs cost -IoU and the others 0, so the least-cost assignment has the largest summed IoU over
  // its eligible pairs; its ineligible pairs are dropped.
  const Eigen::Index n = static_cast<Eigen::Index>(detections.size()), m = static_cast<Eigen::Index>(truth.size());
  Eigen::MatrixXd cost = Eigen::MatrixXd::Zero(n, m);
  for (Eigen::Index d = 0; d < n; ++d) {
    for (Eigen::Index g = 0; g < m; ++g) {
      if (options.require_same_label && detections[d].label != truth[g].label) continue;
      const double iou = BoxIoU3D(detections[d].box, truth[g].box);
      if (iou >= options.iou_threshold) cost(d, g) = -iou;
    }
  }
  const std::vector<int> assignment = SolveAssignment(cost);
  std::vector<int64_t> identities(detections.size(), -1);
  for (Eigen::Index d = 0; d < n; ++d) {
    if (assignment[d] >= 0 && cost(d, assignment[d]) < 0.0) identities[d] = truth[assignment[d]].uid;
  }
  return identities;
}

const char* ReidMetricName(ReidMetric metric) {
  switch (metric) {
    case ReidMetric::kRank1:
      return "rank@1";
    case ReidMetric::kRank5:
      return "rank@5";
    case ReidMetric::kMeanAveragePrecision:
      return "mAP";
    case ReidMetric::kMatchingAccuracy:
      return "acc";
    case ReidMetric::kJointAccuracy:
      return "joint_acc";
    case ReidMetric::kJointPrecision:
      return "joint_precision";
    case ReidMetric::kJointRecall:
      return "joint_recall";
    case ReidMetric::kStateAccuracy:
      return "state_acc";
    case ReidMetric::kAlignmentSuccess:
      return "align_ok";
    case ReidMetric::kYawErrorDeg:
      return "yaw_err_deg";
    case ReidMetric::kTranslationErrorM:
      return "trans_err_m";
  }
  return "unknown";
}

bool IsRate(ReidMetric metric) {
  return metric != ReidMetric::kYawErrorDeg && metric != ReidMetric::kTranslationErrorM;
}

const char* ReidGroupName(ReidGroup group) {
  switch (group) {
    case ReidGroup::kAll:
      return "all";
    case ReidGroup::kUnchanged:
      return ObjectStateName(ObjectState::kUnchanged);
    case ReidGroup::kMoved:
      return ObjectStateName(ObjectState::kMoved);
    case ReidGroup::kAdded:
      return ObjectStateName(ObjectState::kAdded);
    case ReidGroup::kRemoved:
      return ObjectStateName(ObjectState::kRemoved);
    case ReidGroup::kUnobserved:
      return ObjectStateName(ObjectState::kUnobserved);
  }
  return "unknown";
}

ReidGroup GroupOf(ObjectState state) {
  switch (state) {
    case ObjectState::kUnchanged:
      return ReidGroup::kUnchanged;
    case ObjectState::kMoved:
      return ReidGroup::kMoved;
    case ObjectState::kAdded:
      return ReidGroup::kAdded;
    case ObjectState::kRemoved:
      return ReidGroup::kRemoved;
    case ObjectState::kUnobserved:
      return ReidGroup::kUnobserved;
  }
  return ReidGroup::kAll;
}

EpisodeMetrics::EpisodeMetrics() {
  for (auto& row : values) row.fill(kNaN);
}

double& EpisodeMetrics::at(ReidMetric metric, ReidGroup group) {
  return values[static_cast<int>(metric)][static_cast<int>(group)];
}

double EpisodeMetrics::at(ReidMetric metric, ReidGroup group) const {
  return values[static_cast<int>(metric)][static_cast<int>(group)];
}

EpisodeMetrics EvaluateEpisode(const ReidEpisode& episode) {
  const EpisodeIndex index = IndexEpisode(episode);
  EpisodeMetrics metrics;
  QueryMetrics(episode, index, &metrics);
  JointMetrics(episode, index, &metrics);
  if (!episode.changes.empty()) StateMetrics(episode, index, &metrics);
  if (episode.alignment) {
    const AlignmentResult& alignment = *episode.alignment;
    metrics.at(ReidMetric::kAlignmentSuccess, ReidGroup::kAll) = alignment.ok ? 1.0 : 0.0;
    if (alignment.ok) {
      const TransformError error = CompareTransforms(alignment.b_from_a, episode.true_b_from_a);
      metrics.at(ReidMetric::kYawErrorDeg, ReidGroup::kAll) = error.yaw_rad * kRadiansToDegrees;
      metrics.at(ReidMetric::kTranslationErrorM, ReidGroup::kAll) = error.translation_m;
    }
  }
  return metrics;
}

std::vector<ReidColumn> MatchingTableColumns() {
  std::vector<ReidColumn> columns;
  for (const ReidGroup group : {ReidGroup::kAll, ReidGroup::kMoved}) {
    for (const ReidMetric metric :
         {ReidMetric::kRank1, ReidMetric::kRank5, ReidMetric::kMeanAveragePrecision, ReidMetric::kMatchingAccuracy}) {
      columns.push_back({metric, group});
    }
  }
  columns.push_back({ReidMetric::kMatchingAccuracy, ReidGroup::kAdded});
  for (const ReidMetric metric :
       {ReidMetric::kRank1, ReidMetric::kRank5, ReidMetric::kMeanAveragePrecision, ReidMetric::kMatchingAccuracy}) {
    columns.push_back({metric, ReidGroup::kUnchanged});
  }
  return columns;
}

std::vector<ReidColumn> JointTableColumns() {
  std::vector<ReidColumn> columns;
  for (const ReidGroup group : {ReidGroup::kAll, ReidGroup::kMoved, ReidGroup::kAdded, ReidGroup::kUnchanged}) {
    for (const ReidMetric metric :
         {ReidMetric::kJointAccuracy, ReidMetric::kJointPrecision, ReidMetric::kJointRecall}) {
      columns.push_back({metric, group});
    }
  }
  return columns;
}

void ReidAccumulator::Add(const EpisodeMetrics& episode) { episodes_.push_back(episode); }

MeanStderr ReidAccumulator::Get(ReidMetric metric, ReidGroup group) const {
  MeanStderr result;
  double sum = 0.0;
  for (const EpisodeMetrics& episode : episodes_) {
    const double value = episode.at(metric, group);
    if (std::isnan(value)) continue;
    sum += value;
    ++result.count;
  }
  if (result.count == 0) return result;
  result.mean = sum / result.count;
  if (result.count < 2) return result;
  double squares = 0.0;
  for (const EpisodeMetrics& episode : episodes_) {
    const double value = episode.at(metric, group);
    if (!std::isnan(value)) squares += (value - result.mean) * (value - result.mean);
  }
  result.standard_error = std::sqrt(squares / (result.count - 1)) / std::sqrt(static_cast<double>(result.count));
  return result;
}

std::string ReidAccumulator::BriefReport(const std::string& title) const {
  constexpr size_t kNameWidth = 17, kCellWidth = 18;
  std::ostringstream report;
  report << title << ": " << num_episodes()
         << " episodes (mean ± standard error over episodes; rates in %, errors in degrees and metres)\n";
  // One line of the table, without trailing spaces.
  const auto line = [&report](std::string text) {
    text.erase(text.find_last_not_of(' ') + 1);
    report << text << "\n";
  };
  std::string header = Pad("metric", kNameWidth);
  for (const ReidGroup group : kAllGroups) header += Pad(ReidGroupName(group), kCellWidth);
  line(header);
  for (int m = 0; m < kNumReidMetrics; ++m) {
    const ReidMetric metric = static_cast<ReidMetric>(m);
    std::string row = Pad(ReidMetricName(metric), kNameWidth);
    for (const ReidGroup group : kAllGroups) row += Pad(FormatCell(metric, Get(metric, group)), kCellWidth);
    line(row);
  }
  return report.str();
}

std::string ReidAccumulator::MarkdownHeader(const std::vector<ReidColumn>& columns) {
  std::string header = "| matcher |", separator = "|---|";
  for (const ReidColumn& column : columns) {
    header += std::string(" ") + ReidMetricName(column.metric) + " " + ReidGroupName(column.group) + " |";
    separator += "---:|";
  }
  return header + "\n" + separator + "\n";
}

std::string ReidAccumulator::MarkdownRow(const std::string& label, const std::vector<ReidColumn>& columns) const {
  if (label.find_first_of("|\n\r") != std::string::npos) {
    throw InputError("ReidAccumulator::MarkdownRow: label '" + label + "' has a '|' or a line break");
  }
  std::string row = "| " + label + " |";
  for (const ReidColumn& column : columns)
    row += " " + FormatCell(column.metric, Get(column.metric, column.group)) + " |";
  return row + "\n";
}

std::string ReidAccumulator::CsvHeader() { return "label,metric,group,mean,standard_error,episodes\n"; }

std::string ReidAccumulator::CsvRows(const std::string& label) const {
  if (label.find_first_of(",\"\n\r") != std::string::npos) {
    throw InputError("ReidAccumulator::CsvRows: label '" + label + "' has a comma, a quote or a line break");
  }
  std::string rows;
  for (int m = 0; m < kNumReidMetrics; ++m) {
    const ReidMetric metric = static_cast<ReidMetric>(m);
    for (const ReidGroup group : kAllGroups) {
      const MeanStderr value = Get(metric, group);
      if (value.count == 0) continue;
      char numbers[96];
      if (std::isnan(value.standard_error)) {
        std::snprintf(numbers, sizeof(numbers), "%.9g,,%d", value.mean, value.count);
      } else {
        std::snprintf(numbers, sizeof(numbers), "%.9g,%.9g,%d", value.mean, value.standard_error, value.count);
      }
      rows += label + "," + ReidMetricName(metric) + "," + ReidGroupName(group) + "," + numbers + "\n";
    }
  }
  return rows;
}

}  // namespace smnet::match
