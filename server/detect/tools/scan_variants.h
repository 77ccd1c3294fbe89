// Variants of a generated tour that look like other people's scans (sparser or denser, tilted, offset,
// noisy, with stray points), applied to the cloud and its ground-truth boxes alike: the detector's
// robustness figures (smnet-eval detect --variant).
//
// Frames and units: the scene's frame, metres and degrees. A tilt turns the cloud about the x axis through
// its bounding-box centre; the boxes' centres turn with it and their headings are projected on the plane.
#pragma once

#include <cstdint>
#include <string>

#include "server/detect/detector_trainer.h"

namespace smnet::detect {

struct ScanVariant {
  // One point per cell of this edge (the voxel mean), metres; 0 keeps the cloud's spacing.
  double spacing = 0.0;
  // Rotation about the x axis, degrees, then about z, degrees.
  double tilt_degrees = 0.0;
  double yaw_degrees = 0.0;
  // Added to every z, metres.
  double floor_offset = 0.0;
  // Gaussian noise per axis, metres.
  double noise = 0.0;
  // Stray points added uniformly in the bounds widened by 1 m, as a fraction of the cloud's points.
  double outliers = 0.0;
  uint64_t seed = 1;

  // "name" for the unchanged cloud, else the fields set, as ParseScanVariant reads them.
  std::string Name() const;
};

// Reads "key=value,key=value" with keys spacing, tilt, yaw, floor, noise, outliers, seed ("" or "none" is
// the unchanged cloud). Throws InputError naming a bad key or value.
ScanVariant ParseScanVariant(const std::string& text);

// Applies `variant` to the scene's cloud, floor and boxes.
void ApplyScanVariant(const ScanVariant& variant, LabeledScene* scene);

}  // namespace smnet::detect
