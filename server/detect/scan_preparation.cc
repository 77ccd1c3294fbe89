#include "server/detect/scan_preparation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <unordered_map>
#include <utility>
#include <vector>

#include "common/angles.h"
#include "common/error.h"
#include "common/options.h"
#include "common/point_cloud_ops.h"
#include "common/random.h"

namespace smnet::detect {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

// Points bucketed in cubic cells of edge `cell` metres, for fixed-radius neighbour queries.
class CellIndex {
 public:
  CellIndex(const std::vector<Eigen::Vector3f>& points, double cell) : points_(points), inv_cell_(1.0 / cell) {
    std::vector<std::pair<uint64_t, uint32_t>> keyed(points.size());
    for (size_t i = 0; i < points.size(); ++i) keyed[i] = {Key(Cell(points[i])), static_cast<uint32_t>(i)};
    std::sort(keyed.begin(), keyed.end());
    order_.resize(keyed.size());
    for (size_t i = 0; i < keyed.size(); ++i) {
      order_[i] = keyed[i].second;
      if (i == 0 || keyed[i].first != keyed[i - 1].first) ranges_[keyed[i].first] = {i, i};
      ranges_[keyed[i].first].second = i + 1;
    }
  }

  // Calls visit(index) for every point in the 27 cells around `p` until it returns false.
  template <typename Visit>
  void ForNeighbourCells(const Eigen::Vector3f& p, Visit&& visit) const {
    const Eigen::Vector3i c = Cell(p);
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = ranges_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == ranges_.end()) continue;
          for (size_t k = it->second.first; k < it->second.second; ++k) {
            if (!visit(order_[k])) return;
          }
        }
      }
    }
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3f& p) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() * inv_cell_)), static_cast<int>(std::floor(p.y() * inv_cell_)),
                           static_cast<int>(std::floor(p.z() * inv_cell_)));
  }
  // 21 bits per axis; cells beyond +-2^20 wrap, which only merges far-apart buckets (distances are checked).
  static uint64_t Key(const Eigen::Vector3i& c) {
    constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;
    return ((static_cast<uint64_t>(c.x()) & kMask) << 42) | ((static_cast<uint64_t>(c.y()) & kMask) << 21) |
           (static_cast<uint64_t>(c.z()) & kMask);
  }

  const std::vector<Eigen::Vector3f>& points_;
  double inv_cell_;
  std::vector<uint32_t> order_;
  std::unordered_map<uint64_t, std::pair<size_t, size_t>> ranges_;
};

// A plane n . p = d with unit normal n (n.z > 0).
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double d = 0.0;
  int64_t support = 0;
  // Height of the plane above (x, y), metres.
  double HeightAt(double x, double y) const { return (d - normal.x() * x - normal.y() * y) / normal.z(); }
};

int64_t CountSupport(const std::vector<Eigen::Vector3d>& sample, const Eigen::Vector3d& n, double d, double tolerance) {
  int64_t support = 0;
  for (const Eigen::Vector3d& p : sample) support += std::abs(n.dot(p) - d) <= tolerance ? 1 : 0;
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
  return refined.support >= plane.support ? refined : plane;
}

// The floor: of the near-horizontal RANSAC planes with enough support, the lowest under the sample's centre.
// Returns false when no plane within the tilt limit is found.
bool FindFloor(const PointCloud& cloud, const ScanPreparationOptions& options, uint64_t seed, Plane* floor) {
  const size_t stride = std::max<size_t>(1, cloud.size() / static_cast<size_t>(options.ransac_points));
  std::vector<Eigen::Vector3d> sample;
  for (size_t i = 0; i < cloud.size(); i += stride) sample.push_back(cloud.positions[i].cast<double>());
  if (sample.size() < 3) return false;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : sample) centre += p;
  centre /= static_cast<double>(sample.size());

  std::mt19937_64 rng(Mix64(seed ^ 0x5ca9f100ULL));
  std::uniform_int_distribution<size_t> pick(0, sample.size() - 1);
  const double min_normal_z = std::cos(options.max_tilt_degrees * kDegToRad);
  std::vector<Plane> planes;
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
    plane.support = CountSupport(sample, n, plane.d, options.plane_inlier_distance);
    planes.push_back(plane);
  }
  if (planes.empty()) return false;
  int64_t best = 0;
  for (const Plane& p : planes) best = std::max(best, p.support);
  const Plane* lowest = nullptr;
  for (const Plane& p : planes) {
    if (static_cast<double>(p.support) < options.min_floor_support * static_cast<double>(best)) continue;
    if (lowest == nullptr || p.HeightAt(centre.x(), centre.y()) < lowest->HeightAt(centre.x(), centre.y())) lowest = &p;
  }
  *floor = Refine(sample, Refine(sample, *lowest, options.plane_inlier_distance), options.plane_inlier_distance);
  return true;
}

// Keeps the points with at least `min_neighbours` others within `radius` metres.
PointCloud DropIsolated(const PointCloud& cloud, double radius, int min_neighbours, int64_t* dropped) {
  const CellIndex index(cloud.positions, radius);
  const float r2 = static_cast<float>(radius * radius);
  std::vector<size_t> keep;
  keep.reserve(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.positions[i];
    int found = 0;
    index.ForNeighbourCells(p, [&](uint32_t j) {
      if (j != i && (cloud.positions[j] - p).squaredNorm() <= r2) ++found;
      return found < min_neighbours;
    });
    if (found >= min_neighbours) keep.push_back(i);
  }
  *dropped = static_cast<int64_t>(cloud.size() - keep.size());
  return keep.size() == cloud.size() ? cloud : cloud.Select(keep);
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
  node.CheckNoUnknownKeys();
  options->Check();
}

std::string PreparedScan::BriefReport() const {
  std::ostringstream out;
  out.precision(3);
  out << "scan: " << input_points << " points, spacing " << input_spacing * 100.0 << " cm, floor z " << floor_z
      << " m, tilt " << tilt_degrees << " deg" << (levelled ? " (levelled)" : "") << ", dropped " << dropped_isolated << " isolated, " << dropped_below_floor
      << " below the floor, " << dropped_above_ceiling << " above; " << prepared_points << " points prepared";
  return out.str();
}

double MedianSpacing(const PointCloud& cloud, int samples, double max_distance) {
  if (cloud.size() < 2 || samples <= 0) return max_distance;
  const CellIndex index(cloud.positions, max_distance);
  const size_t stride = std::max<size_t>(1, cloud.size() / static_cast<size_t>(samples));
  std::vector<double> nearest;
  for (size_t i = 0; i < cloud.size(); i += stride) {
    const Eigen::Vector3f& p = cloud.positions[i];
    float best = static_cast<float>(max_distance * max_distance);
    index.ForNeighbourCells(p, [&](uint32_t j) {
      const float d2 = (cloud.positions[j] - p).squaredNorm();
      // Duplicates (distance 0) are the same surface sample, not a spacing.
      if (j != i && d2 > 0.0f) best = std::min(best, d2);
      return true;
    });
    nearest.push_back(std::sqrt(static_cast<double>(best)));
  }
  std::nth_element(nearest.begin(), nearest.begin() + static_cast<std::ptrdiff_t>(nearest.size() / 2), nearest.end());
  return nearest[nearest.size() / 2];
}

PreparedScan PrepareScan(const PointCloud& cloud, const ScanPreparationOptions& options, uint64_t seed) {
  options.Check();
  PreparedScan scan;
  scan.input_points = static_cast<int64_t>(cloud.size());
  if (cloud.empty()) return scan;
  scan.input_spacing = MedianSpacing(cloud, 2000, 0.25);

  Plane floor;
  const Eigen::Vector3f lo = cloud.MinBound(), hi = cloud.MaxBound();
  const Eigen::Vector3d centre = (0.5f * (lo + hi)).cast<double>();
  if (FindFloor(cloud, options, seed, &floor)) {
    const double tilt = std::acos(std::clamp(floor.normal.z(), -1.0, 1.0)) / kDegToRad;
    const Eigen::Vector3d pivot(centre.x(), centre.y(), floor.HeightAt(centre.x(), centre.y()));
    scan.floor_z = pivot.z();
    if (tilt >= options.min_level_degrees) {
      const Eigen::Quaterniond rotation = Eigen::Quaterniond::FromTwoVectors(floor.normal, Eigen::Vector3d::UnitZ());
      scan.levelled_from_scan = Rigid3d(rotation, pivot - rotation * pivot);
      scan.levelled = true;
      scan.tilt_degrees = tilt;
    }
  } else {
    scan.floor_z = lo.z();
  }

  // Level, then keep what lies between the floor and the ceiling.
  PointCloud kept;
  kept.Reserve(cloud.size(), cloud.HasColors());
  const Eigen::Matrix3f rotation = scan.levelled_from_scan.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f translation = scan.levelled_from_scan.translation.cast<float>();
  const float z_lo = static_cast<float>(scan.floor_z - options.max_below_floor);
  const float z_hi = static_cast<float>(scan.floor_z + options.max_height);
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f p = scan.levelled ? Eigen::Vector3f(rotation * cloud.positions[i] + translation) : cloud.positions[i];
    if (p.z() < z_lo) {
      ++scan.dropped_below_floor;
    } else if (p.z() > z_hi) {
      ++scan.dropped_above_ceiling;
    } else {
      kept.Add(p, cloud.HasColors() ? cloud.colors[i] : Rgb(0, 0, 0));
    }
  }
  if (!cloud.HasColors()) kept.colors.clear();

  VoxelGridOptions grid;
  grid.voxel_size = options.voxel_size;
  if (options.voxel_size > 0.0) kept = VoxelDownsample(kept, grid);
  if (options.outlier_radius > 0.0 && options.min_neighbours > 0 && !kept.empty()) {
    const double radius = std::max(options.outlier_radius, 2.0 * std::max(scan.input_spacing, options.voxel_size));
    kept = DropIsolated(kept, radius, options.min_neighbours, &scan.dropped_isolated);
  }
  scan.prepared_points = static_cast<int64_t>(kept.size());
  scan.cloud = std::move(kept);
  return scan;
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

Box3 ToScanFrame(const PreparedScan& scan, const Box3& levelled_box) {
  if (!scan.levelled) return levelled_box;
  const Rigid3d scan_from_levelled = scan.levelled_from_scan.Inverse();
  Box3 box = levelled_box;
  box.center = scan_from_levelled * levelled_box.center;
  const Eigen::Vector3d heading =
      scan_from_levelled.rotation * Eigen::Vector3d(std::cos(levelled_box.yaw), std::sin(levelled_box.yaw), 0.0);
  box.yaw = WrapAngle(std::atan2(heading.y(), heading.x()));
  return box;
}

Box3 ToLevelledFrame(const PreparedScan& scan, const Box3& scan_box) {
  if (!scan.levelled) return scan_box;
  Box3 box = scan_box;
  box.center = scan.levelled_from_scan * scan_box.center;
  const Eigen::Vector3d heading =
      scan.levelled_from_scan.rotation * Eigen::Vector3d(std::cos(scan_box.yaw), std::sin(scan_box.yaw), 0.0);
  box.yaw = WrapAngle(std::atan2(heading.y(), heading.x()));
  return box;
}

}  // namespace smnet::detect
