// Seeded synthetic inputs for tests and benchmarks: the same arguments give the same data.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

#include "common/box3.h"
#include "common/point_cloud.h"

namespace smnet::testing {

// A coloured scan of a furnished room, `num_points` points in metres: floor, four walls (x in [0, 8],
// y in [0, 6], z in [0, 2.7]) and a few boxes of furniture (top and sides), sampled uniformly by area
// with 3 mm (one sigma) Gaussian noise per axis. Each surface has its own colour, varied per point by a
// stripe texture and noise. Deterministic in (`num_points`, `seed`).
PointCloud MakeIndoorCloud(size_t num_points, uint32_t seed);

// A paper-size tour: a 3 x 3 grid of MakeIndoorCloud(points_per_room, seed) rooms side by side, 24 x 18 m,
// 9 * points_per_room points.
PointCloud MakeGridTourCloud(size_t points_per_room, uint32_t seed);

// Walls (each a segment in plan view, 2 m high) and a floor at z = 0 over the cells of [lo, hi] where
// `has_floor(x, y)`, sampled every `spacing` metres; walls coloured (200, 200, 190), the floor (120, 100, 80).
PointCloud MakeWalledCloud(const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& walls,
                           const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
                           const std::function<bool(double x, double y)>& has_floor, double spacing);

// An L-shaped flat in plan view, its frame's metres: an 8 x 4 m hall (x in [0, 8], y in [0, 4]) with a
// 3 x 3 m wing (x in [0, 3], y in [4, 7]) and a 2.5 m partition at x = 3 (MakeWalledCloud, every 5 cm). `with_wing` false leaves the wing out, as a tour that
// never entered it would.
PointCloud MakeFlatCloud(bool with_wing = true);

// Adds the surface of `box` (faces other than the bottom), one point every `spacing` metres, in `color`.
void AddBoxSurface(const Box3& box, double spacing, const Rgb& color, PointCloud* cloud);

// Two tours of the flat (MakeFlatCloud, with_wing_b for the second) in the flat's frame, in which a 0.6 m
// cube painted (200, 60, 30) stands at (2, 3) in the first and at (6.5, 3) in the second; two grey cubes
// that both hold, at (1.5, 1) and (5, 1), tell the flat's ends apart for registration.
struct MovedCubeFlat {
  Box3 from, to;
  PointCloud cloud_a, cloud_b;
};
MovedCubeFlat MakeMovedCubeFlat(bool with_wing_b);

}  // namespace smnet::testing
