// Dataset episodes as the matcher's tools take them: the object maps the detector produced for both tours
// (a smnet.detections file from `smnet-detect --dataset`), ground-truth identities given to the detections
// by 3D IoU with the generator's boxes, the true pairs, and the truth the re-ID metrics need.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "server/detect/detection_io.h"
#include "server/match/learned_matchers.h"
#include "server/match/reid_metrics.h"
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

// Matches every episode with `matcher`, aligns the tours on the matched centroids, classifies the changes
// and scores the result.
ReidAccumulator EvaluateMatcher(const Matcher& matcher, const MatchData& data, const AlignmentOptions& alignment,
                                const ChangeOptions& changes);

// The GTmatch oracle: the same, with the true pairs of the detected objects as the matcher's result
// (scores 1 for a true pair, 0 otherwise).
ReidAccumulator EvaluateGroundTruthMatches(const MatchData& data, const AlignmentOptions& alignment,
                                           const ChangeOptions& changes);

}  // namespace smnet::match
