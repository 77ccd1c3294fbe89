// What changed between two tours, per object (beyond the paper, which stops at re-identification). The
// change step, in this order:
//   1. align: the objects propose b_from_a (AlignMatchedObjects over a first match of all objects) and the
//      tours' static structure verifies the proposal or replaces it (TourRegistration::Align); without a
//      verified alignment, no place is compared and every object is unobserved;
//   2. look: every object of A at its place in B, every object of B at its place in A (LookAtPlace);
//   3. pair in place: detections of A and B that overlap after the alignment (PairInPlace) are unchanged;
//   4. sort the rest: an object whose surface the other tour still holds is unchanged (the other tour's
//      detector missed it), or dropped as a likely false detection on static structure
//      (ChangeOptions::drop_single_static); one whose place the other tour never saw is set aside as unobserved;
//      the others left their place (A) or appeared (B);
//   5. re-identify only those that left against those that appeared (the learned matcher, one to one among
//      those whose labels, sizes and colours agree, then against what the other tour has where this tour
//      never looked): a pair is moved (or unchanged when it barely moved);
//   6. complete a pair with the other tour's candidates (weaker detections at places this tour saw empty);
//      the rest are removed (A), added (B) or unobserved.
// Every change carries the basis it was decided on and a confidence calibrated per basis and detection
// score (ChangeConfidence).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "common/box3.h"
#include "common/object_state.h"
#include "common/options.h"
#include "common/rigid_transform.h"
#include "server/match/alignment.h"
#include "server/match/matching.h"
#include "server/match/object_evidence.h"
#include "server/match/tour_geometry.h"
#include "server/match/tour_registration.h"

namespace smnet::match {

// What decided an object's change; each has its own calibrated confidence.
enum class ChangeBasis : uint8_t {
  // Detected in both tours at the same place after the alignment.
  kInPlace,
  // Detected in one tour; the other tour holds its surface at its place.
  kStillThere,
  // The other tour never saw its place.
  kNotSeen,
  // Left its place in A and re-identified among what appeared in B.
  kReidentified,
  // Left its place and no object that appeared is it (removed), or appeared and is no object that left (added).
  kGone,
  kAppeared,
  // The tours could not be aligned.
  kUnaligned,
};
constexpr int kNumChangeBases = 7;
// "in place", "still there", "not seen", "re-identified", "gone", "appeared", "unaligned".
const char* ChangeBasisName(ChangeBasis basis);
// Its options key: the name with underscores for spaces and no hyphen ("in_place", "reidentified").
std::string ChangeBasisKey(ChangeBasis basis);

// The probability that a change is right, per basis and band of detection score: the fraction of right
// changes of that basis and band on the validation split (smnet-eval changes --split val prints them), so
// that changes reported with confidence 0.9 are right about 9 times in 10. A change's score is its
// detection's, the lower of the two for a pair: on val a detection below 0.95 is a false one about half
// the time, one above 0.98 about one time in five.
struct ChangeConfidence {
  // Ascending edges in (0, 1) of the score bands: band k holds scores from edge k-1 (inclusive) to edge k.
  std::vector<double> score_edges;
  // Per basis, one value per band (score_edges.size() + 1), each in [0, 1].
  std::array<std::vector<double>, kNumChangeBases> by_basis = {{{0.5}, {0.5}, {0.5}, {0.5}, {0.5}, {0.5}, {0.5}}};

  // The band of `score`.
  int Band(double score) const;
  double Of(ChangeBasis basis, double score) const;
  // Throws OptionsError naming the field that is out of range or of the wrong length.
  void Check() const;
};
// Reads score_edges and, per basis name (spaces as underscores: in_place, still_there, ...), its list of
// values, one per band.
void ReadOptions(const OptionsNode& node, ChangeConfidence* options);

struct ChangeOptions {
  // A re-identified pair is moved when its displacement after alignment is longer than this, metres (3D),
  // else unchanged. Half the generator's least move of 1 m (LayoutOptions::min_move_distance), several
  // times the centre error of a detection plus the residual of the alignment (about 0.1 m together).
  double moved_threshold_m = 0.5;
  // PairInPlace pairs an A and a B detection when A's box, carried into B's frame, overlaps B's by at least
  // this 3D IoU, or when they share a label and their centres are within in_place_distance_m in plan view.
  double static_pair_iou = 0.25;
  double in_place_distance_m = 0.3;
  // Re-identified pairs must share a label (the detector's labels are right for 88% of the objects), or
  // one of the two detections gives the other's label at least reid_other_label_probability (its class
  // probabilities; 0 never): the detector's confusions, such as lotion and supplement or couch and bed,
  // split a move into a removal and an addition. On the calibration split 0.1 made 0.602 -> 0.609 of the
  // objects right, on a fresh homes val split 0.666 -> 0.675 (models/matchers.md).
  bool reid_same_label = true;
  double reid_other_label_probability = 0.1;
  // The objects that left A and those that appeared in B are paired one to one (the Hungarian method on
  // the matcher's scores) where a pair's score reaches reid_min_score, in the matcher's scale (3D-SMNet
  // and Sinkhorn: the assignment probability, 0 to 1; H-L2: minus the descriptor distance), no extent of
  // one box (footprint sides sorted, height) is more than reid_max_size_ratio times the other's, and the
  // mean colours of their points agree (LooksAgree).
  // Colours are compared as chromaticity and brightness, because a tour's exposure drifts by up to
  // +-0.35 stops and its white balance by 6% (the realistic sensor, sim/sensor.h), which moves a mean RGB
  // by 40 units and more but keeps its chromaticity: the chromaticities (RGB over its sum) differ by at
  // most reid_max_chroma_distance, and neither brightness (the sum) exceeds the other by more than
  // reid_max_brightness_ratio. Measured on a fresh homes val split (models/matchers.md): with the true
  // boxes 0 / 1.3 / 0.06 / 1.6 give an object-level accuracy of 0.887 where an RGB distance of 40 gave
  // 0.862 (0.820 with reid_min_score 0.1); with the shipped detector 0.630 where it gave 0.621 (0.608).
  // With H-L2, whose scores are negative, give a negative reid_min_score.
  double reid_min_score = 0.0;
  // Then, under the same tests, what is still left of A against B's objects whose place A never saw, and
  // A's objects whose place B never saw against what still appeared in B: an object moved into (or out of)
  // a place that the other tour did not see. On a fresh homes val split this made 3 more of the 80 moved
  // objects right and changed no other object's answer (models/matchers.md).
  bool reid_not_seen = true;
  double reid_max_size_ratio = 1.3;
  double reid_max_chroma_distance = 0.06;
  double reid_max_brightness_ratio = 1.6;
  // A pair whose matcher score reaches reid_sure_score (in its scale) passes wider tests: both ratios raised
  // to reid_sure_widening and the chroma distance multiplied by it (1: no widening; 2: sizes within 1.69,
  // brightnesses within 2.56, chromaticities within 0.12). A detector's box of a small object takes in some
  // of what it stands on, which differs between two places. On the calibration split 0.9 / 2 made 0.614 ->
  // 0.622 of the objects right; through the server 0.669 -> 0.682 on val 9302, 0.664 -> 0.664 on test 9303
  // and 0.612 -> 0.619 on test 9305 (models/matchers.md).
  double reid_sure_score = 0.9;
  double reid_sure_widening = 2.0;
  // A detection of one tour only whose surface the other tour holds is dropped (neither reported nor kept in
  // the map) rather than called unchanged: on val 73 of 95 such detections were false detections on static
  // furniture and walls, 10 were objects the other tour's detector missed (models/matchers.md).
  bool drop_single_static = true;
  // Step 6: a candidate (a weaker detection, never reported alone) completes a pair with an object of the
  // other tour that left or appeared and is still unpaired, when the other tour saw the candidate's place
  // empty, the tests above pass and the matcher's score reaches candidate_min_match_score (in its scale):
  // a moved object that one tour's detector saw only weakly. On the calibration split / a fresh homes val
  // split, candidates from 0.5 made 0.612 -> 0.614 / 0.698 -> 0.704 of the objects right at 0.3, 0.605 /
  // 0.711 at 0 (models/matchers.md).
  bool pair_candidates = true;
  double candidate_min_match_score = 0.3;
  EvidenceOptions evidence;
  ChangeConfidence confidence;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};
// Reads each field above under its own name, and the mappings evidence and confidence.
void ReadOptions(const OptionsNode& node, ChangeOptions* options);

struct ObjectChange {
  // The object's index in map A and in map B; -1 when it is not in that map (for example removed: no B;
  // still there but missed by B's detector: no B either). An index past the tour's detections names its
  // candidate (DetectChanges) at index minus the detections' count, one that completed a pair.
  int index_a = -1;
  int index_b = -1;
  ObjectState state = ObjectState::kUnchanged;
  ChangeBasis basis = ChangeBasis::kInPlace;
  // For a pair, box_b.center - b_from_a * box_a.center, in B's frame, metres; zero otherwise.
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();
  // The detection score the confidence was read at: the object's, or the lower of a pair's (0 to 1).
  double score = 0.0;
  // The calibrated probability that the state (and the pairing) is right, 0 to 1.
  double confidence = 0.0;
};

// The matched pairs of `match` classified after the alignment `b_from_a`: one change per pair (unchanged
// or moved by ChangeOptions::moved_threshold_m) in its order, then the unmatched objects of A (removed) and
// of B (added). The paper's change-state metric scores this on every detection (reid_metrics.h); the
// server's step is DetectChanges. Throws InputError when `match` is not valid for the boxes.
std::vector<ObjectChange> ClassifyChanges(const std::vector<Box3>& boxes_a, const std::vector<Box3>& boxes_b,
                                          const MatchResult& match, const Yaw3d& b_from_a,
                                          const ChangeOptions& options);

// Pairs (index in A, index in B) of detections at the same place after `b_from_a` (ChangeOptions), taken
// greedily: by IoU, highest first, then by plan-view distance, nearest first; each index at most once.
std::vector<std::pair<int, int>> PairInPlace(const std::vector<Detection>& a, const std::vector<Detection>& b,
                                             const Yaw3d& b_from_a, const ChangeOptions& options);

// The change step's matcher: scores and assignment of the objects it is given (step 1: all of them; step 5:
// those that left against those that appeared).
using Reidentifier = std::function<MatchResult(const std::vector<Detection>& a, const std::vector<Detection>& b)>;

// The options of the whole step; `geometry` is how the caller builds the tours' TourGeometry.
struct ChangeStepOptions {
  TourGeometryOptions geometry;
  AlignmentOptions alignment;
  TourRegistrationOptions registration;
  ChangeOptions change;
  void Check() const;
};

struct TourChanges {
  // The objects' proposal (step 1), and its verification on the structure.
  AlignmentResult objects_alignment;
  TourRegistrationResult registration;
  bool aligned = false;
  // A's frame to B's; identity when !aligned.
  Yaw3d b_from_a;
  // Step 2 per object of A and of B; empty when !aligned.
  std::vector<PlaceEvidence> evidence_a;
  std::vector<PlaceEvidence> evidence_b;
  // One per object: every index of A and of B appears exactly once here or in the dropped lists.
  std::vector<ObjectChange> changes;
  // Detections dropped by ChangeOptions::drop_single_static, ascending.
  std::vector<int> dropped_a;
  std::vector<int> dropped_b;
};

// The change step of tour B against tour A: `a` and `b` are the detections (A's frame, B's frame), and
// `geometry_a` / `geometry_b` the tours' clouds (nullptr when unknown: then nothing can be verified and
// the tours are not aligned). `candidates_a` / `candidates_b` are the tours' weaker detections, each in
// its tour's frame, which only step 6 uses: a change names one at an index past its tour's detections.
// Throws InputError when the matcher's results do not fit its inputs, OptionsError for bad options.
TourChanges DetectChanges(const std::vector<Detection>& a, const std::vector<Detection>& b,
                          const Reidentifier& reidentify, const TourGeometry* geometry_a,
                          const TourGeometry* geometry_b, const ChangeStepOptions& options,
                          const std::vector<Detection>& candidates_a = {},
                          const std::vector<Detection>& candidates_b = {});

}  // namespace smnet::match
