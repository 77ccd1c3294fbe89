// Seed derivation shared by every seeded component: one generator stream per (seed, index) pair.
#pragma once

#include <cstdint>

namespace smnet {

// The golden-ratio increment of SplitMix64, for spreading indices before mixing.
constexpr uint64_t kGoldenGamma = 0x9E3779B97F4A7C15ull;

// SplitMix64: a full-avalanche mix, so nearby inputs (seeds, indices) give unrelated streams.
inline uint64_t Mix64(uint64_t x) {
  x += kGoldenGamma;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace smnet
