#include "common/box_iou.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <tuple>

namespace smnet {
namespace {

// A convex polygon, counter-clockwise. Each clip step turns n vertices into at most 1.5 n even when
// round-off makes the side tests alternate, so a quad clipped four times needs at most 19.
struct Polygon {
  std::array<Eigen::Vector2d, 20> vertices;
  int size = 0;
};

// Bird's-eye corners of `box` relative to `origin`, so that clipping works on small coordinates.
Polygon RelativeBevCorners(const Box3& box, const Eigen::Vector2d& origin) {
  Polygon polygon;
  for (const Eigen::Vector2d& corner : box.BevCorners()) polygon.vertices[polygon.size++] = corner - origin;
  return polygon;
}

double Cross(const Eigen::Vector2d& u, const Eigen::Vector2d& v) { return u.x() * v.y() - u.y() * v.x(); }

// Clips `subject` to the half-plane left of the directed line p -> q (one Sutherland-Hodgman step).
// An intersection is only computed between vertices on strictly opposite sides, so the divisor is
// never zero, even for edges parallel to the line.
Polygon ClipByHalfPlane(const Polygon& subject, const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  Polygon clipped;
  const Eigen::Vector2d direction = q - p;
  for (int i = 0; i < subject.size; ++i) {
    const Eigen::Vector2d& start = subject.vertices[i];
    const Eigen::Vector2d& end = subject.vertices[(i + 1) % subject.size];
    const double d_start = Cross(direction, start - p);
    const double d_end = Cross(direction, end - p);
    if (d_start >= 0.0) clipped.vertices[clipped.size++] = start;
    if ((d_start >= 0.0) != (d_end >= 0.0)) {
      const double t = d_start / (d_start - d_end);
      clipped.vertices[clipped.size++] = start + t * (end - start);
    }
  }
  return clipped;
}

double ShoelaceArea(const Polygon& polygon) {
  double twice_area = 0.0;
  for (int i = 0; i < polygon.size; ++i) {
    twice_area += Cross(polygon.vertices[i], polygon.vertices[(i + 1) % polygon.size]);
  }
  return 0.5 * twice_area;
}

// Half extents along x and y of the axis-aligned rectangle around the yaw-rotated rectangle of `box`.
Eigen::Vector2d BevHalfExtents(const Box3& box) {
  const double c = std::abs(std::cos(box.yaw)), s = std::abs(std::sin(box.yaw));
  const double hx = 0.5 * box.size.x(), hy = 0.5 * box.size.y();
  return Eigen::Vector2d(c * hx + s * hy, s * hx + c * hy);
}

// Overlap length of the intervals [a_lo, a_hi] and [b_lo, b_hi]; <= 0 when they are disjoint.
double IntervalOverlap(double a_lo, double a_hi, double b_lo, double b_hi) {
  return std::min(a_hi, b_hi) - std::max(a_lo, b_lo);
}

}  // namespace

double BevIntersectionArea(const Box3& a, const Box3& b) {
  // Disjoint bounding rectangles give exactly 0, instead of the sliver round-off clipping can leave.
  const Eigen::Vector2d reach = BevHalfExtents(a) + BevHalfExtents(b);
  if (std::abs(a.center.x() - b.center.x()) >= reach.x() || std::abs(a.center.y() - b.center.y()) >= reach.y()) {
    return 0.0;
  }
  // Clipping in an order fixed by the boxes' values makes the result exactly symmetric in a and b.
  const auto key = [](const Box3& box) {
    return std::make_tuple(box.center.x(), box.center.y(), box.size.x(), box.size.y(), box.yaw);
  };
  const bool swap = key(b) < key(a);
  const Box3& subject_box = swap ? b : a;
  const Box3& clip_box = swap ? a : b;
  const Eigen::Vector2d origin = 0.5 * (a.center.head<2>() + b.center.head<2>());

  Polygon polygon = RelativeBevCorners(subject_box, origin);
  const Polygon clip = RelativeBevCorners(clip_box, origin);
  for (int i = 0; i < clip.size && polygon.size > 0; ++i) {
    polygon = ClipByHalfPlane(polygon, clip.vertices[i], clip.vertices[(i + 1) % clip.size]);
  }
  return std::max(0.0, ShoelaceArea(polygon));
}

double BoxIoU3D(const Box3& a, const Box3& b) {
  const double height = IntervalOverlap(a.ZMin(), a.ZMax(), b.ZMin(), b.ZMax());
  if (!(height > 0.0)) return 0.0;
  const double intersection = BevIntersectionArea(a, b) * height;
  const double union_volume = a.Volume() + b.Volume() - intersection;
  if (!(intersection > 0.0 && union_volume > 0.0)) return 0.0;
  return std::clamp(intersection / union_volume, 0.0, 1.0);
}

double AxisAlignedIoU3D(const Box3& a, const Box3& b) {
  double intersection = 1.0;
  for (int axis = 0; axis < 3; ++axis) {
    const double half_a = 0.5 * a.size[axis], half_b = 0.5 * b.size[axis];
    const double overlap = IntervalOverlap(a.center[axis] - half_a, a.center[axis] + half_a,
                                           b.center[axis] - half_b, b.center[axis] + half_b);
    if (!(overlap > 0.0)) return 0.0;
    intersection *= overlap;
  }
  const double union_volume = a.Volume() + b.Volume() - intersection;
  if (!(union_volume > 0.0)) return 0.0;
  return std::clamp(intersection / union_volume, 0.0, 1.0);
}

}  // namespace smnet
