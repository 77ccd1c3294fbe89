// Training crops for the detector (paper appendix): object-centred and sliding-window crops of a labelled
// scene cloud, sampled to a fixed point count and augmented by random flips and yaw rotations.
//
// Frames and units: the scene cloud and its boxes are in a z-up scene frame, metres. A crop's frame has its
// origin at the crop centre (x, y) on the floor (z = scene z - floor_z), then the crop's mirrors and
// rotation applied (CropTransform). Every crop point lies in [-size.x/2, size.x/2] x [-size.y/2, size.y/2]
// x [0, size.z] of the crop frame: points are selected after augmentation, so the region is always full.
// Torch-free; a trainer turns the rows into the [B, N, 7] input of votenet_model.h.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "common/box3.h"
#include "common/point_cloud.h"

namespace smnet {
class OptionsNode;
}  // namespace smnet

namespace smnet::detect {

// Columns of one crop point, as kVoteNetInputColumns: x y z (metres, crop frame), r g b (0..1), h (metres).
constexpr int kCropColumns = 7;

struct CropOptions {
  // Extent of a crop along its x, y and z (up) axes, metres; z spans floor_z to floor_z + size.z.
  Eigen::Vector3d size{4.0, 4.0, 3.0};
  // Points per crop: drawn without replacement when the crop holds at least this many, else with.
  int num_points = 20000;
  // An object-centred crop is centred on its anchor box shifted by a uniform offset in [-j, j] along x
  // and y, metres.
  double center_jitter = 0.5;
  // Mirror x and, independently, y, each with probability 0.5.
  bool flip = true;
  // Rotate about +z by an angle uniform in [-max_rotation, max_rotation], radians.
  bool rotate = true;
  double max_rotation = M_PI;
  // A box is a crop's label when at least this fraction of its volume (bird's-eye intersection area with
  // the crop rectangle times the z overlap, over the box volume) lies inside the crop, and some does.
  double min_visible_fraction = 0.5;
  // A point within this distance of a kept box's faces belongs to that box (point_instance), metres; scanned
  // surface points lie on or just off the faces.
  double instance_margin = 0.02;

  void Check() const;
};

// Reads size (a list of three numbers), num_points, center_jitter, flip, rotate, max_rotation,
// min_visible_fraction, instance_margin.
void ReadOptions(const OptionsNode& node, CropOptions* options);

// A ground-truth box and its semantic class.
struct LabeledBox {
  Box3 box;
  int label = 0;
};

// The map from the scene frame to a crop frame: subtract (center, floor_z), mirror x and/or y, then
// rotate about +z by `rotation`.
struct CropTransform {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  // crop centre in the scene frame, metres
  double floor_z = 0.0;                              // scene z of the floor, metres
  bool mirror_x = false;                             // x -> -x, so yaw -> pi - yaw
  bool mirror_y = false;                             // y -> -y, so yaw -> -yaw
  double rotation = 0.0;                             // radians about +z after the mirrors: yaw -> yaw + rotation

  Eigen::Vector3d Apply(const Eigen::Vector3d& scene_point) const;
  // The same box in the crop frame, yaw wrapped to [-pi, pi).
  Box3 Apply(const Box3& scene_box) const;
};

struct TrainingCrop {
  // num_points rows of kCropColumns: x y z in the crop frame (z is the height above the floor), r g b in
  // [0, 1] (0 when the cloud has no colours), h = z. Rows are in random order.
  std::vector<float> points;
  // For each row, the index of its point in the scene cloud (repeated when sampled with replacement).
  std::vector<size_t> point_sources;
  // For each row, the index into `boxes` of the smallest-volume box that contains it within
  // instance_margin, or -1.
  std::vector<int32_t> point_instance;
  // The boxes that pass min_visible_fraction, in the crop frame, in their scene order.
  std::vector<LabeledBox> boxes;
  // For each of `boxes`, its index in the scene's box list.
  std::vector<size_t> box_sources;
  // How scene coordinates map to this crop's frame.
  CropTransform transform;

  size_t size() const { return point_sources.size(); }
};

// The crop centred on boxes[anchor] (scene frame) plus jitter, augmented per `options`. Throws InputError
// when anchor is out of range, the cloud is inconsistent, or the crop holds no points.
TrainingCrop MakeObjectCentredCrop(const PointCloud& cloud, double floor_z, const std::vector<LabeledBox>& boxes,
                                   size_t anchor, const CropOptions& options, std::mt19937_64* rng);

// The crop centred on `center` (scene frame x, y, no jitter), augmented per `options`, for sliding-window
// training. Throws InputError when the cloud is inconsistent or the crop holds no points.
TrainingCrop MakeWindowCrop(const PointCloud& cloud, double floor_z, const std::vector<LabeledBox>& boxes,
                            const Eigen::Vector2d& center, const CropOptions& options, std::mt19937_64* rng);

}  // namespace smnet::detect
