#include "client/change_picture.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "common/error.h"

namespace smnet::client {
namespace {

const Rgb kWhite(255, 255, 255);

// Stamps a square of `width` pixels centred on each pixel of the segment from a to b (Bresenham).
void DrawLine(RgbImage* image, Eigen::Vector2i a, const Eigen::Vector2i& b, int width, const Rgb& color) {
  const int dx = std::abs(b.x() - a.x()), sx = a.x() < b.x() ? 1 : -1;
  const int dy = -std::abs(b.y() - a.y()), sy = a.y() < b.y() ? 1 : -1;
  const int lo = -(width - 1) / 2, hi = width / 2;
  int error = dx + dy;
  while (true) {
    for (int oy = lo; oy <= hi; ++oy) {
      for (int ox = lo; ox <= hi; ++ox) {
        if (image->Contains(a.x() + ox, a.y() + oy)) image->Set(a.x() + ox, a.y() + oy, color);
      }
    }
    if (a == b) break;
    const int e2 = 2 * error;
    if (e2 >= dy) {
      error += dy;
      a.x() += sx;
    }
    if (e2 <= dx) {
      error += dx;
      a.y() += sy;
    }
  }
}

void DrawBox(const ChangePicture& picture, RgbImage* image, const Box3& box, int width, const Rgb& color) {
  const std::array<Eigen::Vector2d, 4> corners = box.BevCorners();
  for (size_t i = 0; i < corners.size(); ++i) {
    DrawLine(image, picture.Pixel(corners[i]), picture.Pixel(corners[(i + 1) % corners.size()]), width, color);
  }
}

// A line from `from` to `to` with a head of two 25-degree barbs at `to`.
void DrawArrow(const ChangePicture& picture, RgbImage* image, const Eigen::Vector2d& from, const Eigen::Vector2d& to,
               int width, const Rgb& color) {
  DrawLine(image, picture.Pixel(from), picture.Pixel(to), width, color);
  const Eigen::Vector2d direction = to - from;
  const double length = direction.norm();
  if (length <= 0.0) return;
  const double barb = std::min(0.4 * length, 10.0 / picture.pixels_per_metre);
  const double angle = std::atan2(direction.y(), direction.x());
  for (const double side : {-1.0, 1.0}) {
    const double a = angle + M_PI + side * 25.0 * M_PI / 180.0;
    DrawLine(image, picture.Pixel(to), picture.Pixel(to + barb * Eigen::Vector2d(std::cos(a), std::sin(a))), width,
             color);
  }
}

}  // namespace

void ChangePictureOptions::Check() const {
  CheckOptionRange("ChangePictureOptions", "pixels_per_metre", pixels_per_metre, 1.0, 1000.0);
  CheckOptionRange("ChangePictureOptions", "margin", margin, 0.0, 100.0);
  CheckOptionRange("ChangePictureOptions", "max_side_px", max_side_px, 16, 32768);
  CheckOptionRange("ChangePictureOptions", "line_width_px", line_width_px, 1, 20);
}

void ReadOptions(const OptionsNode& node, ChangePictureOptions* options) {
  node.Get("pixels_per_metre", &options->pixels_per_metre);
  node.Get("margin", &options->margin);
  node.Get("max_side_px", &options->max_side_px);
  node.Get("line_width_px", &options->line_width_px);
}

Eigen::Vector2i ChangePicture::Pixel(const Eigen::Vector2d& xy) const {
  return Eigen::Vector2i(static_cast<int>(std::floor((xy.x() - top_left.x()) * pixels_per_metre)),
                         static_cast<int>(std::floor((top_left.y() - xy.y()) * pixels_per_metre)));
}

Rgb StateColor(ObjectState state) {
  switch (state) {
    case ObjectState::kAdded:
      return Rgb(230, 40, 40);
    case ObjectState::kRemoved:
      return Rgb(255, 150, 0);
    case ObjectState::kMoved:
      return Rgb(40, 190, 40);
    case ObjectState::kUnchanged:
      return Rgb(20, 80, 200);
    case ObjectState::kUnobserved:
      return Rgb(128, 128, 128);
  }
  return Rgb(0, 0, 0);
}

ChangePicture DrawChangePicture(const proto::ChangeReport& report, const PointCloud& points,
                                const ChangePictureOptions& options) {
  options.Check();
  points.CheckConsistent();
  const int64_t bad = points.FirstNonFinite();
  if (bad >= 0) throw InputError("change picture: point " + std::to_string(bad) + " is not finite");
  bool any = false;
  Eigen::Vector2d lo(0.0, 0.0), hi(0.0, 0.0);
  const auto extend = [&](const Eigen::Vector2d& p) {
    lo = any ? lo.cwiseMin(p) : p;
    hi = any ? hi.cwiseMax(p) : p;
    any = true;
  };
  if (!points.empty()) {
    extend(points.MinBound().head<2>().cast<double>());
    extend(points.MaxBound().head<2>().cast<double>());
  }
  for (const proto::ObjectChange& object : report.objects) {
    for (const Box3* box : {object.has_before ? &object.before : nullptr, object.has_after ? &object.after : nullptr}) {
      if (box == nullptr) continue;
      if (!box->IsValid()) {
        throw InputError("change picture: object " + std::to_string(object.uid) + " has an invalid box");
      }
      for (const Eigen::Vector2d& corner : box->BevCorners()) extend(corner);
    }
  }
  lo.array() -= options.margin;
  hi.array() += options.margin;
  const Eigen::Vector2d extent = (hi - lo).cwiseMax(Eigen::Vector2d(0.1, 0.1));
  ChangePicture picture;
  picture.pixels_per_metre = std::min(options.pixels_per_metre, (options.max_side_px - 1) / extent.maxCoeff());
  picture.top_left = Eigen::Vector2d(lo.x(), lo.y() + extent.y());
  const int width = std::min(options.max_side_px, static_cast<int>(std::ceil(extent.x() * picture.pixels_per_metre)) + 1);
  const int height = std::min(options.max_side_px, static_cast<int>(std::ceil(extent.y() * picture.pixels_per_metre)) + 1);
  picture.image = RgbImage(width, height, kWhite);

  // Lower points first, so what is on top shows, as seen from above; higher is darker.
  std::vector<size_t> order(points.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return points.positions[a].z() < points.positions[b].z(); });
  const float z_lo = points.empty() ? 0.0f : points.MinBound().z();
  const float z_span = points.empty() ? 1.0f : std::max(1e-3f, points.MaxBound().z() - z_lo);
  for (size_t i : order) {
    const Eigen::Vector3f& p = points.positions[i];
    const Eigen::Vector2i q = picture.Pixel(p.head<2>().cast<double>());
    if (!picture.image.Contains(q.x(), q.y())) continue;
    const uint8_t grey = static_cast<uint8_t>(215.0f - 115.0f * (p.z() - z_lo) / z_span);
    picture.image.Set(q.x(), q.y(), Rgb(grey, grey, grey));
  }

  // Unobserved and unchanged objects first, so the changes are drawn over them.
  const ObjectState draw_order[] = {ObjectState::kUnobserved, ObjectState::kUnchanged, ObjectState::kRemoved,
                                    ObjectState::kAdded, ObjectState::kMoved};
  for (const ObjectState state : draw_order) {
    const Rgb color = StateColor(state);
    for (const proto::ObjectChange& object : report.objects) {
      if (object.state != state) continue;
      if (state == ObjectState::kMoved && object.has_before && object.has_after) {
        DrawBox(picture, &picture.image, object.before, 1, color);
        DrawArrow(picture, &picture.image, object.before.center.head<2>(), object.after.center.head<2>(),
                  options.line_width_px, color);
      }
      const Box3* box = object.has_after ? &object.after : object.has_before ? &object.before : nullptr;
      if (box != nullptr) DrawBox(picture, &picture.image, *box, options.line_width_px, color);
    }
  }
  return picture;
}

void WriteChangePicture(const std::string& path, const proto::ChangeReport& report, const PointCloud& points,
                        const ChangePictureOptions& options) {
  WriteRgbPng(path, DrawChangePicture(report, points, options).image);
}

}  // namespace smnet::client
