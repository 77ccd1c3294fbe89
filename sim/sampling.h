// Seeded sampling helpers shared by the procedural generators: uniform draws, seed mixing, HSV colours.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

#include "common/point_cloud.h"

namespace smnet::sim {

using Rng = std::mt19937_64;

// A uniform draw in [lo, hi).
inline double Uniform(Rng& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
inline double Uniform(Rng* rng, double lo, double hi) { return Uniform(*rng, lo, hi); }
// A uniform integer in [lo, hi].
inline int UniformInt(Rng& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }
// True with probability p.
inline bool Chance(Rng& rng, double p) { return Uniform(rng, 0.0, 1.0) < p; }

// SplitMix64: a full-avalanche mix, so nearby inputs (seeds, indices) give unrelated streams.
inline uint64_t Mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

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
