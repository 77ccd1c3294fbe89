// Precision and recall of a dustbin matcher's pairs as its match threshold varies (the paper's appendix
// curves), and a PNG of such curves (or of any curves on the unit square, such as a reliability diagram).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "server/match/learned_matchers.h"
#include "server/match/tools/match_data.h"

namespace smnet::match {

struct PrPoint {
  double threshold = 0.0;
  double precision = 0.0;  // true pairs among the predicted pairs (1 when none is predicted)
  double recall = 0.0;     // predicted among the true pairs of the detections
};

// One point per threshold, pooled over the episodes of `data`. A pair is true when both detections have the
// same ground-truth identity.
std::vector<PrPoint> MatchingPrCurve(const LearnedMatcher& matcher, const MatchData& data,
                                     const std::vector<double>& thresholds);

// Draws the named curves of (x, y) points, both 0..1, into a `width` x `height` PNG with axes so labelled.
void WriteCurvesPng(const std::string& path,
                    const std::vector<std::pair<std::string, std::vector<std::pair<double, double>>>>& curves,
                    const std::string& x_label, const std::string& y_label, int width = 640, int height = 480);

// WriteCurvesPng of the named curves, recall on x and precision on y.
void WritePrCurvesPng(const std::string& path, const std::vector<std::pair<std::string, std::vector<PrPoint>>>& curves,
                      int width = 640, int height = 480);

}  // namespace smnet::match
