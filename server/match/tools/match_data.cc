#include "server/match/tools/match_data.h"

#include <algorithm>
#include <map>
#include <memory>

#include <spdlog/spdlog.h>

#include "common/error.h"
#include "server/match/alignment.h"
#include "server/match/change_states.h"

namespace smnet::match {

MatchData LoadMatchData(const sim::Dataset& dataset, sim::Split split, const detect::DetectionSet& maps,
                        int max_episodes, const IdentityOptions& identity) {
  std::map<std::string, const detect::DetectionScene*> scenes;
  for (const detect::DetectionScene& scene : maps.scenes) scenes[scene.id] = &scene;
  std::vector<sim::ManifestEntry> entries = dataset.Episodes(split);
  if (max_episodes > 0 && entries.size() > static_cast<size_t>(max_episodes)) entries.resize(static_cast<size_t>(max_episodes));
  MatchData data;
  for (const sim::ManifestEntry& entry : entries) {
    const auto a = scenes.find(entry.id + "/a"), b = scenes.find(entry.id + "/b");
    if (a == scenes.end() || b == scenes.end()) {
      throw InputError("object maps lack the tours of episode " + entry.id + ": run smnet-detect --dataset on its split");
    }
    const sim::Episode episode = dataset.Load(entry.id, /*load_clouds=*/false);
    std::vector<IdentityTruth> truth_a, truth_b;
    ReidEpisode reid;
    for (const sim::ObjectTruth& object : episode.objects) {
      if (object.in_a) truth_a.push_back({object.box_a, object.category, object.uid});
      if (object.in_b) truth_b.push_back({object.box_b, object.category, object.uid});
      reid.truth.push_back(
          {object.uid, object.state, object.in_a && object.observed_a, object.in_b && object.observed_b});
    }
    MatchEpisode match;
    match.id = entry.id;
    match.a = a->second->detections;
    match.b = b->second->detections;
    reid.identity_a = AssignIdentities(match.a, truth_a, identity);
    reid.identity_b = AssignIdentities(match.b, truth_b, identity);
    reid.true_b_from_a = episode.b_from_a;
    std::map<int64_t, int> b_of_uid;
    for (size_t j = 0; j < reid.identity_b.size(); ++j) {
      if (reid.identity_b[j] >= 0) b_of_uid[reid.identity_b[j]] = static_cast<int>(j);
    }
    std::vector<char> b_matched(match.b.size(), 0);
    for (size_t i = 0; i < reid.identity_a.size(); ++i) {
      const auto j = reid.identity_a[i] >= 0 ? b_of_uid.find(reid.identity_a[i]) : b_of_uid.end();
      if (j == b_of_uid.end()) {
        match.unmatched_a.push_back(static_cast<int>(i));
      } else {
        match.pairs.emplace_back(static_cast<int>(i), j->second);
        b_matched[static_cast<size_t>(j->second)] = 1;
      }
    }
    for (size_t j = 0; j < match.b.size(); ++j) {
      if (!b_matched[j]) match.unmatched_b.push_back(static_cast<int>(j));
    }
    data.episodes.push_back(std::move(match));
    data.reid.push_back(std::move(reid));
  }
  return data;
}

namespace {

int CountTruePairs(const MatchResult& match, const MatchEpisode& episode) {
  int count = 0;
  for (const auto& pair : match.pairs) count += std::count(episode.pairs.begin(), episode.pairs.end(), pair) > 0;
  return count;
}

// Scores every episode with the match `match_of(e)` gives it.
ReidAccumulator Evaluate(const MatchData& data, const std::function<MatchResult(size_t)>& match_of,
                         const ChangeStep& step) {
  ReidAccumulator accumulator;
  for (size_t e = 0; e < data.episodes.size(); ++e) {
    const MatchEpisode& episode = data.episodes[e];
    ReidEpisode reid = data.reid[e];
    reid.match = match_of(e);
    std::vector<Box3> boxes_a, boxes_b;
    for (const Detection& d : episode.a) boxes_a.push_back(d.box);
    for (const Detection& d : episode.b) boxes_b.push_back(d.box);
    const AlignmentResult alignment = AlignMatchedObjects(episode.a, episode.b, reid.match, step.alignment);
    spdlog::debug("{}: {} of {} true pairs matched; {}", episode.id, CountTruePairs(reid.match, episode),
                  episode.pairs.size(), alignment.BriefReport());
    reid.changes = ClassifyChanges(boxes_a, boxes_b, reid.match, alignment.b_from_a, step.change);
    reid.alignment = alignment;
    accumulator.Add(EvaluateEpisode(reid));
  }
  return accumulator;
}

}  // namespace

ReidAccumulator EvaluateMatcher(const Matcher& matcher, const MatchData& data, const ChangeStep& step) {
  return Evaluate(
      data, [&](size_t e) { return matcher.Match(data.episodes[e].a, data.episodes[e].b); }, step);
}

ReidAccumulator EvaluateGroundTruthMatches(const MatchData& data, const ChangeStep& step) {
  return Evaluate(
      data,
      [&](size_t e) {
        const MatchEpisode& episode = data.episodes[e];
        Eigen::MatrixXd scores = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(episode.a.size()),
                                                       static_cast<Eigen::Index>(episode.b.size()));
        for (const auto& [i, j] : episode.pairs) scores(i, j) = 1.0;
        return MakeMatchResult(std::move(scores), episode.pairs);
      },
      step);
}

}  // namespace smnet::match
