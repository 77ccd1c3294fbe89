// Dataset episodes as the matcher's tools take them: the object maps the detector produced for both tours
// (a smnet.detections file from `smnet-detect --dataset`), ground-truth identities given to the detections
// by 3D IoU with the generator's boxes, the true pairs, and the truth the re-ID metrics need.
#pragma once

#include <string>
#include <vector>

#include "server/detect/detection_io.h"
#include "server/match/learned_matchers.h"
#include "server/match/reid_metrics.h"
#include "server/match/change_states.h"
#include "sim/episode_io.h"

namespace smnet::match {

struct MatchData {
  // One per episode, in manifest order: the detections, true pairs and unmatched objects.
  std::vector<MatchEpisode> episodes;
  // The same episodes' truth and detection identities (match, changes and alignment left empty).
  std::vector<ReidEpisode> reid;
};

// The first `max_episodes` (0: all) episodes of `split` whose two tours `maps` holds ("<episode>/a" and
// "/b"). Throws InputError when an episode of the split is missing from the maps.
MatchData LoadMatchData(const sim::Dataset& dataset, sim::Split split, const detect::DetectionSet& maps,
                        int max_episodes, const IdentityOptions& identity);

// The paper's change states (reid_metrics.h) as the tables score them: the objects' alignment of the
// matcher's pairs (AlignMatchedObjects), then every pair classified (ClassifyChanges). The product's own
// change step, with the tours' clouds, is scored by `smnet-eval changes` (change_eval.h).
struct ChangeStep {
  AlignmentOptions alignment;
  ChangeOptions change;
};

// Matches every episode with `matcher`, runs the change step and scores the result.
ReidAccumulator EvaluateMatcher(const Matcher& matcher, const MatchData& data, const ChangeStep& step);

// The GTmatch oracle: the same, with the true pairs of the detected objects as the matcher's result
// (scores 1 for a true pair, 0 otherwise).
ReidAccumulator EvaluateGroundTruthMatches(const MatchData& data, const ChangeStep& step);

}  // namespace smnet::match
