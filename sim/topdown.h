// Top-down pictures of an episode as the paper draws them: both layouts' clouds from above, the
// trajectories in blue, boxes coloured by state (added red, removed orange, moved green, unchanged blue).
#pragma once

#include <string>

#include "sim/episode.h"

namespace smnet::sim {

struct TopdownOptions {
  // Image scale, pixels per metre.
  double pixels_per_metre = 30.0;
  // Margin around the clouds, metres.
  double margin = 1.0;
  void Check() const;
};

// Writes a PNG with layout A on the left and layout B on the right; throws InputError naming the path.
void WriteTopdownPng(const Episode& episode, const std::string& path, const TopdownOptions& options = {});

}  // namespace smnet::sim
