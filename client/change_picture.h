// A top-down picture of a change report as the paper draws its figures: the tour's points from above in
// grey (higher points darker), each object's box outline coloured by state (added red, removed orange,
// moved green with an arrow from the old place to the new one, unchanged blue, unobserved mid grey) on
// white.
#pragma once

#include <string>

#include <Eigen/Core>

#include "client/png_io.h"
#include "common/object_state.h"
#include "common/options.h"
#include "common/point_cloud.h"
#include "proto/messages.h"

namespace smnet::client {

struct ChangePictureOptions {
  // Image scale, pixels per metre; lowered when the picture would exceed max_side_px.
  double pixels_per_metre = 30.0;
  // White space around the points and boxes, metres.
  double margin = 1.0;
  // Longest side of the picture, pixels.
  int max_side_px = 4000;
  // Width of box outlines and arrows, pixels (a moved object's old box is drawn 1 pixel wide).
  int line_width_px = 2;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};
void ReadOptions(const OptionsNode& node, ChangePictureOptions* options);

// A picture and where the world is in it: x to the right, y up, z towards the viewer.
struct ChangePicture {
  RgbImage image;
  // World (x, y) of the top-left corner of pixel (0, 0), metres.
  Eigen::Vector2d top_left = Eigen::Vector2d::Zero();
  // The scale used, pixels per metre.
  double pixels_per_metre = 0.0;

  // The pixel (column, row) that holds world point (x, y).
  Eigen::Vector2i Pixel(const Eigen::Vector2d& xy) const;
};

// The colour of a state in the picture: added (230, 40, 40), removed (255, 150, 0), moved (40, 190, 40),
// unchanged (20, 80, 200), unobserved (128, 128, 128), RGB.
Rgb StateColor(ObjectState state);

// Draws `report` (boxes in its tour_b's frame) over `points` (the same frame; may be empty, then only the
// boxes are drawn).
ChangePicture DrawChangePicture(const proto::ChangeReport& report, const PointCloud& points,
                                const ChangePictureOptions& options = {});

// DrawChangePicture, written as a PNG at `path`; throws InputError naming the path on failure.
void WriteChangePicture(const std::string& path, const proto::ChangeReport& report, const PointCloud& points,
                        const ChangePictureOptions& options = {});

}  // namespace smnet::client
