// The sampling and grouping operations of PointNet++ on CPU (the reference code has them only in CUDA).
// Points are xyz float triples, row-major, metres; index outputs are int32 into the given arrays.
// Non-finite coordinates are the caller's concern: results are then unspecified, but indices stay in range.
#pragma once

#include <cstdint>
#include <vector>

namespace smnet::detect {

// Indices of `num_samples` points of xyz[n][3] picked by furthest point sampling from point `start`:
// each next pick is the point farthest from all picks so far (ties: lowest index). num_samples <= n.
// Unlike the CUDA kernel, points within 3 cm of the origin are candidates too.
std::vector<int32_t> FurthestPointSample(const float* xyz, int n, int num_samples, int start = 0);

// For each of the m centres, the indices of the first `k` points (in index order) of xyz[n][3] within
// `radius` metres, padded with the first one found, as the reference CUDA op does; a centre with no
// point in range gets its nearest point repeated. Writes out[m][k]. Uses a uniform grid, not O(n m).
// In range means squared distance < radius^2 (strict, as the reference): a point exactly at `radius`
// is out.
void BallQuery(const float* xyz, int n, const float* centres, int m, float radius, int k, int32_t* out);

// Gathers features[c][n] at idx[m][k] into out[c][m][k].
void GroupPoints(const float* features, int c, int n, const int32_t* idx, int m, int k, float* out);

// For each of the n `unknown` points, the three nearest of the m `known` points: idx[n][3] and
// squared distances dist2[n][3], nearest first, equal distances by lower index (m >= 3).
void ThreeNearest(const float* unknown, int n, const float* known, int m, int32_t* idx, float* dist2);

// Inverse-distance weights of ThreeNearest's result (1 / (d + 1e-8), normalised to sum 1), weight[n][3].
void ThreeInterpolationWeights(const float* dist2, int n, float* weight);

// Interpolates features[c][m] of the known points to out[c][n] with idx[n][3] and weight[n][3].
void ThreeInterpolate(const float* features, int c, int m, const int32_t* idx, const float* weight, int n,
                      float* out);

}  // namespace smnet::detect
