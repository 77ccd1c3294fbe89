// Dataset episodes as the detector's tools take them: each episode gives two labelled scenes (tours a and
// b), with the boxes of the objects that tour observed, in the tour's frame (floor at z = 0).
#pragma once

#include <string>
#include <vector>

#include "server/detect/detection_io.h"
#include "server/detect/detector_trainer.h"
#include "sim/episode.h"
#include "sim/episode_io.h"

namespace smnet::detect {

// The class names of configs/categories.yaml's catalog, in index order.
std::vector<std::string> CatalogClassNames(const std::string& categories_yaml);

// The two scenes of an episode, ids "<episode>/a" and "<episode>/b"; their clouds are the episode's (empty
// when it was read without clouds).
std::vector<LabeledScene> EpisodeScenes(const sim::Episode& episode);

// The scenes of the first `max_episodes` (0: all) episodes of `split`, read on `threads` threads (0: all
// cores) and logged as they load.
std::vector<LabeledScene> LoadSplitScenes(const sim::Dataset& dataset, sim::Split split, int max_episodes,
                                          bool load_clouds, int threads);

// The ground truth of `scenes` as a smnet.boxes set named by `class_names`.
TruthSet ToTruthSet(const std::vector<LabeledScene>& scenes, const std::vector<std::string>& class_names);

}  // namespace smnet::detect
