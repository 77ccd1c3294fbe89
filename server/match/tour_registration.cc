#include "server/match/tour_registration.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <tuple>

#include <unsupported/Eigen/FFT>

#include "common/angles.h"
#include "common/error.h"

namespace smnet::match {
namespace {

// Fewer structure points than this in a tour give no usable registration.
constexpr size_t kMinStructurePoints = 30;
// Bins of the direction histograms over [0, pi): one degree each.
constexpr int kDirectionBins = 180;
// Peaks of the yaw correlation closer than this are one peak, bins (degrees).
constexpr int kYawPeakSeparation = 4;
// Without any wall direction, yaws are tried every this many degrees.
constexpr int kFallbackYawStepDegrees = 10;
// Largest side of the FFT grid; a larger extent coarsens the cells.
constexpr int kMaxFftSide = 1024;
// Most cells of a nearest-structure map; a larger extent coarsens them.
constexpr int64_t kMaxMapCells = 16'000'000;
// Two refined hypotheses this close are one (radians, metres); hypotheses this far apart differ.
constexpr double kSameYaw = 1.0 * M_PI / 180.0, kSameShiftM = 0.1;
// Structure points of the support in Polish's grid search.
constexpr size_t kPolishPoints = 1500;
constexpr double kDistinctYaw = 5.0 * M_PI / 180.0, kDistinctShiftM = 0.5;

using Vec2 = Eigen::Vector2d;
using Complex = std::complex<float>;

Vec2 Apply2d(const Yaw3d& t, const Vec2& p) {
  const double c = std::cos(t.yaw), s = std::sin(t.yaw);
  return Vec2(c * p.x() - s * p.y() + t.translation.x(), s * p.x() + c * p.y() + t.translation.y());
}

// One tour's structure in plan view: its points, an evenly strided subset for ICP and support, a map of the
// nearest structure point of every cell within reach, and its histogram of wall directions.
struct Plan {
  const TourGeometry* geometry = nullptr;
  std::vector<Vec2> points;
  std::vector<Vec2> subset;
  // subset holds every subset_stride-th point.
  size_t subset_stride = 1;
  Vec2 lo = Vec2::Zero(), hi = Vec2::Zero();
  Vec2 origin = Vec2::Zero();
  double cell = 0.05;
  int64_t nx = 0, ny = 0;
  // Per cell, the index in `points` of its nearest structure point, or -1 when there is none.
  std::vector<int32_t> nearest;
  // Per structure point, the unit normal of the wall through it (zero where the structure is no line).
  std::vector<Vec2> normals;
  std::array<double, kDirectionBins> directions{};

  Plan(const TourGeometry& g, const TourRegistrationOptions& options) : geometry(&g), points(g.structure()) {
    if (points.empty()) return;
    subset_stride = std::max<size_t>(1, (points.size() + options.max_points - 1) / options.max_points);
    for (size_t i = 0; i < points.size(); i += subset_stride) subset.push_back(points[i]);
    lo = hi = points.front();
    for (const Vec2& p : points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const double reach = 4.0 * options.inlier_distance_m;
    origin = lo - Vec2::Constant(reach + g.cell_m());
    const Vec2 extent = hi - lo + Vec2::Constant(2.0 * (reach + g.cell_m()));
    cell = std::max(g.cell_m(), std::sqrt(extent.x() * extent.y() / static_cast<double>(kMaxMapCells)));
    nx = static_cast<int64_t>(extent.x() / cell) + 1;
    ny = static_cast<int64_t>(extent.y() / cell) + 1;
    BuildNearest();
    BuildDirections(options.direction_radius_m);
  }

  int64_t CellOf(const Vec2& p) const {
    const double fx = (p.x() - origin.x()) / cell, fy = (p.y() - origin.y()) / cell;
    if (!(fx >= 0.0 && fy >= 0.0)) return -1;
    const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
    return ix < nx && iy < ny ? iy * nx + ix : -1;
  }

  // The nearest structure point to `p` within `distance`, or -1.
  int32_t Nearest(const Vec2& p, double distance) const {
    const int64_t c = CellOf(p);
    if (c < 0) return -1;
    const int32_t k = nearest[static_cast<size_t>(c)];
    return k >= 0 && (points[static_cast<size_t>(k)] - p).norm() <= distance ? k : -1;
  }

  // Every cell's nearest structure point by two raster passes that each take the nearer of the
  // neighbours' points (Danielsson's propagation): within a cell of exact, in time linear in the cells.
  void BuildNearest() {
    nearest.assign(static_cast<size_t>(nx * ny), -1);
    for (size_t k = 0; k < points.size(); ++k) {
      const int64_t c = CellOf(points[k]);
      if (c >= 0 && nearest[static_cast<size_t>(c)] < 0) nearest[static_cast<size_t>(c)] = static_cast<int32_t>(k);
    }
    auto relax = [&](int64_t x, int64_t y, int64_t nx_, int64_t ny_) {
      if (nx_ < 0 || ny_ < 0 || nx_ >= nx || ny_ >= ny) return;
      const int32_t candidate = nearest[static_cast<size_t>(ny_ * nx + nx_)];
      if (candidate < 0) return;
      int32_t& mine = nearest[static_cast<size_t>(y * nx + x)];
      const Vec2 centre = origin + cell * Vec2(static_cast<double>(x) + 0.5, static_cast<double>(y) + 0.5);
      if (mine < 0 || (points[static_cast<size_t>(candidate)] - centre).squaredNorm() <
                          (points[static_cast<size_t>(mine)] - centre).squaredNorm()) {
        mine = candidate;
      }
    };
    for (int64_t y = 0; y < ny; ++y) {
      for (int64_t x = 0; x < nx; ++x) {
        relax(x, y, x - 1, y);
        relax(x, y, x - 1, y - 1);
        relax(x, y, x, y - 1);
        relax(x, y, x + 1, y - 1);
      }
      for (int64_t x = nx - 1; x >= 0; --x) relax(x, y, x + 1, y);
    }
    for (int64_t y = ny - 1; y >= 0; --y) {
      for (int64_t x = nx - 1; x >= 0; --x) {
        relax(x, y, x + 1, y);
        relax(x, y, x + 1, y + 1);
        relax(x, y, x, y + 1);
        relax(x, y, x - 1, y + 1);
      }
      for (int64_t x = 0; x < nx; ++x) relax(x, y, x - 1, y);
    }
  }

  // Each structure point's wall direction: the principal axis of the structure points within `radius`
  // when the structure there is a line (second moment at least 4 times the first). The normals serve ICP;
  // the subset's directions vote into the histogram over [0, pi).
  void BuildDirections(double radius) {
    std::vector<char> occupied(static_cast<size_t>(nx * ny), 0);
    for (const Vec2& p : points) {
      if (const int64_t c = CellOf(p); c >= 0) occupied[static_cast<size_t>(c)] = 1;
    }
    const int64_t k = std::max<int64_t>(1, static_cast<int64_t>(std::ceil(radius / cell)));
    auto direction = [&](const Vec2& p) -> std::optional<double> {
      const int64_t c = CellOf(p);
      if (c < 0) return std::nullopt;
      const int64_t cx = c % nx, cy = c / nx;
      double n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
      for (int64_t y = std::max<int64_t>(0, cy - k); y <= std::min(ny - 1, cy + k); ++y) {
        for (int64_t x = std::max<int64_t>(0, cx - k); x <= std::min(nx - 1, cx + k); ++x) {
          if (!occupied[static_cast<size_t>(y * nx + x)] || (x - cx) * (x - cx) + (y - cy) * (y - cy) > k * k) continue;
          const double u = static_cast<double>(x - cx), v = static_cast<double>(y - cy);
          n += 1;
          sx += u;
          sy += v;
          sxx += u * u;
          syy += v * v;
          sxy += u * v;
        }
      }
      if (n < 4) return std::nullopt;
      const double cxx = sxx / n - (sx / n) * (sx / n), cyy = syy / n - (sy / n) * (sy / n);
      const double cxy = sxy / n - (sx / n) * (sy / n);
      const double mean = 0.5 * (cxx + cyy), spread = std::sqrt(0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy);
      if (mean + spread < 4.0 * (mean - spread)) return std::nullopt;
      double angle = 0.5 * std::atan2(2.0 * cxy, cxx - cyy);
      if (angle < 0) angle += M_PI;
      return angle;
    };
    normals.assign(points.size(), Vec2::Zero());
    std::array<double, kDirectionBins> votes{};
    for (size_t i = 0; i < points.size(); ++i) {
      const std::optional<double> angle = direction(points[i]);
      if (!angle) continue;
      normals[i] = Vec2(-std::sin(*angle), std::cos(*angle));
      if (i % subset_stride == 0) {
        votes[static_cast<size_t>(std::min(kDirectionBins - 1, static_cast<int>(*angle / M_PI * kDirectionBins)))] += 1;
      }
    }
    // Smoothed circularly by [1 2 1] / 4, twice.
    for (int pass = 0; pass < 2; ++pass) {
      for (int b = 0; b < kDirectionBins; ++b) {
        directions[static_cast<size_t>(b)] =
            0.25 * votes[static_cast<size_t>((b + kDirectionBins - 1) % kDirectionBins)] +
            0.5 * votes[static_cast<size_t>(b)] + 0.25 * votes[static_cast<size_t>((b + 1) % kDirectionBins)];
      }
      votes = directions;
    }
  }
};

// A hypothesis and its support.
struct Scored {
  Yaw3d b_from_a;
  double inlier_fraction = 0.0;
  double overlap_fraction = 0.0;
};

// In-place 2D FFT of an n x n row-major grid.
void Fft2d(std::vector<Complex>* grid, int n, bool inverse) {
  Eigen::FFT<float> fft;
  std::vector<Complex> line(static_cast<size_t>(n)), out(static_cast<size_t>(n));
  for (int pass = 0; pass < 2; ++pass) {
    for (int r = 0; r < n; ++r) {
      for (int c = 0; c < n; ++c) {
        line[static_cast<size_t>(c)] = pass == 0 ? (*grid)[static_cast<size_t>(r * n + c)] : (*grid)[static_cast<size_t>(c * n + r)];
      }
      if (inverse) {
        fft.inv(out, line);
      } else {
        fft.fwd(out, line);
      }
      for (int c = 0; c < n; ++c) {
        if (pass == 0) {
          (*grid)[static_cast<size_t>(r * n + c)] = out[static_cast<size_t>(c)];
        } else {
          (*grid)[static_cast<size_t>(c * n + r)] = out[static_cast<size_t>(c)];
        }
      }
    }
  }
}

bool Same(const Yaw3d& x, const Yaw3d& y, double yaw, double shift) {
  return std::abs(WrapAngle(x.yaw - y.yaw)) <= yaw && (x.translation - y.translation).head<2>().norm() <= shift;
}

}  // namespace

void TourRegistrationOptions::Check() const {
  CheckOptionPositive("TourRegistrationOptions", "coarse_cell_m", coarse_cell_m);
  CheckOptionRange("TourRegistrationOptions", "yaw_peaks", yaw_peaks, 1, 45);
  CheckOptionRange("TourRegistrationOptions", "translation_peaks", translation_peaks, 1, 64);
  CheckOptionRange("TourRegistrationOptions", "refine_hypotheses", refine_hypotheses, 1, 1000);
  CheckOptionPositive("TourRegistrationOptions", "direction_radius_m", direction_radius_m);
  CheckOptionPositive("TourRegistrationOptions", "inlier_distance_m", inlier_distance_m);
  CheckOptionRange("TourRegistrationOptions", "icp_iterations", icp_iterations, 0, 1000);
  CheckOptionRange("TourRegistrationOptions", "max_points", max_points, 100, 1'000'000);
  CheckOptionRange("TourRegistrationOptions", "min_inlier_fraction", min_inlier_fraction, 0.0, 1.0);
  CheckOptionRange("TourRegistrationOptions", "min_overlap_fraction", min_overlap_fraction, 0.0, 1.0);
  CheckOptionRange("TourRegistrationOptions", "ambiguity_margin", ambiguity_margin, 0.0, 1.0);
  CheckOptionRange("TourRegistrationOptions", "prefer_objects_margin", prefer_objects_margin, 0.0, 1.0);
}

void ReadOptions(const OptionsNode& node, TourRegistrationOptions* options) {
  node.Get("coarse_cell_m", &options->coarse_cell_m);
  node.Get("yaw_peaks", &options->yaw_peaks);
  node.Get("translation_peaks", &options->translation_peaks);
  node.Get("refine_hypotheses", &options->refine_hypotheses);
  node.Get("direction_radius_m", &options->direction_radius_m);
  node.Get("inlier_distance_m", &options->inlier_distance_m);
  node.Get("icp_iterations", &options->icp_iterations);
  node.Get("max_points", &options->max_points);
  node.Get("min_inlier_fraction", &options->min_inlier_fraction);
  node.Get("min_overlap_fraction", &options->min_overlap_fraction);
  node.Get("ambiguity_margin", &options->ambiguity_margin);
  node.Get("prefer_objects_margin", &options->prefer_objects_margin);
}

std::string TourRegistrationResult::BriefReport() const {
  char text[320];
  const char* from = source == Source::kObjects ? "objects" : source == Source::kStructure ? "structure" : "none";
  if (!ok) {
    std::snprintf(text, sizeof(text), "not aligned: %s (best support %.2f over %.0f%% shared, runner-up %.2f, %d hypotheses)",
                  failure.c_str(), inlier_fraction, 100.0 * overlap_fraction, runner_up_fraction, hypotheses);
  } else {
    std::snprintf(text, sizeof(text),
                  "b_from_a from the %s: yaw %.2f deg, translation (%.3f, %.3f, %.3f) m; support %.2f over %.0f%% "
                  "shared, runner-up %.2f, objects' %.2f, %d hypotheses",
                  from, b_from_a.yaw * kRadiansToDegrees, b_from_a.translation.x(), b_from_a.translation.y(),
                  b_from_a.translation.z(), inlier_fraction, 100.0 * overlap_fraction, runner_up_fraction,
                  objects_fraction, hypotheses);
  }
  return text;
}

struct TourRegistration::Impl {
  TourRegistrationOptions options;
  Plan a, b;
  double dz = 0.0;

  Impl(const TourGeometry& ga, const TourGeometry& gb, const TourRegistrationOptions& o)
      : options(o), a(ga, o), b(gb, o), dz(gb.floor_z() - ga.floor_z()) {}

  bool Usable() const { return a.points.size() >= kMinStructurePoints && b.points.size() >= kMinStructurePoints; }

  // The share of `from`'s subset that lands where `to` saw anything, and of those, the share supported.
  void OneWay(const Plan& from, const Plan& to, const Yaw3d& to_from, double* inliers, double* overlap) const {
    int64_t shared = 0, supported = 0;
    for (const Vec2& p : from.subset) {
      const Vec2 q = Apply2d(to_from, p);
      if (!to.geometry->Covers(q)) continue;
      ++shared;
      if (to.Nearest(q, options.inlier_distance_m) >= 0) ++supported;
    }
    *overlap = from.subset.empty() ? 0.0 : static_cast<double>(shared) / static_cast<double>(from.subset.size());
    *inliers = shared > 0 ? static_cast<double>(supported) / static_cast<double>(shared) : 0.0;
  }

  // The tour with less structure, the other, and the transform from the first's frame to the other's:
  // supports are measured this way, so that a tour that saw more (walls the other saw only from afar,
  // rooms it alone entered) is not held against a transform.
  struct Direction {
    const Plan* from;
    const Plan* to;
    Yaw3d to_from;
  };
  Direction SmallerToOther(const Yaw3d& b_from_a) const {
    if (a.points.size() <= b.points.size()) return {&a, &b, b_from_a};
    return {&b, &a, b_from_a.Inverse()};
  }

  Scored Score(const Yaw3d& b_from_a) const {
    const Direction d = SmallerToOther(b_from_a);
    double inliers, overlap;
    OneWay(*d.from, *d.to, d.to_from, &inliers, &overlap);
    return {b_from_a, inliers, overlap};
  }

  // The share of a sparser subset of the smaller structure (at most kPolishPoints) within `distance` of the
  // other's, at `b_from_a` as it is, wherever the other tour saw: a cheap support.
  double SparseSupport(const Yaw3d& b_from_a, double distance) const {
    const Direction d = SmallerToOther(b_from_a);
    const size_t stride = std::max<size_t>(1, d.from->subset.size() / kPolishPoints);
    int64_t count = 0, total = 0;
    for (size_t i = 0; i < d.from->subset.size(); i += stride, ++total) {
      count += d.to->Nearest(Apply2d(d.to_from, d.from->subset[i]), distance) >= 0 ? 1 : 0;
    }
    return total > 0 ? static_cast<double>(count) / static_cast<double>(total) : 0.0;
  }

  // ICP in plan view, point to line where B's structure is a wall (point to point elsewhere),
  // correspondences within 2, 1, then 0.5 times inlier_distance_m (Polish brought it within about
  // one), each weighted by Tukey's biweight of its distance so that structure only one tour holds barely
  // pulls. Each step solves the least squares
  // linearised in (yaw, x, y).
  Yaw3d Refine(Yaw3d t) const {
    t.translation.z() = dz;
    for (const double scale : {2.0, 1.0, 0.5}) {
      const double reach = scale * options.inlier_distance_m;
      for (int iteration = 0; iteration < options.icp_iterations; ++iteration) {
        Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
        Eigen::Vector3d g = Eigen::Vector3d::Zero();
        int used = 0;
        for (const Vec2& p : a.subset) {
          const Vec2 moved = Apply2d(t, p);
          const int32_t k = b.Nearest(moved, reach);
          if (k < 0) continue;
          const Vec2& q = b.points[static_cast<size_t>(k)];
          const double u = (q - moved).squaredNorm() / (reach * reach);
          const double w = (1.0 - u) * (1.0 - u);
          const Vec2 lever(-(moved.y() - t.translation.y()), moved.x() - t.translation.x());
          auto add_row = [&](const Vec2& direction) {
            const Eigen::Vector3d j(direction.dot(lever), direction.x(), direction.y());
            h += w * j * j.transpose();
            g += w * j * direction.dot(q - moved);
          };
          const Vec2& normal = b.normals[static_cast<size_t>(k)];
          if (normal.squaredNorm() > 0.5) {
            add_row(normal);
          } else {
            add_row(Vec2::UnitX());
            add_row(Vec2::UnitY());
          }
          ++used;
        }
        if (used < 3) return t;
        h.diagonal().array() += 1e-9;
        const Eigen::Vector3d step = h.ldlt().solve(g);
        if (!step.allFinite()) return t;
        // R(yaw + d) p + t + dt: the yaw and the translation take the step as they are.
        t.yaw = WrapAngle(t.yaw + step.x());
        t.translation.head<2>() += step.tail<2>();
        if (std::abs(step.x()) < 1e-6 && step.tail<2>().norm() < 1e-5) break;
      }
    }
    return t;
  }

  // The best supported of a grid around `start` (yaw within 1 degree by halves, plan-view shift within
  // 0.2 m by 5 cm: about a cell of the FFT search), by SparseSupport within half the inlier distance, so
  // that ICP starts in the right basin.
  Yaw3d Polish(const Yaw3d& start) const {
    Yaw3d best = start;
    double best_support = -1.0;
    for (int dyaw = -2; dyaw <= 2; ++dyaw) {
      for (int dx = -4; dx <= 4; ++dx) {
        for (int dy = -4; dy <= 4; ++dy) {
          const Yaw3d t(start.yaw + 0.5 * dyaw * M_PI / 180.0, start.translation + Eigen::Vector3d(0.05 * dx, 0.05 * dy, 0.0));
          const double support = SparseSupport(t, 0.5 * options.inlier_distance_m);
          if (support > best_support) {
            best_support = support;
            best = t;
          }
        }
      }
    }
    return best;
  }

  // The better supported of `start` and its refinement (from the polished start).
  Scored RefineAndScore(const Yaw3d& start) const {
    Yaw3d level = start;
    level.translation.z() = dz;
    const Scored before = Score(level);
    const Scored after = Score(Refine(Polish(level)));
    return after.inlier_fraction >= before.inlier_fraction ? after : before;
  }

  // Yaws whose correlation of the direction histograms peaks, each at psi and psi + pi, radians.
  std::vector<double> YawHypotheses() const {
    std::array<double, kDirectionBins> correlation{};
    for (int d = 0; d < kDirectionBins; ++d) {
      for (int t = 0; t < kDirectionBins; ++t) {
        correlation[static_cast<size_t>(d)] +=
            a.directions[static_cast<size_t>(t)] * b.directions[static_cast<size_t>((t + d) % kDirectionBins)];
      }
    }
    std::vector<double> yaws;
    std::array<char, kDirectionBins> taken{};
    for (int peak = 0; peak < options.yaw_peaks; ++peak) {
      int best = -1;
      for (int d = 0; d < kDirectionBins; ++d) {
        if (!taken[static_cast<size_t>(d)] && correlation[static_cast<size_t>(d)] > 0 &&
            (best < 0 || correlation[static_cast<size_t>(d)] > correlation[static_cast<size_t>(best)])) {
          best = d;
        }
      }
      if (best < 0) break;
      for (int d = best - kYawPeakSeparation; d <= best + kYawPeakSeparation; ++d) {
        taken[static_cast<size_t>((d + kDirectionBins) % kDirectionBins)] = 1;
      }
      const double left = correlation[static_cast<size_t>((best + kDirectionBins - 1) % kDirectionBins)];
      const double mid = correlation[static_cast<size_t>(best)];
      const double right = correlation[static_cast<size_t>((best + 1) % kDirectionBins)];
      const double curvature = left - 2.0 * mid + right;
      const double offset = curvature < 0 ? 0.5 * (left - right) / curvature : 0.0;
      const double psi = (best + 0.5 + offset) * M_PI / kDirectionBins;
      yaws.push_back(psi);
      yaws.push_back(psi + M_PI);
    }
    if (yaws.empty()) {
      for (int degrees = 0; degrees < 360; degrees += kFallbackYawStepDegrees) yaws.push_back(degrees * M_PI / 180.0);
    }
    return yaws;
  }

  // For each yaw, the translations at the peaks of the cross-correlation of the structure images.
  std::vector<Yaw3d> Hypotheses() const {
    const std::vector<double> yaws = YawHypotheses();
    const double diag_a = (a.hi - a.lo).norm(), diag_b = (b.hi - b.lo).norm();
    double cell = options.coarse_cell_m;
    int n = 16;
    while (n < (diag_a + diag_b) / cell + 4) n *= 2;
    if (n > kMaxFftSide) {
      cell *= static_cast<double>(n) / kMaxFftSide;
      n = kMaxFftSide;
    }
    const size_t n2 = static_cast<size_t>(n) * static_cast<size_t>(n);
    auto raster = [&](const std::vector<Vec2>& points, const Vec2& origin, std::vector<Complex>* image) {
      image->assign(n2, Complex(0.0f, 0.0f));
      for (const Vec2& p : points) {
        const int x = static_cast<int>((p.x() - origin.x()) / cell), y = static_cast<int>((p.y() - origin.y()) / cell);
        if (x >= 0 && y >= 0 && x < n && y < n) (*image)[static_cast<size_t>(y * n + x)] += 1.0f;
      }
    };
    // B's image, blurred by [1 2 1] x [1 2 1] so that a hypothesis a cell off still correlates.
    std::vector<Complex> image_b, blurred(n2, Complex(0.0f, 0.0f));
    raster(b.points, b.lo, &image_b);
    const int wb = static_cast<int>((b.hi.x() - b.lo.x()) / cell) + 2, hb = static_cast<int>((b.hi.y() - b.lo.y()) / cell) + 2;
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x < n; ++x) {
        float sum = 0.0f;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            const int u = x + dx, v = y + dy;
            if (u < 0 || v < 0 || u >= n || v >= n) continue;
            sum += static_cast<float>((2 - std::abs(dx)) * (2 - std::abs(dy))) * image_b[static_cast<size_t>(v * n + u)].real();
          }
        }
        blurred[static_cast<size_t>(y * n + x)] = Complex(sum, 0.0f);
      }
    }
    Fft2d(&blurred, n, false);

    std::vector<Yaw3d> hypotheses;
    std::vector<Vec2> turned(a.points.size());
    std::vector<Complex> image_a;
    for (const double yaw : yaws) {
      const Eigen::Rotation2Dd rotation(yaw);
      Vec2 lo = Vec2::Constant(std::numeric_limits<double>::max());
      for (size_t k = 0; k < a.points.size(); ++k) {
        turned[k] = rotation * a.points[k];
        lo = lo.cwiseMin(turned[k]);
      }
      raster(turned, lo, &image_a);
      Fft2d(&image_a, n, false);
      for (size_t k = 0; k < n2; ++k) image_a[k] = std::conj(image_a[k]) * blurred[k];
      Fft2d(&image_a, n, true);
      std::vector<float> correlation(n2);
      for (size_t k = 0; k < n2; ++k) correlation[k] = image_a[k].real();
      for (int peak = 0; peak < options.translation_peaks; ++peak) {
        const size_t best = static_cast<size_t>(std::max_element(correlation.begin(), correlation.end()) - correlation.begin());
        if (!(correlation[best] > 0.0f)) break;
        int sx = static_cast<int>(best % static_cast<size_t>(n)), sy = static_cast<int>(best / static_cast<size_t>(n));
        for (int dy = -2; dy <= 2; ++dy) {
          for (int dx = -2; dx <= 2; ++dx) {
            correlation[static_cast<size_t>(((sy + dy + n) % n) * n + (sx + dx + n) % n)] = 0.0f;
          }
        }
        // A shift of s cells puts A's cell i on B's cell i + s; shifts past B's image wrap from negative ones.
        if (sx >= wb) sx -= n;
        if (sy >= hb) sy -= n;
        const Vec2 shift = b.lo - lo + cell * Vec2(sx, sy);
        hypotheses.emplace_back(yaw, Eigen::Vector3d(shift.x(), shift.y(), dz));
      }
    }
    return hypotheses;
  }
};

TourRegistration::TourRegistration(const TourGeometry& a, const TourGeometry& b, const TourRegistrationOptions& options) {
  options.Check();
  impl_ = std::make_unique<Impl>(a, b, options);
}

TourRegistration::~TourRegistration() = default;
TourRegistration::TourRegistration(TourRegistration&&) noexcept = default;
TourRegistration& TourRegistration::operator=(TourRegistration&&) noexcept = default;

TourRegistrationResult TourRegistration::Verify(const Yaw3d& b_from_a) const {
  const Impl& s = *impl_;
  TourRegistrationResult result;
  result.hypotheses = 1;
  if (!s.Usable()) {
    result.failure = "too little structure in a tour";
    return result;
  }
  const Scored scored = s.RefineAndScore(b_from_a);
  result.inlier_fraction = scored.inlier_fraction;
  result.overlap_fraction = scored.overlap_fraction;
  result.objects_fraction = scored.inlier_fraction;
  result.ok = scored.inlier_fraction >= s.options.min_inlier_fraction &&
              scored.overlap_fraction >= s.options.min_overlap_fraction;
  if (result.ok) {
    result.b_from_a = scored.b_from_a;
    result.source = TourRegistrationResult::Source::kObjects;
  } else {
    result.failure = "the structure does not support the transform";
  }
  return result;
}

TourRegistrationResult TourRegistration::Align(const std::optional<Yaw3d>& objects_b_from_a) const {
  const Impl& s = *impl_;
  const TourRegistrationOptions& options = s.options;
  TourRegistrationResult result;
  result.objects_fraction = std::numeric_limits<double>::quiet_NaN();
  if (!s.Usable()) {
    result.failure = "too little structure in a tour";
    return result;
  }
  // Every hypothesis refined and scored; converged duplicates kept once.
  std::vector<Scored> scored;
  auto add = [&](const Yaw3d& start) -> Scored {
    const Scored candidate = s.RefineAndScore(start);
    for (const Scored& known : scored) {
      if (Same(known.b_from_a, candidate.b_from_a, kSameYaw, kSameShiftM)) return candidate;
    }
    scored.push_back(candidate);
    return candidate;
  };
  std::optional<Scored> objects;
  if (objects_b_from_a) objects = add(*objects_b_from_a);
  // The raw hypotheses ranked by their support within a coarse cell; the best refine_hypotheses are refined.
  std::vector<std::pair<double, Yaw3d>> ranked;
  for (const Yaw3d& hypothesis : s.Hypotheses()) ranked.emplace_back(s.SparseSupport(hypothesis, options.coarse_cell_m), hypothesis);
  std::stable_sort(ranked.begin(), ranked.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
  if (ranked.size() > static_cast<size_t>(options.refine_hypotheses)) ranked.resize(static_cast<size_t>(options.refine_hypotheses));
  for (const auto& [support, hypothesis] : ranked) add(hypothesis);
  result.hypotheses = static_cast<int>(scored.size());
  auto eligible = [&](const Scored& x) { return x.overlap_fraction >= options.min_overlap_fraction; };
  const Scored* best = nullptr;
  for (const Scored& x : scored) {
    if (eligible(x) && (best == nullptr || x.inlier_fraction > best->inlier_fraction)) best = &x;
  }
  if (best == nullptr) {
    result.failure = "the tours share too little structure";
    return result;
  }
  for (const Scored& x : scored) {
    if (eligible(x) && !Same(x.b_from_a, best->b_from_a, kDistinctYaw, kDistinctShiftM)) {
      result.runner_up_fraction = std::max(result.runner_up_fraction, x.inlier_fraction);
    }
  }
  if (objects) result.objects_fraction = objects->inlier_fraction;
  const bool objects_hold = objects && eligible(*objects) && objects->inlier_fraction >= options.min_inlier_fraction &&
                            objects->inlier_fraction >= best->inlier_fraction - options.prefer_objects_margin;
  const Scored& chosen = objects_hold ? *objects : *best;
  result.inlier_fraction = chosen.inlier_fraction;
  result.overlap_fraction = chosen.overlap_fraction;
  if (objects_hold) {
    result.ok = true;
    result.source = TourRegistrationResult::Source::kObjects;
  } else if (best->inlier_fraction < options.min_inlier_fraction) {
    result.failure = "no transform is supported by the structure";
  } else if (result.runner_up_fraction > best->inlier_fraction - options.ambiguity_margin) {
    result.failure = "the structure fits two different transforms about as well";
  } else {
    result.ok = true;
    result.source = TourRegistrationResult::Source::kStructure;
  }
  if (result.ok) result.b_from_a = chosen.b_from_a;
  return result;
}

}  // namespace smnet::match
