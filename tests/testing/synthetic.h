// Seeded synthetic inputs for tests and benchmarks: the same arguments give the same data.
#pragma once

#include <cstddef>
#include <cstdint>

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

}  // namespace smnet::testing
