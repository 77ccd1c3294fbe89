#include "server/match/tools/pr_curve.h"

#include <algorithm>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/error.h"

namespace smnet::match {

std::vector<PrPoint> MatchingPrCurve(const LearnedMatcher& matcher, const MatchData& data,
                                     const std::vector<double>& thresholds) {
  std::vector<PrPoint> curve;
  for (double threshold : thresholds) {
    int64_t predicted = 0, correct = 0, truth = 0;
    for (size_t e = 0; e < data.episodes.size(); ++e) {
      const MatchEpisode& episode = data.episodes[e];
      const ReidEpisode& reid = data.reid[e];
      truth += static_cast<int64_t>(episode.pairs.size());
      for (const auto& [i, j] : matcher.MatchWithThreshold(episode.a, episode.b, threshold).pairs) {
        ++predicted;
        const int64_t uid = reid.identity_a[static_cast<size_t>(i)];
        correct += uid >= 0 && uid == reid.identity_b[static_cast<size_t>(j)];
      }
    }
    curve.push_back({threshold, predicted > 0 ? static_cast<double>(correct) / predicted : 1.0,
                     truth > 0 ? static_cast<double>(correct) / truth : 0.0});
  }
  return curve;
}

void WriteCurvesPng(const std::string& path,
                    const std::vector<std::pair<std::string, std::vector<std::pair<double, double>>>>& curves,
                    const std::string& x_label, const std::string& y_label, int width, int height) {
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int margin = 50;
  auto at = [&](double x, double y) {
    return cv::Point(margin + static_cast<int>(x * (width - 2 * margin)), height - margin - static_cast<int>(y * (height - 2 * margin)));
  };
  // Axes with ticks every 0.2.
  cv::rectangle(image, at(0, 0), at(1, 1), cv::Scalar(0, 0, 0), 1);
  for (int k = 0; k <= 5; ++k) {
    const double v = 0.2 * k;
    char label[8];
    std::snprintf(label, sizeof(label), "%.1f", v);
    cv::putText(image, label, at(v, 0) + cv::Point(-10, 20), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
    cv::putText(image, label, at(0, v) + cv::Point(-35, 5), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
  }
  cv::putText(image, x_label, at(0.45, 0) + cv::Point(0, 40), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0));
  cv::putText(image, y_label, cv::Point(5, margin - 15), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0));
  const cv::Scalar colors[] = {cv::Scalar(200, 80, 0), cv::Scalar(0, 140, 255), cv::Scalar(0, 160, 0),
                               cv::Scalar(0, 0, 200), cv::Scalar(150, 0, 150)};
  for (size_t c = 0; c < curves.size(); ++c) {
    const cv::Scalar color = colors[c % 5];
    const std::vector<std::pair<double, double>>& points = curves[c].second;
    for (size_t k = 0; k < points.size(); ++k) {
      const cv::Point p = at(points[k].first, points[k].second);
      cv::circle(image, p, 3, color, cv::FILLED);
      if (k > 0) cv::line(image, at(points[k - 1].first, points[k - 1].second), p, color, 2);
    }
    cv::putText(image, curves[c].first, cv::Point(width - 170, margin + 20 + 20 * static_cast<int>(c)),
                cv::FONT_HERSHEY_SIMPLEX, 0.5, color, 2);
  }
  if (!cv::imwrite(path, image)) throw InputError(path + ": cannot write the PNG");
}

void WritePrCurvesPng(const std::string& path, const std::vector<std::pair<std::string, std::vector<PrPoint>>>& curves,
                      int width, int height) {
  std::vector<std::pair<std::string, std::vector<std::pair<double, double>>>> xy;
  for (const auto& [name, points] : curves) {
    xy.emplace_back(name, std::vector<std::pair<double, double>>());
    for (const PrPoint& p : points) xy.back().second.emplace_back(p.recall, p.precision);
  }
  WriteCurvesPng(path, xy, "recall", "precision", width, height);
}

}  // namespace smnet::match
