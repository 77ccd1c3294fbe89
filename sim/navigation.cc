#include "sim/navigation.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <queue>
#include <string>
#include <utility>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "common/error.h"
#include "common/options.h"

namespace smnet::sim {
namespace {

constexpr double kSqrt2 = 1.41421356237309504880;

// Squared 1D Euclidean distance transform of `f` (Felzenszwalb and Huttenlocher 2012): d[q] = min_p
// (q - p)^2 + f[p], infinity where every f is; `v`, `z` are scratch of size n and n + 1.
void DistanceTransform1D(const double* f, int n, double* d, int* v, double* z) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (f[q] == kInf) continue;
    if (k < 0) {
      k = 0;
      v[0] = q;
      z[0] = -kInf;
      z[1] = kInf;
      continue;
    }
    // Intersection of the parabola from q with the rightmost one of the lower envelope.
    double s = 0.0;
    while (true) {
      const int p = v[k];
      s = ((f[q] + double(q) * q) - (f[p] + double(p) * p)) / (2.0 * (q - p));
      if (s > z[k]) break;
      --k;
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = kInf;
  }
  if (k < 0) {
    std::fill(d, d + n, kInf);
    return;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < q) ++k;
    const double offset = double(q) - v[k];
    d[q] = offset * offset + f[v[k]];
  }
}

// Squared distance, in cells, from every cell to the nearest cell where `is_source`; infinity when none.
std::vector<double> SquaredDistanceTransform(const std::vector<bool>& is_source, int nx, int ny) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> grid(is_source.size());
  for (size_t i = 0; i < grid.size(); ++i) grid[i] = is_source[i] ? 0.0 : kInf;
  const int n = std::max(nx, ny);
  std::vector<double> f(n), d(n), z(n + 1);
  std::vector<int> v(n);
  for (int ix = 0; ix < nx; ++ix) {
    for (int iy = 0; iy < ny; ++iy) f[iy] = grid[size_t(iy) * nx + ix];
    DistanceTransform1D(f.data(), ny, d.data(), v.data(), z.data());
    for (int iy = 0; iy < ny; ++iy) grid[size_t(iy) * nx + ix] = d[iy];
  }
  for (int iy = 0; iy < ny; ++iy) {
    double* row = grid.data() + size_t(iy) * nx;
    std::copy(row, row + nx, f.begin());
    DistanceTransform1D(f.data(), nx, row, v.data(), z.data());
  }
  return grid;
}

}  // namespace

void NavigationOptions::Check() const {
  CheckOptionRange("NavigationOptions", "cell_size", cell_size, 0.005, 1.0);
  CheckOptionRange("NavigationOptions", "floor_tolerance", floor_tolerance, 0.0, 0.5);
  CheckOptionRange("NavigationOptions", "min_support_height", min_support_height, 0.0, 10.0);
  CheckOptionRange("NavigationOptions", "max_support_height", max_support_height, min_support_height, 10.0);
  CheckOptionRange("NavigationOptions", "min_support_normal_z", min_support_normal_z, 0.0, 1.0);
}

void ReadOptions(const OptionsNode& node, NavigationOptions* options) {
  node.Get("cell_size", &options->cell_size);
  node.Get("floor_tolerance", &options->floor_tolerance);
  node.Get("min_support_height", &options->min_support_height);
  node.Get("max_support_height", &options->max_support_height);
  node.Get("min_support_normal_z", &options->min_support_normal_z);
}

NavigationMap::NavigationMap(const Scene& scene, const Environment& environment, const NavigationOptions& options,
                             const Yaw3d& world_from_environment)
    : options_(options), floor_z_(environment.floor_z + world_from_environment.translation.z()) {
  options_.Check();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const SceneInstance& instance : scene.instances) {
    if (instance.is_ceiling || instance.mesh == nullptr || instance.mesh->vertices.empty()) continue;
    Box3 bounds;
    const Eigen::Vector3d mesh_lo = instance.mesh->MinBound().cast<double>();
    const Eigen::Vector3d mesh_hi = instance.mesh->MaxBound().cast<double>();
    bounds.center = 0.5 * (mesh_lo + mesh_hi);
    bounds.size = mesh_hi - mesh_lo;
    for (const Eigen::Vector3d& corner : instance.world_from_mesh.Apply(bounds).Corners()) {
      lo = lo.cwiseMin(corner);
      hi = hi.cwiseMax(corner);
    }
  }
  if (!lo.allFinite() || !hi.allFinite()) throw InputError("NavigationMap: the scene has no non-ceiling geometry");

  const double cell = options_.cell_size;
  const double cells_x = std::ceil((hi.x() - lo.x()) / cell) + 2.0;
  const double cells_y = std::ceil((hi.y() - lo.y()) / cell) + 2.0;
  if (cells_x * cells_y > 1e8) {
    throw InputError("NavigationMap: a grid of " + std::to_string(cells_x) + " x " + std::to_string(cells_y) +
                     " cells of " + std::to_string(cell) + " m exceeds 10^8 cells");
  }
  nx_ = static_cast<int>(cells_x);
  ny_ = static_cast<int>(cells_y);
  origin_ = lo.head<2>() - Eigen::Vector2d::Constant(cell);

  const size_t num_cells = size_t(nx_) * ny_;
  top_z_.assign(num_cells, std::numeric_limits<float>::quiet_NaN());
  normal_z_.assign(num_cells, 0.0f);
  // Rays start above everything, except under a lintel: a doorway's box is free air by construction.
  std::vector<double> start_z(num_cells, hi.z() + 0.05);
  for (const Box3& door_in_environment : environment.doors) {
    const Box3 door = world_from_environment.Apply(door_in_environment);
    const double below_lintel = door.ZMax() - 0.01;
    Eigen::Vector2d door_lo = door.center.head<2>(), door_hi = door_lo;
    for (const Eigen::Vector2d& corner : door.BevCorners()) {
      door_lo = door_lo.cwiseMin(corner);
      door_hi = door_hi.cwiseMax(corner);
    }
    const auto to_cell = [&](double v, double o, int n) {
      return static_cast<int>(std::clamp(std::floor((v - o) / cell), 0.0, double(n - 1)));
    };
    const int ix0 = to_cell(door_lo.x(), origin_.x(), nx_), ix1 = to_cell(door_hi.x(), origin_.x(), nx_);
    const int iy0 = to_cell(door_lo.y(), origin_.y(), ny_), iy1 = to_cell(door_hi.y(), origin_.y(), ny_);
    for (int iy = iy0; iy <= iy1; ++iy) {
      for (int ix = ix0; ix <= ix1; ++ix) {
        const Eigen::Vector2d c = CellCenter(ix, iy);
        if (door.Contains(Eigen::Vector3d(c.x(), c.y(), door.center.z()))) {
          start_z[size_t(iy) * nx_ + ix] = std::min(start_z[size_t(iy) * nx_ + ix], below_lintel);
        }
      }
    }
  }
  {
    const EmbreeRenderer renderer(scene, /*include_ceiling=*/false);
    const Eigen::Vector3d down(0.0, 0.0, -1.0);
    tbb::parallel_for(tbb::blocked_range<int>(0, ny_), [&](const tbb::blocked_range<int>& rows) {
      for (int iy = rows.begin(); iy != rows.end(); ++iy) {
        for (int ix = 0; ix < nx_; ++ix) {
          const size_t i = size_t(iy) * nx_ + ix;
          const Eigen::Vector2d xy = CellCenter(ix, iy);
          const double max_t = start_z[i] - lo.z() + 0.05;
          double t = 0.0;
          Eigen::Vector3d normal;
          if (!renderer.CastRay(Eigen::Vector3d(xy.x(), xy.y(), start_z[i]), down, max_t, &t, nullptr, &normal)) {
            continue;
          }
          top_z_[i] = static_cast<float>(start_z[i] - t);
          // A downward ray from outside all geometry only meets upward faces; abs() ignores the winding.
          normal_z_[i] = static_cast<float>(std::abs(normal.z()));
        }
      }
    });
  }

  std::vector<bool> non_floor(num_cells);
  for (size_t i = 0; i < num_cells; ++i) non_floor[i] = !IsFloor(int(i % nx_), int(i / nx_));
  const std::vector<double> squared = SquaredDistanceTransform(non_floor, nx_, ny_);
  clearance_.resize(num_cells);
  for (size_t i = 0; i < num_cells; ++i) {
    // The margin cells are never floor, so every distance is finite.
    clearance_[i] = non_floor[i] ? 0.0f : static_cast<float>(std::sqrt(squared[i]) * cell);
  }
}

Eigen::Vector2d NavigationMap::CellCenter(int ix, int iy) const {
  return origin_ + options_.cell_size * Eigen::Vector2d(ix + 0.5, iy + 0.5);
}

bool NavigationMap::CellOf(const Eigen::Vector2d& xy, int* ix, int* iy) const {
  const double fx = std::floor((xy.x() - origin_.x()) / options_.cell_size);
  const double fy = std::floor((xy.y() - origin_.y()) / options_.cell_size);
  if (!(fx >= 0.0 && fx < nx_ && fy >= 0.0 && fy < ny_)) return false;
  *ix = static_cast<int>(fx);
  *iy = static_cast<int>(fy);
  return true;
}

float NavigationMap::TopZ(int ix, int iy) const { return top_z_[size_t(iy) * nx_ + ix]; }

bool NavigationMap::IsFloor(int ix, int iy) const {
  const float top = TopZ(ix, iy);
  return std::abs(top - floor_z_) <= options_.floor_tolerance;
}

bool NavigationMap::IsSupport(int ix, int iy) const {
  const size_t i = size_t(iy) * nx_ + ix;
  const double height = top_z_[i] - floor_z_;
  return height >= options_.min_support_height && height <= options_.max_support_height &&
         normal_z_[i] >= options_.min_support_normal_z;
}

double NavigationMap::Clearance(int ix, int iy) const { return clearance_[size_t(iy) * nx_ + ix]; }

bool NavigationMap::Allowed(int ix, int iy, double min_clearance) const {
  return ix >= 0 && iy >= 0 && ix < nx_ && iy < ny_ && IsFloor(ix, iy) && Clearance(ix, iy) >= min_clearance;
}

bool NavigationMap::CanMove(int ix, int iy, int dx, int dy, double min_clearance) const {
  if (!Allowed(ix + dx, iy + dy, min_clearance)) return false;
  return dx == 0 || dy == 0 || (Allowed(ix + dx, iy, min_clearance) && Allowed(ix, iy + dy, min_clearance));
}

std::vector<Eigen::Vector2d> NavigationMap::ShortestPath(const Eigen::Vector2d& start, const Eigen::Vector2d& goal,
                                                         double min_clearance) const {
  int sx = 0, sy = 0, gx = 0, gy = 0;
  if (!CellOf(start, &sx, &sy) || !CellOf(goal, &gx, &gy)) return {};
  if (!Allowed(sx, sy, min_clearance) || !Allowed(gx, gy, min_clearance)) return {};

  const size_t num_cells = size_t(nx_) * ny_;
  const auto index = [&](int ix, int iy) { return static_cast<int32_t>(size_t(iy) * nx_ + ix); };
  // Octile distance: admissible and consistent for 8-connected moves of cost 1 and sqrt(2).
  const auto heuristic = [&](int ix, int iy) {
    const int dx = std::abs(ix - gx), dy = std::abs(iy - gy);
    return std::max(dx, dy) + (kSqrt2 - 1.0) * std::min(dx, dy);
  };
  std::vector<double> cost(num_cells, std::numeric_limits<double>::infinity());
  std::vector<int32_t> parent(num_cells, -1);
  std::vector<bool> closed(num_cells, false);
  // (f, cell) with the smaller f first and, among equal f, the smaller cell index: deterministic.
  using Entry = std::pair<double, int32_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
  const int32_t start_index = index(sx, sy), goal_index = index(gx, gy);
  cost[start_index] = 0.0;
  open.emplace(heuristic(sx, sy), start_index);
  while (!open.empty()) {
    const int32_t current = open.top().second;
    open.pop();
    if (closed[current]) continue;
    closed[current] = true;
    if (current == goal_index) break;
    const int cx = current % nx_, cy = current / nx_;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if ((dx == 0 && dy == 0) || !CanMove(cx, cy, dx, dy, min_clearance)) continue;
        const int32_t next = index(cx + dx, cy + dy);
        if (closed[next]) continue;
        const double next_cost = cost[current] + (dx != 0 && dy != 0 ? kSqrt2 : 1.0);
        if (next_cost < cost[next]) {
          cost[next] = next_cost;
          parent[next] = current;
          open.emplace(next_cost + heuristic(cx + dx, cy + dy), next);
        }
      }
    }
  }
  if (!closed[goal_index]) return {};
  std::vector<Eigen::Vector2d> path;
  for (int32_t i = goal_index; i != -1; i = parent[i]) path.push_back(CellCenter(i % nx_, i / nx_));
  std::reverse(path.begin(), path.end());
  return path;
}

std::vector<bool> NavigationMap::ReachableFrom(const Eigen::Vector2d& start, double min_clearance) const {
  std::vector<bool> reached(size_t(nx_) * ny_, false);
  int sx = 0, sy = 0;
  if (!CellOf(start, &sx, &sy) || !Allowed(sx, sy, min_clearance)) return reached;
  std::vector<int32_t> stack = {static_cast<int32_t>(size_t(sy) * nx_ + sx)};
  reached[stack.back()] = true;
  while (!stack.empty()) {
    const int32_t current = stack.back();
    stack.pop_back();
    const int cx = current % nx_, cy = current / nx_;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if ((dx == 0 && dy == 0) || !CanMove(cx, cy, dx, dy, min_clearance)) continue;
        const int32_t next = static_cast<int32_t>(size_t(cy + dy) * nx_ + cx + dx);
        if (reached[next]) continue;
        reached[next] = true;
        stack.push_back(next);
      }
    }
  }
  return reached;
}

bool NavigationMap::FootprintRests(const Box3& box) const {
  double x_lo = std::numeric_limits<double>::infinity(), y_lo = x_lo, x_hi = -x_lo, y_hi = -x_lo;
  for (const Eigen::Vector2d& corner : box.BevCorners()) {
    x_lo = std::min(x_lo, corner.x());
    x_hi = std::max(x_hi, corner.x());
    y_lo = std::min(y_lo, corner.y());
    y_hi = std::max(y_hi, corner.y());
  }
  int ix0 = 0, iy0 = 0, ix1 = 0, iy1 = 0, center_x = 0, center_y = 0;
  if (!CellOf({x_lo, y_lo}, &ix0, &iy0) || !CellOf({x_hi, y_hi}, &ix1, &iy1) ||
      !CellOf(box.center.head<2>(), &center_x, &center_y)) {
    return false;
  }
  // The footprint is the cells whose centres the rotated rectangle covers, or the centre's cell
  // for a box smaller than a cell.
  std::vector<std::pair<int, int>> cells;
  const double hx = 0.5 * box.size.x(), hy = 0.5 * box.size.y();
  for (int iy = iy0; iy <= iy1; ++iy) {
    for (int ix = ix0; ix <= ix1; ++ix) {
      const Eigen::Vector2d c = CellCenter(ix, iy);
      const Eigen::Vector3d local = box.ToBoxFrame(Eigen::Vector3d(c.x(), c.y(), box.center.z()));
      if (std::abs(local.x()) <= hx && std::abs(local.y()) <= hy) cells.emplace_back(ix, iy);
    }
  }
  if (cells.empty()) cells.emplace_back(center_x, center_y);

  const double base = box.ZMin();
  const double tolerance = options_.floor_tolerance;
  if (std::abs(base - floor_z_) <= tolerance) {
    return std::all_of(cells.begin(), cells.end(), [&](const auto& c) { return IsFloor(c.first, c.second); });
  }
  return std::all_of(cells.begin(), cells.end(), [&](const auto& c) {
    return IsSupport(c.first, c.second) && std::abs(TopZ(c.first, c.second) - base) <= tolerance;
  });
}

}  // namespace smnet::sim
