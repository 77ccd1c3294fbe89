#include "server/detect/pointnet_ops.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <numeric>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "common/error.h"

namespace smnet::detect {
namespace {

constexpr float kInfinity = std::numeric_limits<float>::infinity();

// Centres, unknown points and channels per TBB task: enough work to outweigh the scheduling.
constexpr int kBallQueryGrain = 32;
constexpr int kThreeNearestGrain = 256;
constexpr size_t kGatherElementsPerTask = 1 << 15;

// Squared distance, summed x, y, z as the reference kernels do so that results match them bit for bit.
inline float Distance2(const float* a, const float* b) {
  const float dx = a[0] - b[0];
  const float dy = a[1] - b[1];
  const float dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

// Per-axis bounds of the finite coordinates of a cloud (0 on an axis with none).
struct Bounds {
  double lo[3] = {0.0, 0.0, 0.0};
  double hi[3] = {0.0, 0.0, 0.0};
};

Bounds ComputeBounds(const float* xyz, int n) {
  Bounds bounds;
  for (int a = 0; a < 3; ++a) {
    double lo = std::numeric_limits<double>::infinity();
    double hi = -lo;
    for (int i = 0; i < n; ++i) {
      const float v = xyz[3 * static_cast<size_t>(i) + a];
      if (!std::isfinite(v)) continue;
      lo = std::min(lo, static_cast<double>(v));
      hi = std::max(hi, static_cast<double>(v));
    }
    if (lo <= hi) {
      bounds.lo[a] = lo;
      bounds.hi[a] = hi;
    }
  }
  return bounds;
}

// Inserts two zero bits above each of the low 10 bits of v, for a 30-bit Morton code.
uint32_t SpreadBits(uint32_t v) {
  v &= 0x3ff;
  v = (v | (v << 16)) & 0x030000ff;
  v = (v | (v << 8)) & 0x0300f00f;
  v = (v | (v << 4)) & 0x030c30c3;
  v = (v | (v << 2)) & 0x09249249;
  return v;
}

// The indices of xyz[n][3] sorted by Morton code on a cubic 1024^3 grid over the box of the finite
// coordinates (radix sort, linear time): nearby points end up nearby in the order.
std::vector<int32_t> MortonOrder(const float* xyz, int n) {
  const Bounds bounds = ComputeBounds(xyz, n);
  double extent = 0.0;
  for (int a = 0; a < 3; ++a) extent = std::max(extent, bounds.hi[a] - bounds.lo[a]);
  const double scale = extent > 0.0 ? 1023.0 / extent : 0.0;
  std::vector<uint32_t> code(n, 0);
  for (int i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      // Non-finite coordinates clamp into the grid like the rest.
      double f = (xyz[3 * static_cast<size_t>(i) + a] - bounds.lo[a]) * scale;
      if (!(f >= 0.0)) f = 0.0;
      code[i] |= SpreadBits(static_cast<uint32_t>(std::min(f, 1023.0))) << a;
    }
  }
  std::vector<int32_t> order(n), sorted(n);
  std::iota(order.begin(), order.end(), 0);
  for (int shift = 0; shift < 30; shift += 10) {
    std::vector<int32_t> start(1025, 0);
    for (const int32_t i : order) ++start[((code[i] >> shift) & 1023) + 1];
    for (int b = 0; b < 1024; ++b) start[b + 1] += start[b];
    for (const int32_t i : order) sorted[start[(code[i] >> shift) & 1023]++] = i;
    order.swap(sorted);
  }
  return order;
}

// FPS keeps the points in Morton order, cut into leaves of kFpsLeafSize slots (the last one padded).
// A leaf whose box is no nearer to the new pick than the largest distance of its points to the earlier
// picks cannot change and is skipped: once the picks are dense, most of the cloud is. The box tests,
// leaf updates and maxima run on kFpsLanes-wide vectors (GCC and Clang vector extensions; 4 floats is
// one SSE2 register, the x86-64 baseline).
constexpr int kFpsLanes = 4;
constexpr int kFpsLeafSize = 128;
static_assert(kFpsLeafSize % kFpsLanes == 0, "leaves are whole vectors");
using FloatV = float __attribute__((vector_size(kFpsLanes * sizeof(float))));
using IntV = int32_t __attribute__((vector_size(kFpsLanes * sizeof(int32_t))));

struct FpsLeaves {
  // Per slot: coordinates, squared distance to the nearest pick so far and input index; padding slots
  // have min_d2 lowest() and index -1, so they never win.
  std::vector<float> x, y, z, min_d2;
  std::vector<int32_t> index;
  // Per leaf, padded to a multiple of kFpsLanes leaves with max_d2 lowest(): the box of its points,
  // their largest min_d2 and the lowest index that has it, or -1 until asked for since the last update.
  std::vector<float> lo_x, lo_y, lo_z, hi_x, hi_y, hi_z;
  std::vector<float> max_d2;
  std::vector<int32_t> arg;
};

// Cuts the Morton order into leaves; the layout changes the speed only, never the picks.
FpsLeaves BuildFpsLeaves(const float* xyz, int n) {
  const std::vector<int32_t> order = MortonOrder(xyz, n);
  FpsLeaves leaves;
  const int num_leaves = (n + kFpsLeafSize - 1) / kFpsLeafSize;
  const size_t num_slots = static_cast<size_t>(num_leaves) * kFpsLeafSize;
  leaves.x.assign(num_slots, 0.0f);
  leaves.y.assign(num_slots, 0.0f);
  leaves.z.assign(num_slots, 0.0f);
  leaves.min_d2.assign(num_slots, std::numeric_limits<float>::lowest());
  leaves.index.assign(num_slots, -1);
  const size_t num_leaf_slots = (num_leaves + kFpsLanes - 1) / kFpsLanes * kFpsLanes;
  for (auto* box : {&leaves.lo_x, &leaves.lo_y, &leaves.lo_z, &leaves.hi_x, &leaves.hi_y, &leaves.hi_z}) {
    box->assign(num_leaf_slots, 0.0f);
  }
  leaves.max_d2.assign(num_leaf_slots, std::numeric_limits<float>::lowest());
  leaves.arg.assign(num_leaf_slots, -1);
  for (int l = 0; l < num_leaves; ++l) {
    const int end = std::min(n, (l + 1) * kFpsLeafSize);
    float lo[3] = {kInfinity, kInfinity, kInfinity};
    float hi[3] = {-kInfinity, -kInfinity, -kInfinity};
    for (int slot = l * kFpsLeafSize; slot < end; ++slot) {
      const int32_t i = order[slot];
      const float* p = xyz + 3 * static_cast<size_t>(i);
      leaves.x[slot] = p[0];
      leaves.y[slot] = p[1];
      leaves.z[slot] = p[2];
      leaves.min_d2[slot] = kInfinity;
      leaves.index[slot] = i;
      // std::min and std::max keep their first argument against a NaN.
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], p[a]);
        hi[a] = std::max(hi[a], p[a]);
      }
    }
    leaves.lo_x[l] = lo[0];
    leaves.lo_y[l] = lo[1];
    leaves.lo_z[l] = lo[2];
    leaves.hi_x[l] = hi[0];
    leaves.hi_y[l] = hi[1];
    leaves.hi_z[l] = hi[2];
    leaves.max_d2[l] = kInfinity;
  }
  return leaves;
}

// The lowest index among the slots of leaf l whose min_d2 equals `value`.
int32_t LowestIndexAt(const FpsLeaves& leaves, int l, float value) {
  IntV lowest = IntV{} + std::numeric_limits<int32_t>::max();
  const IntV none = lowest;
  for (int i = l * kFpsLeafSize; i < (l + 1) * kFpsLeafSize; i += kFpsLanes) {
    FloatV vd;
    IntV vi;
    std::memcpy(&vd, leaves.min_d2.data() + i, sizeof(FloatV));
    std::memcpy(&vi, leaves.index.data() + i, sizeof(IntV));
    const IntV candidate = vd == value ? vi : none;
    lowest = candidate < lowest ? candidate : lowest;
  }
  int32_t result = lowest[0];
  for (int k = 1; k < kFpsLanes; ++k) result = std::min(result, lowest[k]);
  return result;
}

// Runs FPS steps 1..num_samples-1 on the leaves, picks[0] being the start.
void FpsSteps(const float* xyz, FpsLeaves* leaves, int num_samples, int32_t* picks) {
  const int num_leaf_slots = static_cast<int>(leaves->max_d2.size());
  const float* x = leaves->x.data();
  const float* y = leaves->y.data();
  const float* z = leaves->z.data();
  float* min_d2 = leaves->min_d2.data();
  float* max_d2 = leaves->max_d2.data();
  int32_t* arg = leaves->arg.data();
  const FloatV zero = {};
  const FloatV lowest = zero + std::numeric_limits<float>::lowest();
  std::vector<int32_t> stale(num_leaf_slots);
  for (int s = 1; s < num_samples; ++s) {
    const float* pick = xyz + 3 * static_cast<size_t>(picks[s - 1]);
    const float px = pick[0];
    const float py = pick[1];
    const float pz = pick[2];
    // A leaf is stale if the squared distance from the pick to its box is below its max_d2. That
    // distance is rounded as the points' own are, so it is a lower bound of theirs in float too.
    for (int l = 0; l < num_leaf_slots; l += kFpsLanes) {
      const auto gap = [l, &zero](const std::vector<float>& lo_axis, const std::vector<float>& hi_axis, float p) {
        FloatV lo, hi;
        std::memcpy(&lo, lo_axis.data() + l, sizeof(FloatV));
        std::memcpy(&hi, hi_axis.data() + l, sizeof(FloatV));
        const FloatV below = lo - p;
        const FloatV above = hi - p;
        return (below > zero ? below : zero) + (above < zero ? above : zero);
      };
      const FloatV gx = gap(leaves->lo_x, leaves->hi_x, px);
      const FloatV gy = gap(leaves->lo_y, leaves->hi_y, py);
      const FloatV gz = gap(leaves->lo_z, leaves->hi_z, pz);
      const FloatV bound2 = gx * gx + gy * gy + gz * gz;
      FloatV leaf_max;
      std::memcpy(&leaf_max, max_d2 + l, sizeof(FloatV));
      const IntV is_stale = bound2 < leaf_max;
      std::memcpy(stale.data() + l, &is_stale, sizeof(IntV));
    }
    for (int l = 0; l < num_leaf_slots; ++l) {
      if (!stale[l]) continue;
      FloatV lane_max = lowest;
      for (int i = l * kFpsLeafSize; i < (l + 1) * kFpsLeafSize; i += kFpsLanes) {
        FloatV vx, vy, vz, vd;
        std::memcpy(&vx, x + i, sizeof(FloatV));
        std::memcpy(&vy, y + i, sizeof(FloatV));
        std::memcpy(&vz, z + i, sizeof(FloatV));
        std::memcpy(&vd, min_d2 + i, sizeof(FloatV));
        const FloatV dx = vx - px;
        const FloatV dy = vy - py;
        const FloatV dz = vz - pz;
        const FloatV d2 = dx * dx + dy * dy + dz * dz;
        vd = d2 < vd ? d2 : vd;
        std::memcpy(min_d2 + i, &vd, sizeof(FloatV));
        lane_max = vd > lane_max ? vd : lane_max;
      }
      max_d2[l] = lane_max[0];
      for (int k = 1; k < kFpsLanes; ++k) max_d2[l] = std::max(max_d2[l], lane_max[k]);
      arg[l] = -1;
    }
    // The farthest point: the largest leaf maximum, then the lowest index among the leaves that reach
    // it. Real leaves hold a point at >= 0 > lowest().
    FloatV lane_best = lowest;
    for (int l = 0; l < num_leaf_slots; l += kFpsLanes) {
      FloatV leaf_max;
      std::memcpy(&leaf_max, max_d2 + l, sizeof(FloatV));
      lane_best = leaf_max > lane_best ? leaf_max : lane_best;
    }
    float best = lane_best[0];
    for (int k = 1; k < kFpsLanes; ++k) best = std::max(best, lane_best[k]);
    int32_t best_index = std::numeric_limits<int32_t>::max();
    for (int l = 0; l < num_leaf_slots; ++l) {
      if (max_d2[l] != best) continue;
      if (arg[l] < 0) arg[l] = LowestIndexAt(*leaves, l, best);
      best_index = std::min(best_index, arg[l]);
    }
    picks[s] = best_index;
  }
}

// Number of cells of edge `cell` over `bounds`, as a double so that it cannot overflow.
double NumCells(const Bounds& bounds, double cell) {
  double cells = 1.0;
  for (int a = 0; a < 3; ++a) cells *= std::floor((bounds.hi[a] - bounds.lo[a]) / cell) + 1.0;
  return cells;
}

// Cell edge for radius queries: the radius, doubled until the grid has at most 4 cells per point
// (plus a few), so that a tiny radius on a wide cloud cannot exhaust memory.
double CellForRadius(const Bounds& bounds, int n, double radius) {
  const double max_cells = 4.0 * n + 64.0;
  double cell = radius;
  while (NumCells(bounds, cell) > max_cells) cell *= 2.0;
  return cell;
}

// Cell edge for nearest-neighbour queries: about two points per cell over the bounding box, which
// usually finds the three nearest within the 27 cells around a query.
double CellForDensity(const Bounds& bounds, int n) {
  double extent = 0.0;
  for (int a = 0; a < 3; ++a) extent = std::max(extent, bounds.hi[a] - bounds.lo[a]);
  if (!(extent > 0.0)) return 1.0;
  const double target_cells = std::max(1.0, n / 2.0);
  double cell = extent;
  while (NumCells(bounds, cell * 0.8) <= target_cells) cell *= 0.8;
  return cell;
}

// The K nearest points found so far, ordered by (squared distance, index) as the reference's strict
// comparisons in index order give; `count` < K until K points were offered.
template <int K>
struct Neighbours {
  float d2[K] = {};
  int32_t index[K] = {};
  int count = 0;

  static bool Before(float da, int32_t ia, float db, int32_t ib) { return da < db || (da == db && ia < ib); }

  void Offer(float d, int32_t i) {
    if (count == K && !Before(d, i, d2[K - 1], index[K - 1])) return;
    // The slot that the new entry bubbles down from: the next free one, or the dropped K-th.
    int j = count < K ? count++ : K - 1;
    for (; j > 0 && Before(d, i, d2[j - 1], index[j - 1]); --j) {
      d2[j] = d2[j - 1];
      index[j] = index[j - 1];
    }
    d2[j] = d;
    index[j] = i;
  }
};

// A uniform grid of cubic cells over the bounding box of a cloud's finite coordinates. Points are
// sorted by cell (x fastest, then y, then z) and by index within a cell, and their coordinates are
// copied in that order, so that a run of cells along x is one contiguous scan.
class PointGrid {
 public:
  PointGrid(const float* xyz, int n, const Bounds& bounds, double cell) : cell_(cell), inv_cell_(1.0 / cell) {
    double max_abs = 0.0;
    int64_t num_cells = 1;
    for (int a = 0; a < 3; ++a) {
      origin_[a] = bounds.lo[a];
      dims_[a] = static_cast<int>(std::floor((bounds.hi[a] - bounds.lo[a]) * inv_cell_)) + 1;
      num_cells *= dims_[a];
      max_abs = std::max({max_abs, std::abs(bounds.lo[a]), std::abs(bounds.hi[a])});
    }
    // Bounds the double rounding of cell coordinates and face positions, in metres.
    slack_ = 1e-6 * cell_ + 1e-12 * max_abs;

    std::vector<int64_t> cell_of(n);
    cell_start_.assign(num_cells + 1, 0);
    for (int i = 0; i < n; ++i) {
      const float* p = xyz + 3 * static_cast<size_t>(i);
      cell_of[i] = Linear(CellOf(0, p[0]), CellOf(1, p[1]), CellOf(2, p[2]));
      ++cell_start_[cell_of[i] + 1];
    }
    for (int64_t c = 0; c < num_cells; ++c) cell_start_[c + 1] += cell_start_[c];
    // A counting sort in index order, so that each cell lists its points by increasing index.
    std::vector<int32_t> next(cell_start_.begin(), cell_start_.end() - 1);
    xyz_.resize(3 * static_cast<size_t>(n));
    index_.resize(n);
    for (int i = 0; i < n; ++i) {
      const int32_t slot = next[cell_of[i]]++;
      std::copy_n(xyz + 3 * static_cast<size_t>(i), 3, xyz_.data() + 3 * static_cast<size_t>(slot));
      index_[slot] = i;
    }
  }

  double slack() const { return slack_; }
  int32_t index(int32_t slot) const { return index_[slot]; }
  float Distance2To(const float* q, int32_t slot) const {
    return Distance2(q, xyz_.data() + 3 * static_cast<size_t>(slot));
  }

  // The cell holding coordinate v along `axis`, clamped into the grid; a NaN goes to cell 0.
  int CellOf(int axis, double v) const {
    const double f = (v - origin_[axis]) * inv_cell_;
    if (!(f >= 0.0)) return 0;
    if (f >= dims_[axis]) return dims_[axis] - 1;
    return static_cast<int>(f);
  }

  // Calls visit(slot) for the points of cells x0..x1 (inclusive) of row (y, z).
  template <typename Visit>
  void ForEachInRun(int x0, int x1, int y, int z, Visit&& visit) const {
    const int64_t row = Linear(0, y, z);
    const int32_t end = cell_start_[row + x1 + 1];
    for (int32_t slot = cell_start_[row + x0]; slot < end; ++slot) visit(slot);
  }

  // The K nearest points to q (K <= number of points), searching shells of cells around q's cell
  // until no unvisited cell can hold a point nearer than (or as near as) the K-th found.
  template <int K>
  void Nearest(const float* q, Neighbours<K>* found) const {
    const int c[3] = {CellOf(0, q[0]), CellOf(1, q[1]), CellOf(2, q[2])};
    const auto offer = [&](int32_t slot) { found->Offer(Distance2To(q, slot), index_[slot]); };
    for (int s = 0;; ++s) {
      VisitShell(c, s, offer);
      bool covered = true;
      double bound = std::numeric_limits<double>::infinity();
      for (int a = 0; a < 3; ++a) {
        if (c[a] - s > 0) {
          covered = false;
          bound = std::min(bound, q[a] - (origin_[a] + (c[a] - s) * cell_));
        }
        if (c[a] + s < dims_[a] - 1) {
          covered = false;
          bound = std::min(bound, origin_[a] + (c[a] + s + 1) * cell_ - q[a]);
        }
      }
      if (covered) return;
      // Unvisited points are at least `reach` away; the margins cover float rounding of their squared
      // distances, and tiny reaches (where floats lose relative precision) never stop the search.
      const double reach = bound - slack_;
      if (found->count == K && reach > 1e-15 && found->d2[K - 1] < reach * reach * (1.0 - 1e-6)) return;
    }
  }

 private:
  int64_t Linear(int x, int y, int z) const {
    return (static_cast<int64_t>(z) * dims_[1] + y) * dims_[0] + x;
  }

  // Calls visit(slot) for the points of the cells at Chebyshev distance exactly s from cell c.
  template <typename Visit>
  void VisitShell(const int* c, int s, Visit&& visit) const {
    const int x0 = std::max(c[0] - s, 0);
    const int x1 = std::min(c[0] + s, dims_[0] - 1);
    for (int z = std::max(c[2] - s, 0); z <= std::min(c[2] + s, dims_[2] - 1); ++z) {
      for (int y = std::max(c[1] - s, 0); y <= std::min(c[1] + s, dims_[1] - 1); ++y) {
        if (std::abs(z - c[2]) == s || std::abs(y - c[1]) == s) {
          ForEachInRun(x0, x1, y, z, visit);
        } else {
          if (c[0] - s >= 0) ForEachInRun(c[0] - s, c[0] - s, y, z, visit);
          if (c[0] + s < dims_[0]) ForEachInRun(c[0] + s, c[0] + s, y, z, visit);
        }
      }
    }
  }

  double origin_[3];
  int dims_[3];
  double cell_;
  double inv_cell_;
  double slack_;
  std::vector<int32_t> cell_start_;  // first slot of each cell, num_cells + 1 entries
  std::vector<float> xyz_;           // coordinates by slot
  std::vector<int32_t> index_;       // input index by slot
};

}  // namespace

std::vector<int32_t> FurthestPointSample(const float* xyz, int n, int num_samples, int start) {
  SMNET_CHECK(num_samples >= 0 && num_samples <= n);
  if (num_samples == 0) return {};
  SMNET_CHECK(xyz != nullptr);
  SMNET_CHECK(start >= 0 && start < n);
  FpsLeaves leaves = BuildFpsLeaves(xyz, n);
  std::vector<int32_t> picks(num_samples);
  picks[0] = start;
  FpsSteps(xyz, &leaves, num_samples, picks.data());
  return picks;
}

void BallQuery(const float* xyz, int n, const float* centres, int m, float radius, int k, int32_t* out) {
  SMNET_CHECK(n >= 1 && m >= 0 && k >= 1);
  SMNET_CHECK(std::isfinite(radius) && radius > 0.0f);
  SMNET_CHECK(xyz != nullptr);
  if (m == 0) return;
  SMNET_CHECK(centres != nullptr && out != nullptr);
  const Bounds bounds = ComputeBounds(xyz, n);
  const PointGrid grid(xyz, n, bounds, CellForRadius(bounds, n, radius));
  // In range means d2 < radius^2, strictly, as in the reference kernel.
  const float radius2 = radius * radius;
  // Cells within this many metres of a centre along each axis hold every point in range.
  const double reach = radius * (1.0 + 1e-5) + grid.slack();
  tbb::parallel_for(tbb::blocked_range<int>(0, m, kBallQueryGrain), [&](const tbb::blocked_range<int>& range) {
    std::vector<int32_t> found;
    for (int j = range.begin(); j < range.end(); ++j) {
      const float* q = centres + 3 * static_cast<size_t>(j);
      int32_t* row = out + static_cast<size_t>(j) * k;
      int lo[3], hi[3];
      for (int a = 0; a < 3; ++a) {
        lo[a] = grid.CellOf(a, q[a] - reach);
        hi[a] = grid.CellOf(a, q[a] + reach);
      }
      found.clear();
      for (int z = lo[2]; z <= hi[2]; ++z) {
        for (int y = lo[1]; y <= hi[1]; ++y) {
          grid.ForEachInRun(lo[0], hi[0], y, z, [&](int32_t slot) {
            if (grid.Distance2To(q, slot) < radius2) found.push_back(grid.index(slot));
          });
        }
      }
      if (found.empty()) {
        Neighbours<1> nearest;
        grid.Nearest(q, &nearest);
        std::fill(row, row + k, nearest.index[0]);
        continue;
      }
      // The reference scans in index order and keeps the first k, i.e. the k smallest indices.
      const size_t take = std::min(found.size(), static_cast<size_t>(k));
      if (found.size() > take) std::nth_element(found.begin(), found.begin() + take, found.end());
      std::sort(found.begin(), found.begin() + take);
      std::copy_n(found.begin(), take, row);
      std::fill(row + take, row + k, found[0]);
    }
  });
}

void GroupPoints(const float* features, int c, int n, const int32_t* idx, int m, int k, float* out) {
  SMNET_CHECK(c >= 0 && n >= 0 && m >= 0 && k >= 1);
  const size_t per_channel = static_cast<size_t>(m) * k;
  if (c == 0 || per_channel == 0) return;
  SMNET_CHECK(features != nullptr && idx != nullptr && out != nullptr);
  SMNET_CHECK_MSG(std::all_of(idx, idx + per_channel, [n](int32_t i) { return i >= 0 && i < n; }),
                  "GroupPoints: every index must be in [0, n)");
  const int grain = static_cast<int>(std::max<size_t>(1, kGatherElementsPerTask / per_channel));
  tbb::parallel_for(tbb::blocked_range<int>(0, c, grain), [&](const tbb::blocked_range<int>& channels) {
    for (int ch = channels.begin(); ch < channels.end(); ++ch) {
      const float* source = features + static_cast<size_t>(ch) * n;
      float* target = out + static_cast<size_t>(ch) * per_channel;
      for (size_t i = 0; i < per_channel; ++i) target[i] = source[idx[i]];
    }
  });
}

void ThreeNearest(const float* unknown, int n, const float* known, int m, int32_t* idx, float* dist2) {
  SMNET_CHECK(n >= 0 && m >= 3);
  SMNET_CHECK(known != nullptr);
  if (n == 0) return;
  SMNET_CHECK(unknown != nullptr && idx != nullptr && dist2 != nullptr);
  const Bounds bounds = ComputeBounds(known, m);
  const PointGrid grid(known, m, bounds, CellForDensity(bounds, m));
  tbb::parallel_for(tbb::blocked_range<int>(0, n, kThreeNearestGrain), [&](const tbb::blocked_range<int>& range) {
    for (int j = range.begin(); j < range.end(); ++j) {
      Neighbours<3> nearest;
      grid.Nearest(unknown + 3 * static_cast<size_t>(j), &nearest);
      std::copy_n(nearest.index, 3, idx + 3 * static_cast<size_t>(j));
      std::copy_n(nearest.d2, 3, dist2 + 3 * static_cast<size_t>(j));
    }
  });
}

void ThreeInterpolationWeights(const float* dist2, int n, float* weight) {
  SMNET_CHECK(n >= 0);
  if (n == 0) return;
  SMNET_CHECK(dist2 != nullptr && weight != nullptr);
  for (size_t j = 0; j < static_cast<size_t>(n); ++j) {
    float recip[3];
    for (int i = 0; i < 3; ++i) recip[i] = 1.0f / (std::sqrt(dist2[3 * j + i]) + 1e-8f);
    const float norm = recip[0] + recip[1] + recip[2];
    for (int i = 0; i < 3; ++i) weight[3 * j + i] = recip[i] / norm;
  }
}

void ThreeInterpolate(const float* features, int c, int m, const int32_t* idx, const float* weight, int n,
                      float* out) {
  SMNET_CHECK(c >= 0 && m >= 1 && n >= 0);
  if (c == 0 || n == 0) return;
  SMNET_CHECK(features != nullptr && idx != nullptr && weight != nullptr && out != nullptr);
  const size_t num_idx = 3 * static_cast<size_t>(n);
  SMNET_CHECK_MSG(std::all_of(idx, idx + num_idx, [m](int32_t i) { return i >= 0 && i < m; }),
                  "ThreeInterpolate: every index must be in [0, m)");
  const int grain = static_cast<int>(std::max<size_t>(1, kGatherElementsPerTask / num_idx));
  tbb::parallel_for(tbb::blocked_range<int>(0, c, grain), [&](const tbb::blocked_range<int>& channels) {
    for (int ch = channels.begin(); ch < channels.end(); ++ch) {
      const float* source = features + static_cast<size_t>(ch) * m;
      float* target = out + static_cast<size_t>(ch) * n;
      for (size_t j = 0; j < static_cast<size_t>(n); ++j) {
        const int32_t* i = idx + 3 * j;
        const float* w = weight + 3 * j;
        target[j] = w[0] * source[i[0]] + w[1] * source[i[1]] + w[2] * source[i[2]];
      }
    }
  });
}

}  // namespace smnet::detect
