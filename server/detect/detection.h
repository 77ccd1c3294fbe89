// One detected object as the detector reports it and the evaluation and the object map consume it.
// Torch-free, so that the server and the evaluation include it without LibTorch.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include "common/box3.h"

namespace smnet::detect {

struct Detection {
  // The oriented box in the frame of the cloud it was detected in, metres.
  Box3 box;
  // Index of the most probable class in the detector's class list.
  int label = 0;
  // Confidence in (0, 1]: the objectness probability of the proposal.
  double score = 0.0;
  // Probability of each class (softmax of the semantic head), in class-list order; may be empty for
  // detections read from another detector's output (then the label has probability 1).
  std::vector<float> class_probabilities;
  // Re-identification descriptor (paper 4.1): the mean PointNet++ feature of the seeds that voted for
  // this proposal, 256 values for the shipped model; empty when not computed.
  std::vector<float> descriptor;
  // Scored below the detector's threshold but at least DetectorOptions::candidate_min_score: not an object,
  // only what may complete a pair in the change step (ObjectMap::candidates).
  bool candidate = false;
};

// `detections` without its candidates (Detection::candidate): the objects, in their order.
inline std::vector<Detection> WithoutCandidates(std::vector<Detection> detections) {
  detections.erase(std::remove_if(detections.begin(), detections.end(), [](const Detection& d) { return d.candidate; }),
                   detections.end());
  return detections;
}

}  // namespace smnet::detect
