// How the server's change report of an episode's two tours agrees with the episode's ground truth: each
// object the tours observed, paired one to one with a report object by 3D IoU of their places in tour B's
// frame, and whether the reported state is the true one. The demo prints it; the server's tests check it.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/object_state.h"
#include "proto/messages.h"
#include "sim/episode.h"

namespace smnet::match {

struct ReportAgreement {
  struct Row {
    int64_t truth_uid = 0;
    std::string label;
    ObjectState truth = ObjectState::kUnchanged;
    // The paired report object; found is false when none overlaps enough.
    bool found = false;
    uint64_t uid = 0;
    ObjectState reported = ObjectState::kUnchanged;
    double iou = 0.0;
    bool agrees = false;
  };
  // One per observed ground-truth object, in episode order.
  std::vector<Row> rows;
  // Report objects no ground-truth object was paired with (false detections).
  int unpaired_report_objects = 0;

  int num_agree() const;
  // Agreeing rows over all rows (0 when there are none).
  double Fraction() const;
  // Agreeing rows over rows of each true state, indexed by ObjectState; NaN for a state with no row (always
  // for unobserved, which is no truth state).
  std::array<double, kNumObjectStates> FractionByState() const;
  // The rows side by side (truth, report), then the agreement overall and per state.
  std::string Table() const;
};

// Pairs each ground-truth object observed in either tour with the report object (its `after` box, or
// `before` for a removed one) of highest 3D IoU with the object's place in B (box_b, or box_a carried by
// the true b_from_a for a removed object), one to one by the Hungarian method, keeping pairs with IoU at
// least `min_iou`.
ReportAgreement CompareReportWithTruth(const proto::ChangeReport& report, const sim::Episode& episode,
                                       double min_iou = 0.25);

}  // namespace smnet::match
