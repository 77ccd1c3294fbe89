#include "sim/topdown.h"

#include <algorithm>
#include <numeric>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/error.h"
#include "common/file_io.h"
#include "common/options.h"

namespace smnet::sim {
namespace {

// Colours of the paper's figures, BGR; unobserved, which no ground truth has, in the client's mid grey.
cv::Scalar StateColor(ObjectState state) {
  switch (state) {
    case ObjectState::kAdded:
      return cv::Scalar(40, 40, 230);
    case ObjectState::kRemoved:
      return cv::Scalar(0, 150, 255);
    case ObjectState::kMoved:
      return cv::Scalar(40, 190, 40);
    case ObjectState::kUnchanged:
      return cv::Scalar(200, 80, 20);
    case ObjectState::kUnobserved:
      return cv::Scalar(128, 128, 128);
  }
  return cv::Scalar(0, 0, 0);
}
const cv::Scalar kTrajectoryColor(255, 180, 90);

// One layout seen from above, x to the right and y up.
cv::Mat DrawLayout(const TourRecord& tour, const std::vector<std::pair<Box3, ObjectState>>& boxes,
                   const TopdownOptions& options, const std::string& title) {
  Eigen::Vector2d lo(0.0, 0.0), hi(1.0, 1.0);
  if (!tour.cloud.empty()) {
    lo = tour.cloud.MinBound().head<2>().cast<double>();
    hi = tour.cloud.MaxBound().head<2>().cast<double>();
  }
  for (const AgentPose& pose : tour.agent) {
    lo = lo.cwiseMin(pose.xy);
    hi = hi.cwiseMax(pose.xy);
  }
  for (const auto& entry : boxes) {
    for (const Eigen::Vector2d& c : entry.first.BevCorners()) {
      lo = lo.cwiseMin(c);
      hi = hi.cwiseMax(c);
    }
  }
  lo.array() -= options.margin;
  hi.array() += options.margin;
  const double s = options.pixels_per_metre;
  const int width = std::max(1, static_cast<int>(std::ceil((hi.x() - lo.x()) * s)));
  const int height = std::max(1, static_cast<int>(std::ceil((hi.y() - lo.y()) * s))) + 30;
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const auto pixel = [&](double x, double y) {
    return cv::Point(static_cast<int>((x - lo.x()) * s), 30 + static_cast<int>((hi.y() - y) * s));
  };
  // Higher points are drawn last, so tops of furniture and objects show as they would from above.
  std::vector<size_t> order(tour.cloud.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return tour.cloud.positions[a].z() < tour.cloud.positions[b].z(); });
  for (size_t i : order) {
    const Eigen::Vector3f& p = tour.cloud.positions[i];
    const cv::Point q = pixel(p.x(), p.y());
    if (q.x < 0 || q.y < 0 || q.x >= width || q.y >= height) continue;
    const Rgb c = tour.cloud.HasColors() ? tour.cloud.colors[i] : Rgb(128, 128, 128);
    // Washed out, so the boxes and the trajectory stand out.
    image.at<cv::Vec3b>(q) = cv::Vec3b(static_cast<uint8_t>(110 + c[2] * 0.55), static_cast<uint8_t>(110 + c[1] * 0.55),
                                       static_cast<uint8_t>(110 + c[0] * 0.55));
  }
  for (size_t i = 1; i < tour.agent.size(); ++i) {
    cv::line(image, pixel(tour.agent[i - 1].xy.x(), tour.agent[i - 1].xy.y()),
             pixel(tour.agent[i].xy.x(), tour.agent[i].xy.y()), kTrajectoryColor, 2, cv::LINE_AA);
  }
  for (const auto& [box, state] : boxes) {
    std::vector<cv::Point> corners;
    for (const Eigen::Vector2d& c : box.BevCorners()) corners.push_back(pixel(c.x(), c.y()));
    cv::polylines(image, corners, true, StateColor(state), 2, cv::LINE_AA);
  }
  cv::putText(image, title, cv::Point(8, 21), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return image;
}

}  // namespace

void TopdownOptions::Check() const {
  CheckOptionRange("TopdownOptions", "pixels_per_metre", pixels_per_metre, 1.0, 500.0);
  CheckOptionRange("TopdownOptions", "margin", margin, 0.0, 100.0);
}

void WriteTopdownPng(const Episode& episode, const std::string& path, const TopdownOptions& options) {
  options.Check();
  std::vector<std::pair<Box3, ObjectState>> boxes_a, boxes_b;
  for (const ObjectTruth& o : episode.objects) {
    if (o.in_a) boxes_a.emplace_back(o.box_a, o.state);
    if (o.in_b) boxes_b.emplace_back(o.box_b, o.state);
  }
  const cv::Mat a = DrawLayout(episode.a, boxes_a, options, "initial layout (A)");
  const cv::Mat b = DrawLayout(episode.b, boxes_b, options, "modified layout (B)");
  const int legend_height = 28;
  cv::Mat canvas(std::max(a.rows, b.rows) + legend_height, a.cols + b.cols + 10, CV_8UC3, cv::Scalar(255, 255, 255));
  a.copyTo(canvas(cv::Rect(0, 0, a.cols, a.rows)));
  b.copyTo(canvas(cv::Rect(a.cols + 10, 0, b.cols, b.rows)));
  int x = 8;
  const int y = canvas.rows - 9;
  const std::pair<const char*, cv::Scalar> legend[] = {{"unchanged", StateColor(ObjectState::kUnchanged)},
                                                       {"moved", StateColor(ObjectState::kMoved)},
                                                       {"removed", StateColor(ObjectState::kRemoved)},
                                                       {"added", StateColor(ObjectState::kAdded)},
                                                       {"trajectory", kTrajectoryColor}};
  for (const auto& [name, color] : legend) {
    cv::rectangle(canvas, cv::Rect(x, y - 12, 14, 14), color, cv::FILLED);
    cv::putText(canvas, name, cv::Point(x + 20, y), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    x += 30 + 11 * static_cast<int>(std::string(name).size());
  }
  std::vector<uint8_t> png;
  if (!cv::imencode(".png", canvas, png)) throw InputError(path + ": PNG encoding failed");
  WriteFileAtomically(path, png.data(), png.size());
}

}  // namespace smnet::sim
