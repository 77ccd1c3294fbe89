// Seeded sampling helpers shared by the procedural generators: uniform draws and HSV colours (seed mixing
// is common/random.h).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

#include "common/point_cloud.h"
#include "common/random.h"

namespace smnet::sim {

using Rng = std::mt19937_64;

// A uniform draw in [lo, hi).
inline double Uniform(Rng& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
inline double Uniform(Rng* rng, double lo, double hi) { return Uniform(*rng, lo, hi); }
// A uniform integer in [lo, hi].
inline int UniformInt(Rng& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }
// True with probability p.
inline bool Chance(Rng& rng, double p) { return Uniform(rng, 0.0, 1.0) < p; }

// The colour of hue `h` degrees, saturation `s` and value `v` in [0, 1].
inline Rgb Hsv(double h, double s, double v) {
  h = std::fmod(h, 360.0);
  if (h < 0.0) h += 360.0;
  const double c = v * s, x = c * (1.0 - std::abs(std::fmod(h / 60.0, 2.0) - 1.0)), m = v - c;
  const int sector = static_cast<int>(h / 60.0) % 6;
  const double r[6] = {c, x, 0, 0, x, c}, g[6] = {x, c, c, x, 0, 0}, b[6] = {0, 0, x, c, c, x};
  auto q = [](double t) { return static_cast<uint8_t>(std::clamp(std::lround(t * 255.0), 0L, 255L)); };
  return Rgb(q(r[sector] + m), q(g[sector] + m), q(b[sector] + m));
}

}  // namespace smnet::sim
