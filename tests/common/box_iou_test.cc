#include "common/box_iou.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace smnet {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

double Cross(const Vector2d& u, const Vector2d& v) { return u.x() * v.y() - u.y() * v.x(); }

// A box's bird's-eye rectangle, computed here rather than with Box3::BevCorners, for the references.
struct Rect {
  Vector2d center;
  double half_x, half_y, cos_yaw, sin_yaw;
  std::vector<Vector2d> corners;

  explicit Rect(const Box3& box)
      : center(box.center.head<2>()),
        half_x(0.5 * box.size.x()),
        half_y(0.5 * box.size.y()),
        cos_yaw(std::cos(box.yaw)),
        sin_yaw(std::sin(box.yaw)) {
    for (const Vector2d& sign : {Vector2d(1, 1), Vector2d(-1, 1), Vector2d(-1, -1), Vector2d(1, -1)}) {
      corners.push_back(ToFrame(Vector2d(sign.x() * half_x, sign.y() * half_y)));
    }
  }
  Vector2d ToFrame(const Vector2d& local) const {
    return center + Vector2d(cos_yaw * local.x() - sin_yaw * local.y(), sin_yaw * local.x() + cos_yaw * local.y());
  }
  bool Contains(const Vector2d& point, double tolerance) const {
    const Vector2d d = point - center;
    const double local_x = cos_yaw * d.x() + sin_yaw * d.y();
    const double local_y = -sin_yaw * d.x() + cos_yaw * d.y();
    return std::abs(local_x) <= half_x + tolerance && std::abs(local_y) <= half_y + tolerance;
  }
};

double VerticalOverlap(const Box3& a, const Box3& b) {
  return std::max(0.0, std::min(a.ZMax(), b.ZMax()) - std::max(a.ZMin(), b.ZMin()));
}

double IoUFromArea(const Box3& a, const Box3& b, double bev_area) {
  const double intersection = bev_area * VerticalOverlap(a, b);
  return intersection / (a.Volume() + b.Volume() - intersection);
}

// Exact intersection area without clipping: the vertices of the intersection polygon are the corners of
// each rectangle inside the other plus the edge-edge crossings; deduplicated, sorted by angle, shoelace.
double ReferenceBevArea(const Box3& box_a, const Box3& box_b) {
  const Rect a(box_a), b(box_b);
  const double tolerance = 1e-9;
  std::vector<Vector2d> points;
  for (const Vector2d& corner : a.corners) {
    if (b.Contains(corner, tolerance)) points.push_back(corner);
  }
  for (const Vector2d& corner : b.corners) {
    if (a.Contains(corner, tolerance)) points.push_back(corner);
  }
  for (int i = 0; i < 4; ++i) {
    const Vector2d p = a.corners[i], r = a.corners[(i + 1) % 4] - p;
    for (int j = 0; j < 4; ++j) {
      const Vector2d q = b.corners[j], s = b.corners[(j + 1) % 4] - q;
      const double denominator = Cross(r, s);
      // Parallel edges add no vertex that the corner tests have not already found.
      if (std::abs(denominator) <= 1e-12 * r.norm() * s.norm()) continue;
      const double t = Cross(q - p, s) / denominator;
      const double u = Cross(q - p, r) / denominator;
      if (t >= -tolerance && t <= 1 + tolerance && u >= -tolerance && u <= 1 + tolerance) points.push_back(p + t * r);
    }
  }
  std::vector<Vector2d> unique;
  for (const Vector2d& point : points) {
    const bool seen = std::any_of(unique.begin(), unique.end(),
                                  [&](const Vector2d& other) { return (other - point).norm() <= tolerance; });
    if (!seen) unique.push_back(point);
  }
  if (unique.size() < 3) return 0.0;
  Vector2d centroid = Vector2d::Zero();
  for (const Vector2d& point : unique) centroid += point;
  centroid /= static_cast<double>(unique.size());
  std::sort(unique.begin(), unique.end(), [&](const Vector2d& u, const Vector2d& v) {
    return std::atan2(u.y() - centroid.y(), u.x() - centroid.x()) < std::atan2(v.y() - centroid.y(), v.x() - centroid.x());
  });
  double twice_area = 0.0;
  for (size_t i = 0; i < unique.size(); ++i) twice_area += Cross(unique[i], unique[(i + 1) % unique.size()]);
  return 0.5 * std::abs(twice_area);
}

double ReferenceIoU(const Box3& a, const Box3& b) { return IoUFromArea(a, b, ReferenceBevArea(a, b)); }

// Intersection area estimated on a dense grid of cell centres over a's rectangle, in a's own frame.
double SampledBevArea(const Box3& box_a, const Box3& box_b, int cells) {
  const Rect a(box_a), b(box_b);
  int inside = 0;
  for (int i = 0; i < cells; ++i) {
    for (int j = 0; j < cells; ++j) {
      const Vector2d local((2.0 * (i + 0.5) / cells - 1.0) * a.half_x, (2.0 * (j + 0.5) / cells - 1.0) * a.half_y);
      if (b.Contains(a.ToFrame(local), 0.0)) ++inside;
    }
  }
  return box_a.size.x() * box_a.size.y() * inside / (static_cast<double>(cells) * cells);
}

Box3 MakeBox(const Vector3d& center, const Vector3d& size, double yaw) {
  Box3 box;
  box.center = center;
  box.size = size;
  box.yaw = yaw;
  return box;
}

// `local` (in a's bird's-eye frame) expressed in the frame, at height z.
Vector3d InFrame(const Box3& a, const Vector2d& local, double z) {
  const double c = std::cos(a.yaw), s = std::sin(a.yaw);
  return Vector3d(a.center.x() + c * local.x() - s * local.y(), a.center.y() + s * local.x() + c * local.y(), z);
}

class PairGenerator {
 public:
  explicit PairGenerator(unsigned seed) : rng_(seed) {}

  double Uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  int Index(int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng_); }

  Box3 RandomBox() {
    return MakeBox(Vector3d(Uniform(-5, 5), Uniform(-5, 5), Uniform(-1, 1)),
                   Vector3d(Uniform(0.1, 4), Uniform(0.1, 4), Uniform(0.1, 3)), Uniform(-M_PI, M_PI));
  }
  // A yaw within 1e-6 of a multiple of pi/2.
  double NearAxisYaw() {
    const double perturbations[] = {0.0, 1e-9, -1e-9, 1e-6, -1e-6};
    return Index(4) * 0.5 * M_PI - M_PI + perturbations[Index(5)];
  }

  // The pair of kind `kind` (0..9), see the comments in the switch.
  std::pair<Box3, Box3> Pair(int kind) {
    Box3 a = RandomBox();
    Box3 b = RandomBox();
    switch (kind) {
      case 0:  // random, near enough to overlap often
        b.center = a.center + Vector3d(Uniform(-2, 2), Uniform(-2, 2), Uniform(-1, 1));
        break;
      case 1:  // identical
        b = a;
        break;
      case 2: {  // b nested in a: b's bounding circle fits inside a's rectangle, b's height inside a's
        a.size = Vector3d(Uniform(1, 4), Uniform(1, 4), Uniform(1, 3));
        const double room_x = 0.5 * a.size.x(), room_y = 0.5 * a.size.y();
        const double radius = Uniform(0.05, 0.95) * std::min(room_x, room_y);
        const double diagonal_angle = Uniform(0.1, 0.5 * M_PI - 0.1);
        b.size.x() = 2 * radius * std::cos(diagonal_angle);
        b.size.y() = 2 * radius * std::sin(diagonal_angle);
        b.size.z() = Uniform(0.1, 1) * a.size.z();
        const Vector2d offset(Uniform(-1, 1) * (room_x - radius), Uniform(-1, 1) * (room_y - radius));
        b.center = InFrame(a, offset, a.center.z() + Uniform(-0.5, 0.5) * (a.size.z() - b.size.z()));
        if (Index(2) == 0) std::swap(a, b);
        break;
      }
      case 3: {  // sharing (part of) a face of a: same yaw, adjacent along a's x or y axis
        b.yaw = a.yaw;
        const int axis = Index(2);
        Vector2d offset(Uniform(-1, 1), Uniform(-1, 1));
        offset[axis] = (Index(2) == 0 ? 1 : -1) * 0.5 * (a.size[axis] + b.size[axis]);
        b.center = InFrame(a, offset, a.center.z() + Uniform(-0.5, 0.5));
        break;
      }
      case 4: {  // touching a's rectangle at one corner, diagonally, or stacked on top of a
        b.yaw = a.yaw;
        const Vector2d sign(Index(2) == 0 ? 1 : -1, Index(2) == 0 ? 1 : -1);
        const Vector2d offset(sign.x() * 0.5 * (a.size.x() + b.size.x()), sign.y() * 0.5 * (a.size.y() + b.size.y()));
        b.center = InFrame(a, offset, a.center.z());
        if (Index(2) == 0) {
          b.center = InFrame(a, Vector2d(Uniform(-1, 1), Uniform(-1, 1)), a.ZMax() + 0.5 * b.size.z());
        }
        break;
      }
      case 5: {  // one corner of b exactly on a face of a, b rotated so it stays outside
        const int axis = Index(2);
        Vector2d normal = Vector2d::Zero();
        normal[axis] = Index(2) == 0 ? 1 : -1;
        Vector2d touch(Uniform(-0.5, 0.5) * a.size.x(), Uniform(-0.5, 0.5) * a.size.y());
        touch[axis] = normal[axis] * 0.5 * a.size[axis];
        // b's corner (-hx, -hy) must point along -normal in the frame.
        const double normal_yaw = a.yaw + std::atan2(normal.y(), normal.x());
        const double corner_angle = std::atan2(-b.size.y(), -b.size.x());
        b.yaw = normal_yaw + M_PI - corner_angle;
        const double half_diagonal = 0.5 * std::hypot(b.size.x(), b.size.y());
        b.center = InFrame(a, touch + half_diagonal * normal, a.center.z());
        break;
      }
      case 6: {  // disjoint: separated by more than both bounding circles
        const double reach = 0.5 * (a.size.head<2>().norm() + b.size.head<2>().norm()) + Uniform(1e-6, 1);
        const double angle = Uniform(-M_PI, M_PI);
        b.center = a.center + Vector3d(reach * std::cos(angle), reach * std::sin(angle), Uniform(-1, 1));
        break;
      }
      case 7:  // yaws near 0, pi/2, pi, overlapping
        a.yaw = NearAxisYaw();
        b.yaw = NearAxisYaw();
        b.center = a.center + Vector3d(Uniform(-2, 2), Uniform(-2, 2), Uniform(-1, 1));
        if (Index(2) == 0) b.size.head<2>() = a.size.head<2>();
        break;
      case 8:  // the same box with yaw turned by pi/2 (sizes swapped) or pi, possibly near an axis
        if (Index(2) == 0) a.yaw = NearAxisYaw();
        b = a;
        if (Index(2) == 0) {
          b.yaw = a.yaw + 0.5 * M_PI;
          std::swap(b.size.x(), b.size.y());
        } else {
          b.yaw = a.yaw + M_PI;
        }
        break;
      case 9:  // a copy of a slid along its own x axis: collinear, overlapping edges
        b = a;
        b.center = InFrame(a, Vector2d(Uniform(-1, 1) * a.size.x(), 0.0), a.center.z());
        break;
    }
    return {a, b};
  }

 private:
  std::mt19937 rng_;
};

constexpr int kPairKinds = 10;

TEST(BoxIouReference, MatchesVertexReferenceOnTenThousandPairs) {
  PairGenerator generator(20240611);
  const int pairs_per_kind = 1000;
  for (int kind = 0; kind < kPairKinds; ++kind) {
    for (int i = 0; i < pairs_per_kind; ++i) {
      const auto [a, b] = generator.Pair(kind);
      const double iou = BoxIoU3D(a, b);
      const double reference = ReferenceIoU(a, b);
      ASSERT_GE(iou, 0.0);
      ASSERT_LE(iou, 1.0);
      ASSERT_NEAR(iou, reference, 1e-3) << "kind " << kind << " pair " << i;
      ASSERT_NEAR(BevIntersectionArea(a, b), ReferenceBevArea(a, b), 1e-6) << "kind " << kind << " pair " << i;
    }
  }
}

TEST(BoxIouReference, MatchesDenseGridSampling) {
  PairGenerator generator(7);
  for (int i = 0; i < 200; ++i) {
    const auto [a, b] = generator.Pair(i % 3);
    const double sampled = IoUFromArea(a, b, SampledBevArea(a, b, 300));
    EXPECT_NEAR(BoxIoU3D(a, b), sampled, 0.02) << "pair " << i;
  }
}

TEST(BoxIouKnownValues, HalfShiftedCubes) {
  const Box3 a = MakeBox(Vector3d::Zero(), Vector3d::Ones(), 0.0);
  const Box3 b = MakeBox(Vector3d(0.5, 0, 0), Vector3d::Ones(), 0.0);
  EXPECT_NEAR(BevIntersectionArea(a, b), 0.5, 1e-12);
  EXPECT_NEAR(BoxIoU3D(a, b), 1.0 / 3.0, 1e-12);
}

TEST(BoxIouKnownValues, SquareAndSquareTurnedByFortyFiveDegrees) {
  const Box3 a = MakeBox(Vector3d::Zero(), Vector3d::Ones(), 0.0);
  const Box3 b = MakeBox(Vector3d::Zero(), Vector3d::Ones(), 0.25 * M_PI);
  const double octagon = 2.0 * (std::sqrt(2.0) - 1.0);
  EXPECT_NEAR(BevIntersectionArea(a, b), octagon, 1e-12);
  EXPECT_NEAR(BoxIoU3D(a, b), octagon / (2.0 - octagon), 1e-12);
}

TEST(BoxIouKnownValues, DisjointAndTouchingBoxesGiveZero) {
  const Box3 a = MakeBox(Vector3d::Zero(), Vector3d(2, 1, 1), 0.3);
  Box3 far = a;
  far.center.x() = 10.0;
  EXPECT_EQ(BoxIoU3D(a, far), 0.0);
  Box3 stacked = a;
  stacked.center.z() = 1.0;
  EXPECT_EQ(BoxIoU3D(a, stacked), 0.0);
  Box3 beside = a;
  beside.center = InFrame(a, Vector2d(0.0, 1.0), 0.0);
  EXPECT_NEAR(BoxIoU3D(a, beside), 0.0, 1e-12);
}

TEST(BoxIouProperties, IsSymmetric) {
  PairGenerator generator(11);
  for (int i = 0; i < 2000; ++i) {
    const auto [a, b] = generator.Pair(i % kPairKinds);
    EXPECT_EQ(BoxIoU3D(a, b), BoxIoU3D(b, a)) << "pair " << i;
    EXPECT_EQ(BevIntersectionArea(a, b), BevIntersectionArea(b, a)) << "pair " << i;
  }
}

TEST(BoxIouProperties, BoxWithItselfIsOne) {
  PairGenerator generator(12);
  for (int i = 0; i < 1000; ++i) {
    Box3 a = generator.RandomBox();
    if (i % 2 == 0) a.yaw = generator.NearAxisYaw();
    EXPECT_NEAR(BoxIoU3D(a, a), 1.0, 1e-12) << "box " << i;
  }
}

TEST(BoxIouProperties, YawTurnedByPiOrByHalfPiWithSwappedSizesIsTheSameBox) {
  PairGenerator generator(13);
  for (int i = 0; i < 1000; ++i) {
    const Box3 a = generator.RandomBox();
    Box3 flipped = a;
    flipped.yaw += M_PI;
    EXPECT_NEAR(BoxIoU3D(a, flipped), 1.0, 1e-9) << "box " << i;
    Box3 turned = a;
    turned.yaw -= 0.5 * M_PI;
    std::swap(turned.size.x(), turned.size.y());
    EXPECT_NEAR(BoxIoU3D(a, turned), 1.0, 1e-9) << "box " << i;
  }
}

TEST(BoxIouProperties, InvariantUnderCommonRigidMotion) {
  PairGenerator generator(14);
  for (int i = 0; i < 2000; ++i) {
    auto [a, b] = generator.Pair(i % kPairKinds);
    const double before = BoxIoU3D(a, b);
    const double angle = generator.Uniform(-M_PI, M_PI);
    const Vector3d shift(generator.Uniform(-50, 50), generator.Uniform(-50, 50), generator.Uniform(-5, 5));
    const Eigen::Matrix3d rotation = Eigen::AngleAxisd(angle, Vector3d::UnitZ()).toRotationMatrix();
    for (Box3* box : {&a, &b}) {
      box->center = rotation * box->center + shift;
      box->yaw += angle;
    }
    EXPECT_NEAR(BoxIoU3D(a, b), before, 1e-9) << "pair " << i;
  }
}

TEST(BoxIouAxisAligned, MatchesClosedForm) {
  const Box3 a = MakeBox(Vector3d::Zero(), Vector3d(2, 2, 2), 0.0);
  const Box3 b = MakeBox(Vector3d(1, 1, 1), Vector3d(2, 2, 2), 0.0);
  EXPECT_NEAR(AxisAlignedIoU3D(a, b), 1.0 / 15.0, 1e-15);

  PairGenerator generator(15);
  for (int i = 0; i < 2000; ++i) {
    auto [a, b] = generator.Pair(0);
    double intersection = 1.0;
    for (int axis = 0; axis < 3; ++axis) {
      const double lo = std::max(a.center[axis] - 0.5 * a.size[axis], b.center[axis] - 0.5 * b.size[axis]);
      const double hi = std::min(a.center[axis] + 0.5 * a.size[axis], b.center[axis] + 0.5 * b.size[axis]);
      intersection *= std::max(0.0, hi - lo);
    }
    const double expected = intersection / (a.Volume() + b.Volume() - intersection);
    EXPECT_NEAR(AxisAlignedIoU3D(a, b), expected, 1e-12) << "pair " << i;
    // Yaw is ignored, and with both yaws 0 the rotated IoU agrees.
    a.yaw = 0.0;
    b.yaw = 0.0;
    EXPECT_NEAR(AxisAlignedIoU3D(a, b), expected, 1e-12) << "pair " << i;
    EXPECT_NEAR(BoxIoU3D(a, b), expected, 1e-12) << "pair " << i;
  }
}

}  // namespace
}  // namespace smnet
