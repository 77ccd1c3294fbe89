// Egocentric tours (paper section 3.2): candidate locations at least 1 m from obstacles, greedy
// next-closest-at-least-2-m selection, shortest paths between them, discrete agent actions.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "sim/navigation.h"

namespace smnet {
class OptionsNode;
}

namespace smnet::sim {

struct TourOptions {
  int num_candidates = 1000;
  // Least distance from a candidate location to any obstacle, metres.
  double min_clearance = 1.0;
  // The next location is the closest candidate at least this far; a visited one removes candidates within it, metres.
  double min_hop = 2.0;
  // Least clearance of the walked path, metres (lower than min_clearance so doorways pass).
  double path_clearance = 0.35;
  // Agent actions: forward step in metres and turn increments in degrees (uniform per turn in [min, max]).
  double step_forward = 0.25;
  double turn_min_degrees = 10.0;
  double turn_max_degrees = 15.0;
  // A tour stops after this many steps (poses) even if candidates remain.
  int max_steps = 3000;
  // Throws OptionsError naming the field; min_clearance must be >= path_clearance + step_forward
  // so that the last two steps onto a stop stay clear, min_hop >= step_forward and
  // turn_min_degrees <= turn_max_degrees.
  void Check() const;
};
void ReadOptions(const OptionsNode& node, TourOptions* options);

// One agent pose per step: position on the floor (x, y) and heading (radians about +z from +x).
struct AgentPose {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  double heading = 0.0;
};

struct Tour {
  // Consecutive poses differ by one action: a forward step of step_forward along the heading, or a
  // turn of at most turn_max_degrees in place.
  std::vector<AgentPose> poses;
  // Indices into `poses` of the visited candidate locations (cell centres), the start first; the
  // agent stands exactly on each.
  std::vector<size_t> stops;
};

// Plans a tour on `nav`: a full look-around in place at a random candidate, then legs to the next
// closest candidate along line-of-sight-smoothed shortest paths (clearance >= path_clearance), the
// agent turning to face each next position before stepping. Only the candidates of the connected
// part of the floor (at path_clearance) holding the most of them are used: the planner could not
// reach the others from there. Deterministic in the rng state. Throws Error when no floor cell has
// min_clearance.
Tour PlanTour(const NavigationMap& nav, const TourOptions& options, std::mt19937_64* rng);

}  // namespace smnet::sim
