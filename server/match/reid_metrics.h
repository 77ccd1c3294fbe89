// Re-identification metrics of the paper's section 5 per episode and over episodes, with the alignment
// and change-state metrics of this layer; each as mean +- standard error over episodes, over all objects
// and per ground-truth state (the paper's super-categories). Torch-free.
//
// Per episode, the inputs are the detections of tours A and B, each given a ground-truth identity (a uid,
// or -1 for a false positive) by AssignIdentities, the matcher's MatchResult over them and the ground truth
// of the episode's objects. "Counterpart" below means: the detection of the other tour with the same uid.
//
// rank@k (CMC) and mAP (query to gallery): the queries are the B detections with a uid that has a
//   counterpart among A's detections; the gallery is all of A's detections (false positives included),
//   ranked by descending score in the query's column of MatchResult::scores, ties in ascending A index.
//   rank@k is the fraction of queries whose counterpart is among the first k; mAP is the mean over the
//   queries of the average precision of the ranking, which with one relevant item is 1 / its rank.
// Matching accuracy (one match per object): over the B detections with a uid (B false positives are not
//   objects of layout B and are not counted; the joint metrics below count them), the fraction that are
//   correct: paired with their counterpart when they have one, left unmatched when they have none (added
//   objects, and objects whose A detection is missing).
// Joint detection and re-identification (tuples): a ground-truth object has side A when it is in layout A
//   and tour A observed it (or detected it), side B likewise, and gives the tuple (uid, uid) with both sides,
//   (uid, null) with side A only, (null, uid) with side B only, none with neither. The predicted tuples are
//   (identity of A, identity of B) of each pair, (identity, null) of each unmatched A detection and (null,
//   identity) of each unmatched B detection. TP = predicted tuples equal to a ground-truth tuple (never one
//   with a false-positive detection), FP = the other predicted tuples, FN = the ground-truth tuples not
//   predicted; accuracy = TP / (TP + FP + FN), precision = TP / (TP + FP), recall = TP / (TP + FN).
// Change-state accuracy: the fraction of detections whose predicted state (ObjectChange of ClassifyChanges)
//   is their ground-truth state, over the B detections with a uid (states unchanged, moved, added) and the A
//   detections of removed objects (an object in both layouts is counted once, on the B side); a detection
//   predicted unobserved is wrong, since the ground truth always says what happened.
// Alignment: success is 1 when AlignmentResult::ok else 0; the yaw error (degrees) and translation error
//   (metres) of CompareTransforms against the generator's b_from_a over the successful episodes.
//
// Groups: a value over all objects, and per ground-truth state of the object it is about: of the query
// (rank@k, mAP: unchanged or moved), of the B detection (matching accuracy, unchanged / moved / added), of
// the detection counted (change states), of the tuple (joint metrics: a ground-truth tuple's object's state;
// a predicted tuple's B identity, or its A identity when B is null or a false positive; a tuple of false
// positives only is in no group). The alignment metrics have only the "all" group. A value with nothing to
// be computed over (no query, no tuple, no object of that state) is NaN and left out of the mean; so is
// every value of the unobserved group, since no ground-truth object is unobserved.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "common/box3.h"
#include "common/rigid_transform.h"
#include "server/match/alignment.h"
#include "server/match/change_states.h"
#include "server/match/matching.h"

namespace smnet::match {

struct IdentityOptions {
  // A detection may take a ground-truth object's uid when their rotated 3D IoU is at least this.
  double iou_threshold = 0.25;
  // Whether the detection's label must also equal the object's (the paper matches on 3D IoU alone).
  bool require_same_label = false;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};

// A ground-truth object's box (in the frame of the detections it is compared with), class and uid.
struct IdentityTruth {
  Box3 box;
  int label = 0;
  int64_t uid = 0;
};

// The ground-truth identity of each detection: the uid of the object it is assigned to, or -1 (a false
// positive). One-to-one, by the Hungarian method: among the eligible (detection, object) pairs (IoU >=
// iou_threshold, same label when required) the assignment of largest summed IoU. Hungarian rather than
// greedy by score, because it finds the best overlap for all at once whatever the order of the detections,
// and their scores (all near 1 after the paper's 0.99 confidence threshold) hardly order them. Throws
// InputError for an invalid box, a negative or repeated uid; OptionsError for bad options.
std::vector<int64_t> AssignIdentities(const std::vector<Detection>& detections, const std::vector<IdentityTruth>& truth,
                                      const IdentityOptions& options);

// Ground truth of one object of the episode. It is in layout A unless added, in layout B unless removed;
// its state is never unobserved.
struct TruthObject {
  int64_t uid = 0;
  ObjectState state = ObjectState::kUnchanged;
  // Whether each tour observed it (the generator's observed flags; false when not in that layout).
  bool observed_a = false;
  bool observed_b = false;
};

struct ReidEpisode {
  // The ground-truth objects (distinct uids >= 0).
  std::vector<TruthObject> truth;
  // The identity of each detection of tour A and of tour B: the uid of an object in that layout, or -1 for
  // a false positive; a uid appears at most once per tour.
  std::vector<int64_t> identity_a;
  std::vector<int64_t> identity_b;
  // The matcher's result over those detections ([identity_a.size(), identity_b.size()] scores).
  MatchResult match;
  // The change of every detection (ClassifyChanges over the same detections and match); when empty the
  // change-state accuracy is not computed.
  std::vector<ObjectChange> changes;
  // The estimated alignment and the generator's b_from_a; without an alignment its metrics are not computed.
  std::optional<AlignmentResult> alignment;
  Yaw3d true_b_from_a;
};

enum class ReidMetric : uint8_t {
  kRank1,
  kRank5,
  kMeanAveragePrecision,
  kMatchingAccuracy,
  kJointAccuracy,
  kJointPrecision,
  kJointRecall,
  kStateAccuracy,
  kAlignmentSuccess,
  kYawErrorDeg,
  kTranslationErrorM,
};
constexpr int kNumReidMetrics = 11;
// "rank@1", "rank@5", "mAP", "acc", "joint_acc", "joint_precision", "joint_recall", "state_acc",
// "align_ok", "yaw_err_deg", "trans_err_m".
const char* ReidMetricName(ReidMetric metric);
// True for the fractions in [0, 1] (shown in percent), false for the errors in degrees and metres.
bool IsRate(ReidMetric metric);

// "all", then one group per object state in the order of ObjectState.
enum class ReidGroup : uint8_t { kAll, kUnchanged, kMoved, kAdded, kRemoved, kUnobserved };
constexpr int kNumReidGroups = 1 + kNumObjectStates;
// "all", then the state names.
const char* ReidGroupName(ReidGroup group);
ReidGroup GroupOf(ObjectState state);

// The metrics of one episode, each over all objects and per group; NaN where undefined.
struct EpisodeMetrics {
  std::array<std::array<double, kNumReidGroups>, kNumReidMetrics> values;

  EpisodeMetrics();
  double& at(ReidMetric metric, ReidGroup group);
  double at(ReidMetric metric, ReidGroup group) const;
};

// The metrics of one episode as defined at the top of this file. Throws InputError, naming what is wrong,
// for a repeated or negative truth uid, an unobserved truth state, an object observed by a tour of a layout
// it is not in, an identity that is neither -1 nor the uid of an object of that layout or that repeats, a
// MatchResult that is not valid for the detections, or changes that do not give every detection exactly
// one state consistent with its side (pairs unchanged or moved, A alone removed or unobserved, B alone
// added or unobserved).
EpisodeMetrics EvaluateEpisode(const ReidEpisode& episode);

// A metric over episodes: the mean of its defined per-episode values and the standard error of that mean,
// sample standard deviation / sqrt(count); mean NaN without values, standard error NaN with fewer than 2.
struct MeanStderr {
  double mean = std::numeric_limits<double>::quiet_NaN();
  double standard_error = std::numeric_limits<double>::quiet_NaN();
  int count = 0;
};

// A column of a results table.
struct ReidColumn {
  ReidMetric metric;
  ReidGroup group;
};
// The paper's per-state matching table: rank@1, rank@5, mAP, acc for all, moved and unchanged; acc for added.
std::vector<ReidColumn> MatchingTableColumns();
// The paper's joint table: joint accuracy, precision and recall for all, moved, added and unchanged.
std::vector<ReidColumn> JointTableColumns();

class ReidAccumulator {
 public:
  void Add(const EpisodeMetrics& episode);

  int num_episodes() const { return static_cast<int>(episodes_.size()); }
  MeanStderr Get(ReidMetric metric, ReidGroup group) const;

  // A table of every metric (rows) by group (columns), "mean ± standard error", rates in percent, "-"
  // where undefined, under a line naming `title` and the number of episodes.
  std::string BriefReport(const std::string& title) const;
  // Markdown table lines: the header and separator for `columns`, then one row per accumulator (for
  // example per matcher), "| label | 42.32 ± 0.12 | ... |", rates in percent with 2 decimals, errors with 3.
  static std::string MarkdownHeader(const std::vector<ReidColumn>& columns);
  std::string MarkdownRow(const std::string& label, const std::vector<ReidColumn>& columns) const;
  // CSV in long form: the header "label,metric,group,mean,standard_error,episodes", and one line per metric
  // and group with at least one value (rates as fractions; an undefined standard error is empty). Throws
  // InputError for a label with a comma, a quote or a line break.
  static std::string CsvHeader();
  std::string CsvRows(const std::string& label) const;

 private:
  std::vector<EpisodeMetrics> episodes_;
};

}  // namespace smnet::match
