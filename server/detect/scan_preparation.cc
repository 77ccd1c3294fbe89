#include "server/detect/scan_preparation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <unordered_map>
#include <utility>
#include <vector>

#include <tbb/parallel_for.h>

#include "common/angles.h"
#include "common/error.h"
#include "common/options.h"
#include "common/point_cloud_ops.h"
#include "common/random.h"

namespace smnet::detect {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

// Points bucketed in cubic cells of edge `cell` metres, for fixed-radius neighbour queries: cells hash into
// a table of about two buckets per point, counting-sorted (O(n), index order kept within a bucket). Cells
// that share a bucket only add candidates, which the callers reject by distance.
class CellIndex {
 public:
  CellIndex(const std::vector<Eigen::Vector3f>& points, double cell) : inv_cell_(1.0 / cell) {
    SMNET_CHECK(points.size() <= (size_t{1} << 30));  // so that the bucket count fits 32 bits
    uint32_t buckets = 1;
    while (buckets < 2 * points.size()) buckets <<= 1;
    mask_ = buckets - 1;
    std::vector<uint32_t> bucket_of(points.size());
    starts_.assign(size_t{buckets} + 1, 0);
    for (size_t i = 0; i < points.size(); ++i) {
      bucket_of[i] = Bucket(Cell(points[i]));
      ++starts_[bucket_of[i] + 1];
    }
    for (size_t b = 0; b < buckets; ++b) starts_[b + 1] += starts_[b];
    std::vector<uint32_t> next(starts_.begin(), starts_.end() - 1);
    order_.resize(points.size());
    for (size_t i = 0; i < points.size(); ++i) order_[next[bucket_of[i]]++] = static_cast<uint32_t>(i);
  }

  // Calls visit(index) for every point in the 27 cells around `p` (its own cell first, where a density
  // test usually stops), each point once, until it returns false.
  template <typename Visit>
  void ForNeighbourCells(const Eigen::Vector3f& p, Visit&& visit) const {
    const Eigen::Vector3i c = Cell(p);
    uint32_t seen[27];
    int visited = 0;
    for (const Eigen::Vector3i& offset : kNeighbourOffsets) {
      const uint32_t b = Bucket(c + offset);
      if (std::find(seen, seen + visited, b) != seen + visited) continue;
      seen[visited++] = b;
      for (uint32_t k = starts_[b]; k < starts_[b + 1]; ++k) {
        if (!visit(order_[k])) return;
      }
    }
  }

 private:
  // The 27 cell offsets, the centre first.
  static inline const std::array<Eigen::Vector3i, 27> kNeighbourOffsets = [] {
    std::array<Eigen::Vector3i, 27> offsets;
    offsets[0] = Eigen::Vector3i::Zero();
    int k = 1;
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx != 0 || dy != 0 || dz != 0) offsets[k++] = Eigen::Vector3i(dx, dy, dz);
        }
      }
    }
    return offsets;
  }();

  Eigen::Vector3i Cell(const Eigen::Vector3f& p) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() * inv_cell_)), static_cast<int>(std::floor(p.y() * inv_cell_)),
                           static_cast<int>(std::floor(p.z() * inv_cell_)));
  }
  uint32_t Bucket(const Eigen::Vector3i& c) const {
    uint32_t h = (static_cast<uint32_t>(c.x()) * 73856093u) ^ (static_cast<uint32_t>(c.y()) * 19349663u) ^
                 (static_cast<uint32_t>(c.z()) * 83492791u);
    h ^= h >> 16;  // the high bits reach the low ones that the mask keeps
    h *= 0x45d9f3bu;
    h ^= h >> 16;
    return h & mask_;
  }

  double inv_cell_;
  uint32_t mask_ = 0;
  std::vector<uint32_t> starts_;  // [buckets + 1] into order_
  std::vector<uint32_t> order_;   // point indices by bucket
};

// A plane n . p = d with unit normal n (n.z > 0).
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double d = 0.0;
  int64_t support = 0;
  // Height of the plane above (x, y), metres.
  double HeightAt(double x, double y) const { return (d - normal.x() * x - normal.y() * y) / normal.z(); }
};

int64_t CountSupport(const std::vector<Eigen::Vector3d>& sample, const Eigen::Vector3d& n, double d, double tolerance,
                     double* mean_z = nullptr) {
  int64_t support = 0;
  double sum_z = 0.0;
  for (const Eigen::Vector3d& p : sample) {
    if (std::abs(n.dot(p) - d) > tolerance) continue;
    ++support;
    sum_z += p.z();
  }
  if (mean_z != nullptr) *mean_z = support > 0 ? sum_z / static_cast<double>(support) : 0.0;
  return support;
}

// Least-squares plane z = a x + b y + c through the sample points within `tolerance` of `plane`.
Plane Refine(const std::vector<Eigen::Vector3d>& sample, const Plane& plane, double tolerance) {
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  int64_t count = 0;
  for (const Eigen::Vector3d& p : sample) {
    if (std::abs(plane.normal.dot(p) - plane.d) > tolerance) continue;
    const Eigen::Vector3d row(p.x(), p.y(), 1.0);
    ata += row * row.transpose();
    atb += row * p.z();
    ++count;
  }
  if (count < 3 || std::abs(ata.determinant()) < 1e-12) return plane;
  const Eigen::Vector3d abc = ata.ldlt().solve(atb);
  Plane refined;
  const Eigen::Vector3d n(-abc.x(), -abc.y(), 1.0);
  refined.normal = n.normalized();
  refined.d = abc.z() / n.norm();
  refined.support = CountSupport(sample, refined.normal, refined.d, tolerance);
  // The fit may lose a few inliers at the band's edge (an object's base it no longer leans towards), not many.
  const int64_t before = CountSupport(sample, plane.normal, plane.d, tolerance);
  return refined.support >= 0.9 * static_cast<double>(before) ? refined : plane;
}

// The floor: of the near-horizontal RANSAC planes with enough support, those whose points lie lowest (the
// mean height of their inliers within two inlier distances of the lowest), and of these the best supported:
// a plane tilted through part of the floor lies as low as the floor but holds fewer of its points, and a
// table top or a ceiling lies higher. Returns false when no plane within the tilt limit is found.
bool FindFloor(const std::vector<Eigen::Vector3d>& sample, const ScanPreparationOptions& options, uint64_t seed,
               Plane* floor) {
  if (sample.size() < 3) return false;
  std::mt19937_64 rng(Mix64(seed ^ 0x5ca9f100ULL));
  std::uniform_int_distribution<size_t> pick(0, sample.size() - 1);
  const double min_normal_z = std::cos(options.max_tilt_degrees * kDegToRad);
  std::vector<std::pair<Plane, double>> planes;  // with the mean height of their inliers
  for (int it = 0; it < options.ransac_iterations; ++it) {
    const Eigen::Vector3d& a = sample[pick(rng)];
    const Eigen::Vector3d& b = sample[pick(rng)];
    const Eigen::Vector3d& c = sample[pick(rng)];
    Eigen::Vector3d n = (b - a).cross(c - a);
    const double norm = n.norm();
    if (!(norm > 1e-9)) continue;
    n /= norm;
    if (n.z() < 0.0) n = -n;
    if (n.z() < min_normal_z) continue;
    Plane plane;
    plane.normal = n;
    plane.d = n.dot(a);
    double level = 0.0;
    plane.support = CountSupport(sample, n, plane.d, options.plane_inlier_distance, &level);
    planes.emplace_back(plane, level);
  }
  if (planes.empty()) return false;
  int64_t best = 0;
  for (const auto& [p, level] : planes) best = std::max(best, p.support);
  const auto eligible = [&](const Plane& p) {
    return static_cast<double>(p.support) >= options.min_floor_support * static_cast<double>(best);
  };
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto& [p, level] : planes) {
    if (eligible(p)) lowest = std::min(lowest, level);
  }
  const Plane* chosen = nullptr;
  for (const auto& [p, level] : planes) {
    if (eligible(p) && level <= lowest + 2.0 * options.plane_inlier_distance &&
        (chosen == nullptr || p.support > chosen->support)) {
      chosen = &p;
    }
  }
  // Least squares over the inliers, then over those within half the distance: the bases of objects standing
  // on the floor, inliers at first, no longer pull it up.
  const double d = options.plane_inlier_distance;
  *floor = Refine(sample, Refine(sample, Refine(sample, Refine(sample, *chosen, d), d), 0.5 * d), 0.5 * d);
  return true;
}

// Indices of the points of `cloud` that `test` selects and that have at least `min_neighbours` others of
// `cloud` within `radius` metres, in cloud order.
template <typename Test>
std::vector<size_t> KeepConnected(const PointCloud& cloud, double radius, int min_neighbours, Test&& test) {
  const CellIndex index(cloud.positions, radius);
  const float r2 = static_cast<float>(radius * radius);
  std::vector<size_t> keep;
  keep.reserve(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.positions[i];
    if (!test(p)) continue;
    int found = 0;
    index.ForNeighbourCells(p, [&](uint32_t j) {
      if (j != i && (cloud.positions[j] - p).squaredNorm() <= r2) ++found;
      return found < min_neighbours;
    });
    if (found >= min_neighbours) keep.push_back(i);
  }
  return keep;
}

// Whether any scan is filled: never when fill_above_spacing is 0 or the points are kept as they are
// (voxel_size 0).
bool FillingOn(const ScanPreparationOptions& options) {
  return options.voxel_size > 0.0 && options.fill_above_spacing > 0.0;
}

// Whether a scan whose first points are `spacing` apart (ScanFrame::spacing) is filled.
bool Fills(const ScanPreparationOptions& options, double spacing) {
  return FillingOn(options) && spacing > options.fill_above_spacing;
}

// The isolation radius of a cell whose raw points are `spacing` apart, metres; 0 when isolation is off.
double IsolationRadius(const ScanPreparationOptions& options, double spacing) {
  if (options.outlier_radius <= 0.0 || options.min_neighbours <= 0) return 0.0;
  return std::max(options.outlier_radius,
                  2.0 * std::max(std::min(spacing, kMaxPreparationSpacing), options.voxel_size));
}

// Height of the plane normal . p = offset above (x, y).
double PlaneHeight(const Eigen::Vector3d& normal, double offset, double x, double y) {
  return (offset - normal.x() * x - normal.y() * y) / normal.z();
}

// Packs a cell key for hashing.
uint64_t PackCell(const CellKey& key) {
  return (static_cast<uint64_t>(static_cast<uint32_t>(key.i)) << 32) | static_cast<uint32_t>(key.j);
}

}  // namespace

void ScanPreparationOptions::Check() const {
  if (voxel_size != 0.0) CheckOptionRange("ScanPreparationOptions", "voxel_size", voxel_size, 0.005, 0.2);
  CheckOptionRange("ScanPreparationOptions", "ransac_points", ransac_points, 100, 10000000);
  CheckOptionRange("ScanPreparationOptions", "ransac_iterations", ransac_iterations, 1, 100000);
  CheckOptionRange("ScanPreparationOptions", "max_tilt_degrees", max_tilt_degrees, 0.0, 45.0);
  CheckOptionRange("ScanPreparationOptions", "plane_inlier_distance", plane_inlier_distance, 0.001, 0.5);
  CheckOptionRange("ScanPreparationOptions", "min_floor_support", min_floor_support, 0.0, 1.0);
  CheckOptionRange("ScanPreparationOptions", "min_level_degrees", min_level_degrees, 0.0, max_tilt_degrees);
  CheckOptionRange("ScanPreparationOptions", "max_below_floor", max_below_floor, 0.0, 100.0);
  CheckOptionRange("ScanPreparationOptions", "max_height", max_height, 0.1, 1000.0);
  CheckOptionRange("ScanPreparationOptions", "outlier_radius", outlier_radius, 0.0, 1.0);
  CheckOptionRange("ScanPreparationOptions", "min_neighbours", min_neighbours, 0, 1000);
  CheckOptionRange("ScanPreparationOptions", "cell_size", cell_size, 0.25, 100.0);
  CheckOptionRange("ScanPreparationOptions", "fill_above_spacing", fill_above_spacing, 0.0, 1.0);
  if (fill_above_spacing > 0.0 && voxel_size > 0.0 && fill_above_spacing < voxel_size) {
    throw OptionsError("ScanPreparationOptions.fill_above_spacing = " + std::to_string(fill_above_spacing) +
                       ": must be 0 or at least voxel_size (" + std::to_string(voxel_size) + ")");
  }
  CheckOptionRange("ScanPreparationOptions", "fill_reach", fill_reach, 1.0, 3.0);
}

void ReadOptions(const OptionsNode& node, ScanPreparationOptions* options) {
  node.Get("voxel_size", &options->voxel_size);
  node.Get("ransac_points", &options->ransac_points);
  node.Get("ransac_iterations", &options->ransac_iterations);
  node.Get("max_tilt_degrees", &options->max_tilt_degrees);
  node.Get("plane_inlier_distance", &options->plane_inlier_distance);
  node.Get("min_floor_support", &options->min_floor_support);
  node.Get("min_level_degrees", &options->min_level_degrees);
  node.Get("max_below_floor", &options->max_below_floor);
  node.Get("max_height", &options->max_height);
  node.Get("outlier_radius", &options->outlier_radius);
  node.Get("min_neighbours", &options->min_neighbours);
  node.Get("cell_size", &options->cell_size);
  node.Get("fill_above_spacing", &options->fill_above_spacing);
  node.Get("fill_reach", &options->fill_reach);
  node.CheckNoUnknownKeys();
  options->Check();
}

std::string PreparedScan::BriefReport() const {
  std::ostringstream out;
  out.precision(3);
  out << "scan: " << input_points << " points, spacing " << input_spacing * 100.0 << " cm, floor z " << frame.floor_z
      << " m, tilt " << frame.tilt_degrees << " deg" << (frame.levelled ? " (levelled)" : "") << ", dropped " << dropped_isolated << " isolated, " << dropped_below_floor
      << " below the floor, " << dropped_above_ceiling << " above; " << (filled ? "filled, " : "") << prepared_points
      << " points prepared";
  return out.str();
}

PointCloud FillBetweenNeighbours(const PointCloud& cloud, double reach, double step) {
  SMNET_CHECK(reach > 0.0 && step > 0.0);
  const bool colored = cloud.HasColors();
  PointCloud filled = cloud;
  if (cloud.size() < 2) return filled;
  const CellIndex index(cloud.positions, reach);
  const float r2 = static_cast<float>(reach * reach);
  const Rgb black(0, 0, 0);
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.positions[i];
    index.ForNeighbourCells(p, [&](uint32_t j) {
      const Eigen::Vector3f d = cloud.positions[j] - p;
      const float d2 = d.squaredNorm();
      if (j <= i || d2 > r2 || d2 == 0.0f) return true;
      const int pieces = static_cast<int>(std::ceil(std::sqrt(d2) / step));
      for (int k = 1; k < pieces; ++k) {
        const float t = static_cast<float>(k) / static_cast<float>(pieces);
        Rgb color = black;
        if (colored) {
          const Eigen::Vector3f blend =
              (1.0f - t) * cloud.colors[i].cast<float>() + t * cloud.colors[j].cast<float>();
          color = (blend.array() + 0.5f).cast<uint8_t>().matrix();
        }
        filled.Add(p + t * d, color);
      }
      return true;
    });
  }
  if (!colored) filled.colors.clear();
  return filled;
}

double MedianSpacing(const PointCloud& cloud, int samples, double max_distance) {
  if (cloud.size() < 2 || samples <= 0) return max_distance;
  const size_t stride = std::max<size_t>(1, cloud.size() / static_cast<size_t>(samples));
  std::vector<size_t> pending;
  for (size_t i = 0; i < cloud.size(); i += stride) pending.push_back(i);
  std::vector<double> nearest;
  nearest.reserve(pending.size());
  // Cells of an eighth of max_distance first, coarser ones for the samples with no point that near: any point
  // closer than a cell's edge lies in the 27 cells around, so an answer within the edge is the nearest.
  for (double cell = max_distance / 8.0; !pending.empty(); cell = std::min(2.0 * cell, max_distance)) {
    const bool last = cell >= max_distance;
    const CellIndex index(cloud.positions, cell);
    const float sure = static_cast<float>(0.99 * cell * cell);  // below the edge, away from float rounding
    std::vector<size_t> farther;
    for (const size_t i : pending) {
      const Eigen::Vector3f& p = cloud.positions[i];
      float best = static_cast<float>(max_distance * max_distance);
      index.ForNeighbourCells(p, [&](uint32_t j) {
        const float d2 = (cloud.positions[j] - p).squaredNorm();
        // Duplicates (distance 0) are the same surface sample, not a spacing.
        if (j != i && d2 > 0.0f) best = std::min(best, d2);
        return true;
      });
      if (last || best <= sure) {
        nearest.push_back(std::sqrt(static_cast<double>(best)));
      } else {
        farther.push_back(i);
      }
    }
    pending = std::move(farther);
  }
  std::nth_element(nearest.begin(), nearest.begin() + static_cast<std::ptrdiff_t>(nearest.size() / 2), nearest.end());
  return nearest[nearest.size() / 2];
}

double PreparationMargin(const ScanPreparationOptions& options) {
  const double fill = FillingOn(options) ? options.fill_reach * kMaxPreparationSpacing : 0.0;
  return options.voxel_size + IsolationRadius(options, kMaxPreparationSpacing) + fill + 1e-3;
}

double ScanFrame::FloorGap(const ScanFrame& other, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) const {
  if (levelled != other.levelled) return std::numeric_limits<double>::infinity();
  if (!levelled) return std::abs(floor_z - other.floor_z);
  double gap = 0.0;
  for (const double x : {lo.x(), hi.x()}) {
    for (const double y : {lo.y(), hi.y()}) {
      gap = std::max(gap, std::abs(PlaneHeight(floor_normal, floor_offset, x, y) -
                                   PlaneHeight(other.floor_normal, other.floor_offset, x, y)));
    }
  }
  return gap;
}

double HeadSpacing(const std::vector<const PointCloud*>& parts, size_t count) {
  PointCloud head;
  const size_t head_points = std::min(count, kSpacingPoints);
  head.positions.reserve(head_points);
  for (const PointCloud* part : parts) {
    const size_t take = std::min(part->size(), head_points - head.size());
    head.positions.insert(head.positions.end(), part->positions.begin(),
                          part->positions.begin() + static_cast<std::ptrdiff_t>(take));
  }
  return MedianSpacing(head, 2000, 0.25);
}

ScanFrame EstimateScanFrame(const std::vector<const PointCloud*>& parts, size_t count,
                            const ScanPreparationOptions& options, uint64_t seed, Eigen::Vector2d* lo_xy,
                            Eigen::Vector2d* hi_xy, std::optional<double> head_spacing) {
  options.Check();
  ScanFrame frame;
  // The bounds of the points and a sample of every stride-th one (by its index among the first `count`).
  const size_t stride = std::max<size_t>(1, count / static_cast<size_t>(options.ransac_points));
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity()), hi = -lo;
  std::vector<Eigen::Vector3d> sample;
  size_t index = 0;
  for (const PointCloud* part : parts) {
    for (size_t i = 0; i < part->size() && index < count; ++i, ++index) {
      const Eigen::Vector3f& p = part->positions[i];
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      if (index % stride == 0) sample.push_back(p.cast<double>());
    }
  }
  if (index == 0) return frame;
  frame.spacing = head_spacing ? *head_spacing : HeadSpacing(parts, index);
  if (lo_xy != nullptr) *lo_xy = lo.head<2>().cast<double>();
  if (hi_xy != nullptr) *hi_xy = hi.head<2>().cast<double>();
  const Eigen::Vector3d centre = (0.5f * (lo + hi)).cast<double>();
  Plane floor;
  if (!FindFloor(sample, options, seed, &floor)) {
    frame.floor_z = lo.z();
    frame.floor_offset = lo.z();
    return frame;
  }
  frame.floor_normal = floor.normal;
  frame.floor_offset = floor.d;
  const double tilt = std::acos(std::clamp(floor.normal.z(), -1.0, 1.0)) / kDegToRad;
  const Eigen::Vector3d pivot(centre.x(), centre.y(), floor.HeightAt(centre.x(), centre.y()));
  frame.floor_z = pivot.z();
  if (tilt >= options.min_level_degrees) {
    const Eigen::Quaterniond rotation = Eigen::Quaterniond::FromTwoVectors(floor.normal, Eigen::Vector3d::UnitZ());
    frame.levelled_from_scan = Rigid3d(rotation, pivot - rotation * pivot);
    frame.levelled = true;
    frame.tilt_degrees = tilt;
  }
  return frame;
}

ScanFrame EstimateScanFrame(const PointCloud& cloud, const ScanPreparationOptions& options, uint64_t seed) {
  return EstimateScanFrame({&cloud}, cloud.size(), options, seed);
}

bool ScanFrame::operator==(const ScanFrame& o) const {
  return levelled_from_scan.rotation.coeffs() == o.levelled_from_scan.rotation.coeffs() &&
         levelled_from_scan.translation == o.levelled_from_scan.translation && floor_normal == o.floor_normal &&
         floor_offset == o.floor_offset && floor_z == o.floor_z && tilt_degrees == o.tilt_degrees &&
         levelled == o.levelled && spacing == o.spacing;
}

CellKey CellOf(const Eigen::Vector3f& p, double cell_size) {
  return {static_cast<int32_t>(std::floor(static_cast<double>(p.x()) / cell_size)),
          static_cast<int32_t>(std::floor(static_cast<double>(p.y()) / cell_size))};
}

ScanCells::ScanCells(const ScanFrame& frame, const ScanPreparationOptions& options)
    : frame_(frame), options_(options), margin_(PreparationMargin(options)) {
  options.Check();
}

std::vector<CellKey> ScanCells::Add(uint32_t part, const PointCloud& points) {
  std::vector<CellKey> changed;
  for (auto& [key, region] : regions_) {
    if (const auto it = region.parts.find(part); it != region.parts.end()) {
      region.owned -= it->second.owned;
      region.parts.erase(it);
      changed.push_back(key);
    }
  }
  const Eigen::Matrix3f rotation = frame_.levelled_from_scan.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f translation = frame_.levelled_from_scan.translation.cast<float>();
  const double cell = options_.cell_size;
  // This part's segment of each cell it reaches, found through a hash of the cell key.
  std::unordered_map<uint64_t, Segment*> segments;
  const auto segment = [&](const CellKey& key) -> Segment& {
    Segment*& s = segments[PackCell(key)];
    if (s == nullptr) {
      s = &regions_[key].parts[part];
      s->points.Reserve(0, points.HasColors());
    }
    return *s;
  };
  const Rgb black(0, 0, 0);
  for (size_t n = 0; n < points.size(); ++n) {
    const Eigen::Vector3f p = frame_.levelled ? Eigen::Vector3f(rotation * points.positions[n] + translation)
                                              : points.positions[n];
    const Rgb& color = points.HasColors() ? points.colors[n] : black;
    const CellKey owner = CellOf(p, cell);
    const int32_t i0 = static_cast<int32_t>(std::floor((p.x() - margin_) / cell));
    const int32_t i1 = static_cast<int32_t>(std::floor((p.x() + margin_) / cell));
    const int32_t j0 = static_cast<int32_t>(std::floor((p.y() - margin_) / cell));
    const int32_t j1 = static_cast<int32_t>(std::floor((p.y() + margin_) / cell));
    for (int32_t j = j0; j <= j1; ++j) {
      for (int32_t i = i0; i <= i1; ++i) {
        Segment& s = segment({i, j});
        s.points.positions.push_back(p);
        if (points.HasColors()) s.points.colors.push_back(color);
        if (owner.i == i && owner.j == j) ++s.owned;
      }
    }
  }
  for (const auto& [packed, s] : segments) {
    const CellKey key{static_cast<int32_t>(packed >> 32), static_cast<int32_t>(packed & 0xffffffffu)};
    regions_[key].owned += s->owned;
    changed.push_back(key);
  }
  std::sort(changed.begin(), changed.end());
  changed.erase(std::unique(changed.begin(), changed.end()), changed.end());
  return changed;
}

PointCloud ScanCells::Region(const CellKey& key) const {
  PointCloud cloud;
  const auto it = regions_.find(key);
  if (it == regions_.end()) return cloud;
  size_t total = 0;
  bool colored = false;
  for (const auto& [part, s] : it->second.parts) {
    total += s.points.size();
    colored |= s.points.HasColors();
  }
  cloud.Reserve(total, colored);
  for (const auto& [part, s] : it->second.parts) cloud.Append(s.points);
  return cloud;
}

std::vector<CellKey> ScanCells::Keys() const {
  std::vector<CellKey> keys;
  for (const auto& [key, region] : regions_) {
    if (region.owned > 0) keys.push_back(key);
  }
  return keys;
}

PreparedCell PrepareCell(const PointCloud& region, const CellKey& key, const ScanFrame& frame,
                         const ScanPreparationOptions& options) {
  PreparedCell cell;
  cell.key = key;
  const auto owned = [&](const Eigen::Vector3f& p) { return CellOf(p, options.cell_size) == key; };
  std::vector<size_t> own;
  for (size_t n = 0; n < region.size(); ++n) {
    if (owned(region.positions[n])) own.push_back(n);
  }
  cell.raw_points = static_cast<int64_t>(own.size());
  if (own.empty()) return cell;
  cell.spacing = MedianSpacing(region.Select(own), 2000, 0.25);
  // Keep what lies between the floor and the ceiling.
  const float z_lo = static_cast<float>(frame.floor_z - options.max_below_floor);
  const float z_hi = static_cast<float>(frame.floor_z + options.max_height);
  std::vector<size_t> band;
  band.reserve(region.size());
  for (size_t n = 0; n < region.size(); ++n) {
    const Eigen::Vector3f& p = region.positions[n];
    const bool in_band = p.z() >= z_lo && p.z() <= z_hi;
    if (in_band) band.push_back(n);
    if (!in_band && owned(p)) ++(p.z() < z_lo ? cell.dropped_below_floor : cell.dropped_above_ceiling);
  }
  PointCloud kept = band.size() == region.size() ? region : region.Select(band);
  VoxelGridOptions grid;
  grid.voxel_size = options.voxel_size;
  if (options.voxel_size > 0.0 && !kept.empty()) kept = VoxelDownsample(kept, grid);
  const double radius = IsolationRadius(options, cell.spacing);
  std::vector<size_t> keep;
  if (Fills(options, frame.spacing) && !kept.empty()) {
    // Every connected point of the region joins the fill, so that segments crossing the cell's edge are
    // filled as in its neighbour; the filled cloud is averaged in voxels again.
    std::vector<size_t> connected;
    if (radius > 0.0) {
      connected = KeepConnected(kept, radius, options.min_neighbours, [](const Eigen::Vector3f&) { return true; });
    } else {
      connected.resize(kept.size());
      std::iota(connected.begin(), connected.end(), size_t{0});
    }
    int64_t candidates = 0, survivors = 0;
    for (const Eigen::Vector3f& p : kept.positions) candidates += owned(p) ? 1 : 0;
    for (const size_t n : connected) survivors += owned(kept.positions[n]) ? 1 : 0;
    cell.dropped_isolated = candidates - survivors;
    const double reach = options.fill_reach * std::min(frame.spacing, kMaxPreparationSpacing);
    kept = VoxelDownsample(FillBetweenNeighbours(kept.Select(connected), reach, options.voxel_size), grid);
    cell.filled = true;
    for (size_t n = 0; n < kept.size(); ++n) {
      if (owned(kept.positions[n])) keep.push_back(n);
    }
  } else if (radius > 0.0 && !kept.empty()) {
    keep = KeepConnected(kept, radius, options.min_neighbours, owned);
    int64_t candidates = 0;
    for (const Eigen::Vector3f& p : kept.positions) candidates += owned(p) ? 1 : 0;
    cell.dropped_isolated = candidates - static_cast<int64_t>(keep.size());
  } else {
    for (size_t n = 0; n < kept.size(); ++n) {
      if (owned(kept.positions[n])) keep.push_back(n);
    }
  }
  cell.cloud = kept.Select(keep);
  return cell;
}

PreparedScan MergeCells(const std::vector<const PreparedCell*>& cells, const ScanFrame& frame, int64_t input_points) {
  PreparedScan scan;
  scan.frame = frame;
  scan.input_points = input_points;
  size_t total = 0;
  bool colored = false;
  std::vector<double> spacings;
  for (const PreparedCell* cell : cells) {
    total += cell->cloud.size();
    colored |= cell->cloud.HasColors();
    if (cell->raw_points >= 2) spacings.push_back(cell->spacing);
    scan.filled |= cell->filled;
    scan.dropped_isolated += cell->dropped_isolated;
    scan.dropped_below_floor += cell->dropped_below_floor;
    scan.dropped_above_ceiling += cell->dropped_above_ceiling;
  }
  scan.cloud.Reserve(total, colored);
  for (const PreparedCell* cell : cells) scan.cloud.Append(cell->cloud);
  if (!spacings.empty()) {
    std::nth_element(spacings.begin(), spacings.begin() + static_cast<std::ptrdiff_t>(spacings.size() / 2),
                     spacings.end());
    scan.input_spacing = spacings[spacings.size() / 2];
  }
  scan.prepared_points = static_cast<int64_t>(scan.cloud.size());
  return scan;
}

PreparedScan PrepareScan(const PointCloud& cloud, const ScanFrame& frame, const ScanPreparationOptions& options) {
  options.Check();
  if (cloud.empty()) {
    PreparedScan scan;
    scan.frame = frame;
    return scan;
  }
  ScanCells cells(frame, options);
  cells.Add(0, cloud);
  const std::vector<CellKey> keys = cells.Keys();
  std::vector<PreparedCell> prepared(keys.size());
  tbb::parallel_for(size_t{0}, keys.size(), [&](size_t k) {
    prepared[k] = PrepareCell(cells.Region(keys[k]), keys[k], frame, options);
  });
  std::vector<const PreparedCell*> order;
  for (const PreparedCell& cell : prepared) order.push_back(&cell);
  return MergeCells(order, frame, static_cast<int64_t>(cloud.size()));
}

PreparedScan PrepareScan(const PointCloud& cloud, const ScanPreparationOptions& options, uint64_t seed) {
  return PrepareScan(cloud, EstimateScanFrame(cloud, options, seed), options);
}

bool RestsOnSupport(const PointCloud& cloud, double floor_z, const Box3& box, bool on_floor, double max_gap) {
  const double bottom = box.ZMin();
  if (on_floor) return std::abs(bottom - floor_z) <= max_gap;
  if (bottom - floor_z <= max_gap) return true;
  const double c = std::cos(box.yaw), s = std::sin(box.yaw);
  const Eigen::Vector2d half = 0.5 * box.size.head<2>();
  for (const Eigen::Vector3f& p : cloud.positions) {
    if (p.z() < bottom - max_gap || p.z() > bottom + 0.5 * max_gap) continue;
    const Eigen::Vector2d q = p.head<2>().cast<double>() - box.center.head<2>();
    if (std::abs(c * q.x() + s * q.y()) <= half.x() && std::abs(-s * q.x() + c * q.y()) <= half.y()) return true;
  }
  return false;
}

Box3 ToScanFrame(const ScanFrame& frame, const Box3& levelled_box) {
  if (!frame.levelled) return levelled_box;
  const Rigid3d scan_from_levelled = frame.levelled_from_scan.Inverse();
  Box3 box = levelled_box;
  box.center = scan_from_levelled * levelled_box.center;
  const Eigen::Vector3d heading =
      scan_from_levelled.rotation * Eigen::Vector3d(std::cos(levelled_box.yaw), std::sin(levelled_box.yaw), 0.0);
  box.yaw = WrapAngle(std::atan2(heading.y(), heading.x()));
  return box;
}

Box3 ToLevelledFrame(const ScanFrame& frame, const Box3& scan_box) {
  if (!frame.levelled) return scan_box;
  Box3 box = scan_box;
  box.center = frame.levelled_from_scan * scan_box.center;
  const Eigen::Vector3d heading =
      frame.levelled_from_scan.rotation * Eigen::Vector3d(std::cos(scan_box.yaw), std::sin(scan_box.yaw), 0.0);
  box.yaw = WrapAngle(std::atan2(heading.y(), heading.x()));
  return box;
}

}  // namespace smnet::detect
