// The learned matchers of the paper behind the Matcher interface (matching.h), LibTorch behind a pimpl:
// H-1L, H-2L, H-3L (descriptors mapped by a 1-3 layer network trained with a triplet loss, then the
// Hungarian method on L2), Sinkhorn (one learned dustbin score) and 3D-SMNet (attention dustbins), the last
// two decoded by mutual best match above a threshold. Their training and their model file.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "server/match/matcher_net_options.h"
#include "server/match/matching.h"

namespace smnet {
class OptionsNode;
}  // namespace smnet

namespace smnet::match {

// The kinds of learned matcher and the names the paper's tables give them.
// "h1l", "h2l", "h3l" -> "H-1L", "H-2L", "H-3L"; "sinkhorn" -> "Sinkhorn"; "smnet" -> "3D-SMNet".
std::string LearnedMatcherName(const std::string& kind);

struct LearnedMatcherOptions {
  std::string kind = "smnet";
  // Descriptor length (the detector's seed features: 256).
  int descriptor_dim = 256;
  // Widths of the H-nL projection's layers (ReLU between); its depth must match the kind's n.
  std::vector<int> projection = {256};
  // The optimal-transport matchers' network (its kind follows `kind`).
  MatcherNetOptions net;
  // Mutual best matches are kept when their probability exceeds this (Sinkhorn and 3D-SMNet).
  double match_threshold = 0.2;

  void Check() const;
};

// One training or evaluation episode: the object maps of tours A and B (detections with descriptors) and
// which of them are the same object (from ground-truth identities).
struct MatchEpisode {
  std::string id;
  std::vector<Detection> a, b;
  std::vector<std::pair<int, int>> pairs;  // (index in a, index in b)
  std::vector<int> unmatched_a, unmatched_b;
};

struct MatcherTrainerOptions {
  LearnedMatcherOptions matcher;
  // Triplet kinds (paper: 50 epochs, batch 64 triplets, lr 1.5e-2, margin 1.0); optimal-transport kinds
  // (paper: Adam, lr 5e-3, batch 8 episodes).
  int epochs = 50;
  int batch_size = 64;
  double learning_rate = 1.5e-2;
  double triplet_margin = 1.0;
  int threads = 0;
  std::string device = "cpu";
  uint64_t seed = 2024;

  // The paper's settings for `kind` (epochs, batch, learning rate); other fields keep their defaults.
  static MatcherTrainerOptions ForKind(const std::string& kind);
  void Check() const;
};

// Reads a `matcher` section: kind, descriptor_dim, projection, net (MatcherNetOptions fields),
// match_threshold, and for training epochs, batch_size, learning_rate, triplet_margin, threads, device, seed.
void ReadOptions(const OptionsNode& node, MatcherTrainerOptions* options);

struct MatcherTrainingSummary {
  std::vector<double> epoch_loss;  // mean training loss of each epoch
  double seconds = 0.0;
  std::string BriefReport() const;
};

// Trains a matcher on `train` and writes its model file to `path`. Throws InputError for episodes whose
// descriptors do not have options.matcher.descriptor_dim values or whose pairs are out of range.
MatcherTrainingSummary TrainMatcher(const std::vector<MatchEpisode>& train, const MatcherTrainerOptions& options,
                                    const std::string& path);

class LearnedMatcher : public Matcher {
 public:
  // Loads a model file written by TrainMatcher; InputError naming the file when it is not one.
  explicit LearnedMatcher(const std::string& path);
  ~LearnedMatcher() override;
  LearnedMatcher(LearnedMatcher&&) noexcept;
  LearnedMatcher& operator=(LearnedMatcher&&) noexcept;

  // Scores: -L2 distance of the projected descriptors (H-nL), or the assignment probabilities P_ij
  // (Sinkhorn, 3D-SMNet).
  MatchResult Match(const std::vector<Detection>& a, const std::vector<Detection>& b) const override;
  // Match with another threshold on the mutual best matches' probability (Sinkhorn, 3D-SMNet; the
  // H-nL kinds have none and ignore it), for precision-recall curves.
  MatchResult MatchWithThreshold(const std::vector<Detection>& a, const std::vector<Detection>& b, double threshold) const;
  // True for the kinds with dustbins, whose threshold decides what stays unmatched.
  bool HasThreshold() const;
  std::string name() const override;
  const LearnedMatcherOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A matcher from its name: "h-l2", "h-m=METRIC.json" (H-M with that metric file) or a learned matcher's
// model file; InputError naming the file when it is not one.
std::unique_ptr<Matcher> MakeMatcher(const std::string& spec);

}  // namespace smnet::match
