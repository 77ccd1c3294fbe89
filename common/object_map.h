// The objects found in one tour of an environment: boxes, labels, scores and re-identification descriptors.
#pragma once

#include <string>
#include <vector>

#include "common/box3.h"
#include "common/ids.h"

namespace smnet {

// Default descriptor length: the 256-d PointNet++ seed feature of the paper (section 4.1).
constexpr int kDefaultDescriptorDim = 256;

struct MapObject {
  // Identity across tours; invalid (0) until the server assigns one.
  ObjectUid uid;
  // Gravity-aligned box in the tour's frame.
  Box3 box;
  // Class name, as listed in configs/categories.yaml.
  std::string label;
  // Detection confidence in [0, 1].
  double score = 1.0;
  // Re-identification descriptor; its length is the owning map's descriptor_dim.
  std::vector<float> descriptor;
  // The detector's probability of each of its classes, in its class list's order, each in [0, 1]; empty
  // when unknown (the change step then pairs only objects of one label).
  std::vector<float> class_probabilities;
};

struct ObjectMap {
  EnvId env;
  TourId tour;
  // Length of every object's descriptor; 0 when the map carries none.
  int descriptor_dim = kDefaultDescriptorDim;
  std::vector<MapObject> objects;
  // The detector's weaker detections (below its score threshold, above DetectorOptions::candidate_min_score):
  // never objects of the map or of a report, only what may complete a pair in a later change step
  // (match::DetectChanges, step 6). Their uids stay 0.
  std::vector<MapObject> candidates;

  // Throws InputError naming the first object (or candidate) whose box is invalid, whose score is outside [0, 1],
  // whose label is empty, whose descriptor length differs from descriptor_dim or is non-finite, or one of
  // whose class probabilities is outside [0, 1].
  void Check() const;
};

}  // namespace smnet
