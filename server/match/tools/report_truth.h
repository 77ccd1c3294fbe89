// How a change report of an episode's two tours agrees with the episode's ground truth, object by object,
// as a user reads it: each object either tour observed is paired one to one with a report object by the
// 3D IoU of their places (the report's `before` box against the true place in A carried into B's frame by
// the true b_from_a, its `after` box against the true place in B), and is right when the reported state is
// its true state with every reported place on the true one, or "unobserved" when the other tour never saw
// its place. Report objects paired with no observed object are phantoms, each with its cause. The demo
// prints it, the server's tests check it, and `smnet-eval changes` sums it over a split.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/object_state.h"
#include "proto/messages.h"
#include "sim/episode.h"

namespace smnet::match {

// Why a report object is paired with no observed object, from its places' best IoU with any true place
// (before and after, against the object's places in A and in B, every object of the episode).
enum class PhantomCause {
  kNotPhantom,
  // It lies on an observed object (IoU min_iou or more) that another report object is paired with: one
  // object reported twice, most often a move reported as removed at its old place and added at its new one.
  kSecondReport,
  // It lies on an object that neither tour observed enough for the truth to count it.
  kUnobservedObject,
  // It overlaps a true object by less than min_iou: a box off its object.
  kMisplaced,
  // It overlaps no true object: a false detection.
  kOnNothing,
};
constexpr int kNumPhantomCauses = 5;
// "second report", "unobserved object", "misplaced", "on nothing" ("not a phantom" for kNotPhantom).
const char* PhantomCauseName(PhantomCause cause);

struct ReportAgreement {
  struct Row {
    int64_t truth_uid = 0;
    std::string label;
    ObjectState truth = ObjectState::kUnchanged;
    // Whether "unobserved" is a right answer: the object was observed in one tour only and the other tour
    // never saw its place (from the episode's place-seen flags; never for episodes written without them).
    bool unobserved_right = false;
    // The paired report object; found is false when none overlaps enough.
    bool found = false;
    uint64_t uid = 0;
    ObjectState reported = ObjectState::kUnchanged;
    double confidence = 0.0;
    // IoU of the report's before / after box with the true place in A / in B; -1 when either is absent.
    double iou_before = -1.0;
    double iou_after = -1.0;
    bool agrees = false;
  };
  // One per observed ground-truth object, in episode order.
  std::vector<Row> rows;
  // Per report object, in report order: its state, confidence and whether it is right (a phantom is wrong).
  struct Reported {
    ObjectState state = ObjectState::kUnchanged;
    double confidence = 0.0;
    bool right = false;
    PhantomCause cause = PhantomCause::kNotPhantom;
    bool phantom() const { return cause != PhantomCause::kNotPhantom; }
  };
  std::vector<Reported> reported;

  int num_agree() const;
  int num_phantoms() const;
  // Agreeing rows over all rows (0 when there are none).
  double Fraction() const;
  // Agreeing rows over rows of each true state, indexed by ObjectState (the unobserved entry: over rows for
  // which unobserved is right); NaN for a state with no row.
  std::array<double, kNumObjectStates> FractionByState() const;
  // The rows side by side (truth, report), then the agreement overall and per state.
  std::string Table() const;
};

// Pairs each ground-truth object observed in either tour with a report object, one to one by the Hungarian
// method on the sum of the IoUs of their places, keeping pairs where a place has IoU at least `min_iou`.
ReportAgreement CompareReportWithTruth(const proto::ChangeReport& report, const sim::Episode& episode,
                                       double min_iou = 0.25);

// Agreements summed over episodes: object-level change accuracy, each state's precision (of the report
// objects in that state, the right ones) and recall (of the objects of that true state, the right ones),
// phantoms, and a reliability table of the reported confidences.
class ChangeScore {
 public:
  void Add(const ReportAgreement& agreement);

  int episodes() const { return episodes_; }
  int64_t objects() const { return rows_; }
  double Accuracy() const;
  // NaN for a state with nothing to count.
  double Precision(ObjectState state) const;
  double Recall(ObjectState state) const;
  // Phantoms over all report objects.
  double PhantomFraction() const;
  // Report objects of one cause (kNotPhantom: the paired ones) in one reported state.
  int64_t Phantoms(PhantomCause cause, ObjectState reported) const {
    return phantom_causes_[static_cast<size_t>(cause)][static_cast<size_t>(reported)];
  }
  // Per confidence decile [k/10, (k+1)/10): report objects and the right ones among them.
  const std::array<int64_t, 10>& confidence_counts() const { return bin_total_; }
  const std::array<int64_t, 10>& confidence_right() const { return bin_right_; }
  // The sum of the confidences in each decile.
  const std::array<double, 10>& confidence_sums() const { return bin_confidence_; }
  // The mean of |confidence - accuracy| over the deciles, weighted by their report objects.
  double CalibrationError() const;
  // The mean of (confidence - right)^2 over the report objects (right = 1 or 0; phantoms are wrong): a proper
  // score, which unlike the calibration error also rewards confidences that tell right from wrong apart.
  double BrierScore() const;
  // Observed objects by true state (row; kUnobserved: those the other tour never saw) and reported state
  // (column, ObjectState order), the last column counting those no report object overlaps.
  int64_t Confusion(ObjectState truth, int reported_column) const {
    return confusion_[static_cast<size_t>(truth)][static_cast<size_t>(reported_column)];
  }
  static constexpr int kNotReportedColumn = kNumObjectStates;

  std::string Markdown(const std::string& title) const;
  std::string Json() const;

 private:
  int episodes_ = 0;
  int64_t rows_ = 0, right_ = 0, reported_ = 0;
  std::array<int64_t, kNumObjectStates> truth_total_{}, truth_right_{}, reported_total_{}, reported_right_{};
  std::array<int64_t, 10> bin_total_{}, bin_right_{};
  std::array<double, 10> bin_confidence_{};
  double squared_error_ = 0.0;
  std::array<std::array<int64_t, kNumObjectStates + 1>, kNumObjectStates> confusion_{};
  std::array<std::array<int64_t, kNumObjectStates>, kNumPhantomCauses> phantom_causes_{};
};

}  // namespace smnet::match
