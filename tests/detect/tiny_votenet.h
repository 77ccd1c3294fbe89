// A VoteNet small enough for tests to train for hundreds of steps: 256 input centroids, 3 classes,
// 64-d seed features.
#pragma once

#include "server/detect/votenet_options.h"

namespace smnet::detect {

inline VoteNetOptions TinyVoteNetOptions() {
  VoteNetOptions options;
  options.sa = {{
      {256, 0.3, 16, {16, 16, 32}, true},
      {128, 0.5, 16, {32, 32, 64}, true},
      {64, 0.9, 8, {32, 32, 64}, true},
      {32, 1.4, 8, {32, 32, 64}, true},
  }};
  options.fp1_mlp = {64, 64};
  options.fp2_mlp = {64, 64};
  options.num_proposals = 32;
  options.proposal_mlp = {32, 32, 32};
  options.mean_sizes = {{0.6, 0.4, 0.8}, {0.5, 0.5, 0.5}, {1.0, 0.6, 0.4}};
  return options;
}

}  // namespace smnet::detect
