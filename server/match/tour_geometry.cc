#include "server/match/tour_geometry.h"

#include <algorithm>
#include <bitset>
#include <cmath>
#include <utility>

#include "common/error.h"

namespace smnet::match {
namespace {

// Quantiles are taken on at most this many evenly strided points: exact enough for bounds, and cheap.
constexpr size_t kQuantileSamples = 200'000;
// Height slabs of the structure test and of BoxContents's voxels, metres.
constexpr double kStructureSlabM = 0.1;
constexpr double kVoxelSlabM = 0.05;
// Floor search: slab width, how far above the low tail it may be, and the band the refinement averages, metres.
constexpr double kFloorSlabM = 0.02;
constexpr double kFloorSearchM = 1.0;
constexpr double kFloorRefineM = 0.03;

// The q-quantile of `values` (changes their order).
float Quantile(std::vector<float>* values, double q) {
  const size_t k = std::min(values->size() - 1, static_cast<size_t>(q * static_cast<double>(values->size() - 1)));
  std::nth_element(values->begin(), values->begin() + static_cast<std::ptrdiff_t>(k), values->end());
  return (*values)[k];
}

// The axis-aligned plan-view bounds (lo, hi) of a box's footprint.
std::pair<Eigen::Vector2d, Eigen::Vector2d> FootprintBounds(const Box3& box) {
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
  for (const Eigen::Vector2d& corner : box.BevCorners()) {
    lo = lo.cwiseMin(corner);
    hi = hi.cwiseMax(corner);
  }
  return {lo, hi};
}

}  // namespace

void TourGeometryOptions::Check() const {
  CheckOptionPositive("TourGeometryOptions", "cell_m", cell_m);
  CheckOptionRange<int64_t>("TourGeometryOptions", "max_cells", max_cells, 1024, int64_t{1} << 30);
  CheckOptionRange("TourGeometryOptions", "outlier_fraction", outlier_fraction, 0.0, 0.1);
  CheckOptionRange("TourGeometryOptions", "structure_min_height_m", structure_min_height_m, 0.0,
                   structure_max_height_m);
  CheckOptionRange("TourGeometryOptions", "structure_max_height_m", structure_max_height_m, 0.0, 3.2);
  CheckOptionRange("TourGeometryOptions", "structure_min_slabs", structure_min_slabs, 1, 32);
  CheckOptionPositive("TourGeometryOptions", "coverage_cell_m", coverage_cell_m);
  sight.Check();
}

void ReadOptions(const OptionsNode& node, TourGeometryOptions* options) {
  node.Get("cell_m", &options->cell_m);
  node.Get("max_cells", &options->max_cells);
  node.Get("outlier_fraction", &options->outlier_fraction);
  node.Get("structure_min_height_m", &options->structure_min_height_m);
  node.Get("structure_max_height_m", &options->structure_max_height_m);
  node.Get("structure_min_slabs", &options->structure_min_slabs);
  node.Get("coverage_cell_m", &options->coverage_cell_m);
  if (node.Has("sight")) ReadOptions(node.Child("sight"), &options->sight);
}

TourGeometry::TourGeometry(const PointCloud& cloud, const TourGeometryOptions& options, const TourViews& views)
    : options_(options) {
  options.Check();
  views.Check();
  cloud.CheckConsistent();
  if (const int64_t bad = cloud.FirstNonFinite(); bad >= 0) {
    throw InputError("point " + std::to_string(bad) + " of the tour cloud is not finite");
  }
  cell_m_ = options.cell_m;
  coverage_cell_m_ = options.coverage_cell_m;
  offsets_.assign(1, 0);
  if (cloud.empty()) {
    if (!views.empty()) {
      sight_.emplace(positions_, Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), views, options.sight);
    }
    return;
  }

  // Robust bounds from strided samples.
  const size_t stride = std::max<size_t>(1, cloud.size() / kQuantileSamples);
  std::vector<float> xs, ys, zs;
  for (size_t i = 0; i < cloud.size(); i += stride) {
    xs.push_back(cloud.positions[i].x());
    ys.push_back(cloud.positions[i].y());
    zs.push_back(cloud.positions[i].z());
  }
  const double tail = options.outlier_fraction;
  const Eigen::Vector3f lo(Quantile(&xs, tail), Quantile(&ys, tail), Quantile(&zs, tail));
  const Eigen::Vector3f hi(Quantile(&xs, 1.0 - tail), Quantile(&ys, 1.0 - tail), Quantile(&zs, 1.0 - tail));
  auto inside = [&](const Eigen::Vector3f& p) {
    return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
  };

  // The floor: the densest thin slab near the bottom.
  const int slabs = static_cast<int>(std::ceil(kFloorSearchM / kFloorSlabM));
  std::vector<int64_t> histogram(static_cast<size_t>(slabs), 0);
  for (const Eigen::Vector3f& p : cloud.positions) {
    if (!inside(p)) continue;
    const int s = static_cast<int>((p.z() - lo.z()) / kFloorSlabM);
    if (s >= 0 && s < slabs) ++histogram[static_cast<size_t>(s)];
  }
  const int densest = static_cast<int>(std::max_element(histogram.begin(), histogram.end()) - histogram.begin());
  const double guess = lo.z() + (densest + 0.5) * kFloorSlabM;
  double sum = 0.0;
  int64_t count = 0;
  for (const Eigen::Vector3f& p : cloud.positions) {
    if (inside(p) && std::abs(p.z() - guess) <= kFloorRefineM) {
      sum += p.z();
      ++count;
    }
  }
  floor_z_ = count > 0 ? sum / static_cast<double>(count) : guess;

  // Columns over the robust xy bounds, coarsened when there would be too many.
  const double extent_x = std::max(1e-3, static_cast<double>(hi.x() - lo.x()));
  const double extent_y = std::max(1e-3, static_cast<double>(hi.y() - lo.y()));
  cell_m_ = std::max(cell_m_, std::sqrt(extent_x * extent_y / static_cast<double>(options.max_cells)));
  origin_ = lo.head<2>().cast<double>();
  nx_ = static_cast<int64_t>(extent_x / cell_m_) + 1;
  ny_ = static_cast<int64_t>(extent_y / cell_m_) + 1;
  std::vector<int64_t> column(cloud.size(), -1);
  std::vector<uint32_t> counts(static_cast<size_t>(nx_ * ny_) + 1, 0);
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.positions[i];
    if (!inside(p)) continue;
    column[i] = ColumnOf(p.x(), p.y());
    if (column[i] >= 0) ++counts[static_cast<size_t>(column[i]) + 1];
  }
  offsets_.assign(counts.size(), 0);
  for (size_t c = 1; c < counts.size(); ++c) offsets_[c] = offsets_[c - 1] + counts[c];
  positions_.resize(offsets_.back());
  if (cloud.HasColors()) colors_.resize(offsets_.back());
  std::vector<uint32_t> next(offsets_.begin(), offsets_.end() - 1);
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (column[i] < 0) continue;
    const uint32_t at = next[static_cast<size_t>(column[i])]++;
    positions_[at] = cloud.positions[i];
    if (cloud.HasColors()) colors_[at] = cloud.colors[i];
  }

  // Structure columns: vertical surfaces in the band above the floor.
  const double band_lo = floor_z_ + options.structure_min_height_m;
  const double band_hi = floor_z_ + options.structure_max_height_m;
  for (int64_t c = 0; c < nx_ * ny_; ++c) {
    uint32_t mask = 0;
    Eigen::Vector2d xy = Eigen::Vector2d::Zero();
    int n = 0;
    for (uint32_t k = offsets_[static_cast<size_t>(c)]; k < offsets_[static_cast<size_t>(c) + 1]; ++k) {
      const Eigen::Vector3f& p = positions_[k];
      if (p.z() < band_lo || p.z() > band_hi) continue;
      mask |= 1u << std::min(31, static_cast<int>((p.z() - band_lo) / kStructureSlabM));
      xy += p.head<2>().cast<double>();
      ++n;
    }
    if (static_cast<int>(std::bitset<32>(mask).count()) >= options.structure_min_slabs) structure_.push_back(xy / n);
  }

  // Coverage map.
  coverage_origin_ = origin_;
  coverage_nx_ = static_cast<int64_t>(extent_x / coverage_cell_m_) + 1;
  coverage_ny_ = static_cast<int64_t>(extent_y / coverage_cell_m_) + 1;
  if (coverage_nx_ * coverage_ny_ > options.max_cells) {
    coverage_cell_m_ = std::sqrt(extent_x * extent_y / static_cast<double>(options.max_cells)) + 1e-9;
    coverage_nx_ = static_cast<int64_t>(extent_x / coverage_cell_m_) + 1;
    coverage_ny_ = static_cast<int64_t>(extent_y / coverage_cell_m_) + 1;
  }
  coverage_.assign(static_cast<size_t>(coverage_nx_ * coverage_ny_), 0);
  for (const Eigen::Vector3f& p : positions_) {
    const int64_t ix = static_cast<int64_t>((p.x() - coverage_origin_.x()) / coverage_cell_m_);
    const int64_t iy = static_cast<int64_t>((p.y() - coverage_origin_.y()) / coverage_cell_m_);
    if (ix >= 0 && iy >= 0 && ix < coverage_nx_ && iy < coverage_ny_) coverage_[static_cast<size_t>(iy * coverage_nx_ + ix)] = 1;
  }
  if (!views.empty()) sight_.emplace(positions_, lo.cast<double>(), hi.cast<double>(), views, options.sight);
}

bool TourGeometry::SawPlace(const Box3& place) const {
  SMNET_CHECK_MSG(sight_.has_value(), "SawPlace needs a tour with views");
  return sight_->PlaceSeen(place);
}

int64_t TourGeometry::ColumnOf(double x, double y) const {
  const double fx = (x - origin_.x()) / cell_m_, fy = (y - origin_.y()) / cell_m_;
  if (!(fx >= 0.0 && fy >= 0.0)) return -1;
  const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
  if (ix >= nx_ || iy >= ny_) return -1;
  return iy * nx_ + ix;
}

template <typename F>
void TourGeometry::ForColumns(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, F&& f) const {
  if (nx_ == 0) return;
  const int64_t x0 = std::max<int64_t>(0, static_cast<int64_t>(std::floor((lo.x() - origin_.x()) / cell_m_)));
  const int64_t y0 = std::max<int64_t>(0, static_cast<int64_t>(std::floor((lo.y() - origin_.y()) / cell_m_)));
  const int64_t x1 = std::min<int64_t>(nx_ - 1, static_cast<int64_t>(std::floor((hi.x() - origin_.x()) / cell_m_)));
  const int64_t y1 = std::min<int64_t>(ny_ - 1, static_cast<int64_t>(std::floor((hi.y() - origin_.y()) / cell_m_)));
  for (int64_t iy = y0; iy <= y1; ++iy) {
    for (int64_t ix = x0; ix <= x1; ++ix) f(iy * nx_ + ix);
  }
}

bool TourGeometry::Covers(const Eigen::Vector2d& xy) const {
  const int64_t cx = static_cast<int64_t>(std::floor((xy.x() - coverage_origin_.x()) / coverage_cell_m_));
  const int64_t cy = static_cast<int64_t>(std::floor((xy.y() - coverage_origin_.y()) / coverage_cell_m_));
  for (int64_t iy = cy - 1; iy <= cy + 1; ++iy) {
    for (int64_t ix = cx - 1; ix <= cx + 1; ++ix) {
      if (ix >= 0 && iy >= 0 && ix < coverage_nx_ && iy < coverage_ny_ &&
          coverage_[static_cast<size_t>(iy * coverage_nx_ + ix)]) {
        return true;
      }
    }
  }
  return false;
}

BoxContents TourGeometry::Contents(const Box3& box, double margin_m) const {
  BoxContents out;
  auto [lo, hi] = FootprintBounds(box);
  lo.array() -= margin_m;
  hi.array() += margin_m;
  const double bottom = box.ZMin() - margin_m;
  Eigen::Vector3d rgb_sum = Eigen::Vector3d::Zero();
  ForColumns(lo, hi, [&](int64_t c) {
    uint64_t slabs = 0;
    for (uint32_t k = offsets_[static_cast<size_t>(c)]; k < offsets_[static_cast<size_t>(c) + 1]; ++k) {
      const Eigen::Vector3d p = positions_[k].cast<double>();
      if (!box.Contains(p, margin_m)) continue;
      ++out.points;
      slabs |= uint64_t{1} << std::min(63, static_cast<int>((p.z() - bottom) / kVoxelSlabM));
      if (!colors_.empty()) rgb_sum += colors_[k].cast<double>();
    }
    out.voxels += static_cast<int64_t>(std::bitset<64>(slabs).count());
  });
  if (out.points > 0 && !colors_.empty()) out.mean_rgb = rgb_sum / static_cast<double>(out.points);
  return out;
}

double TourGeometry::FootprintCoverage(const Box3& box, double margin_m, double z_min, double z_max,
                                       double cell_m) const {
  Box3 grown = box;
  grown.size.head<2>().array() += 2.0 * margin_m;
  const auto [lo, hi] = FootprintBounds(grown);
  const double cell = std::max(cell_m, cell_m_);
  int64_t inside = 0, seen = 0;
  for (double y = std::floor(lo.y() / cell) * cell; y <= hi.y(); y += cell) {
    for (double x = std::floor(lo.x() / cell) * cell; x <= hi.x(); x += cell) {
      const Eigen::Vector3d centre = grown.ToBoxFrame(Eigen::Vector3d(x + 0.5 * cell, y + 0.5 * cell, grown.center.z()));
      if (std::abs(centre.x()) > 0.5 * grown.size.x() || std::abs(centre.y()) > 0.5 * grown.size.y()) continue;
      ++inside;
      bool any = false;
      ForColumns(Eigen::Vector2d(x, y), Eigen::Vector2d(x + cell - 1e-9, y + cell - 1e-9), [&](int64_t c) {
        for (uint32_t k = offsets_[static_cast<size_t>(c)]; !any && k < offsets_[static_cast<size_t>(c) + 1]; ++k) {
          const Eigen::Vector3f& p = positions_[k];
          any = p.z() >= z_min && p.z() <= z_max && p.x() >= x && p.x() < x + cell && p.y() >= y && p.y() < y + cell;
        }
      });
      seen += any ? 1 : 0;
    }
  }
  return inside > 0 ? static_cast<double>(seen) / static_cast<double>(inside) : 0.0;
}

}  // namespace smnet::match
