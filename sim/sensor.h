// The imperfections of a handheld structured-light RGB-D sensor and of its tracking, applied to the ideal
// frames and poses the renderer produces: depth noise and quantisation growing with the square of the
// range, a working range, dropouts on grazing, dark and random pixels, flying pixels at depth edges,
// white balance and exposure that drift along the tour, colour noise, and camera-pose drift.
//
// Every effect is 0 (off) by default and the whole model is off unless `enabled`; configs/sim.yaml's
// `sensor_realistic` section holds values measured for Kinect / Structure-class sensors. Every random
// draw depends only on (seed, frame index, pixel), so frames do not depend on thread scheduling.
// Camera frame: x right, y down, z forward (OpenCV), metres.
#pragma once

#include <cstdint>
#include <vector>

#include "common/point_cloud.h"
#include "common/rigid_transform.h"

namespace smnet {
class OptionsNode;
}  // namespace smnet

namespace smnet::sim {

struct RgbdFrame;

struct SensorOptions {
  bool enabled = false;
  // Standard deviation of depth noise at 1 m, metres; it grows with the square of the range.
  double sigma_at_1m = 0.0025;
  // Depth is rounded to steps of this at 1 m (disparity quantisation), growing with the range squared;
  // metres, 0 keeps it continuous (Kinect v1: about 0.003 at 1 m).
  double quantization_at_1m = 0.0;
  // Depth outside [min_range, max_range] is not measured, metres; 0 for no limit.
  double min_range = 0.0;
  double max_range = 0.0;
  // Pixels whose surface is seen at more than this angle from its normal drop out, degrees.
  double dropout_grazing_degrees = 78.0;
  // Pixels whose rendered luminance (0-255) is below dark_luminance drop out with probability
  // dark_dropout; any pixel drops out with probability random_dropout.
  double dark_luminance = 0.0;
  double dark_dropout = 0.0;
  double random_dropout = 0.0;
  // A pixel next to a depth jump of more than flying_edge_jump metres takes, with probability
  // flying_probability, a depth between its own and its neighbour's (a "flying pixel").
  double flying_edge_jump = 0.1;
  double flying_probability = 0.0;
  // Per-frame exposure gain 2^(exposure_stops * s) and per-channel white-balance gains
  // 1 + white_balance * s, with s a smooth standard-normal noise over frames of period color_period_frames;
  // then Gaussian colour noise of pixel_noise (0-255 units) per channel.
  double exposure_stops = 0.0;
  double white_balance = 0.0;
  double color_period_frames = 60.0;
  double pixel_noise = 0.0;
  // Seed of all of the above; a frame's noise also depends on its index.
  uint32_t seed = 0;
  void Check() const;
};

// Reads the fields above (but the seed, which the episode draws) from a `sensor` mapping.
void ReadOptions(const OptionsNode& node, SensorOptions* options);

// Applies the depth and colour effects of `options` (when enabled) to a frame rendered without them.
// `cos_incidence` holds, per pixel, |cos| of the angle between its ray and the surface normal (0 where
// nothing was hit). Dropped pixels keep colour and instance (the RGB camera still sees them) but lose depth.
void ApplySensor(const SensorOptions& options, uint64_t frame_index, const std::vector<float>& cos_incidence,
                 RgbdFrame* frame);

// A standard normal sample that depends only on (seed, frame, pixel).
float PixelGaussian(uint32_t seed, uint64_t frame_index, uint64_t pixel);

// Tracking error: the poses a device estimates differ from the true ones by a yaw and an offset that
// wander smoothly along the path and stay bounded, as after a SLAM system's loop closures: each is a
// mean-reverting random walk (Ornstein-Uhlenbeck) over the distance travelled.
struct PoseDriftOptions {
  // Standard deviation of the horizontal position error, metres (the vertical one is a third of it), and
  // of the yaw error, degrees; 0 for none.
  double translation_sigma = 0.0;
  double yaw_sigma_degrees = 0.0;
  // Distance over which the errors decorrelate, metres: within a room they hardly change.
  double correlation_length = 10.0;
  uint32_t seed = 0;
  void Check() const;
};

// Reads translation_sigma, yaw_sigma_degrees and correlation_length from a `pose_drift` mapping.
void ReadOptions(const OptionsNode& node, PoseDriftOptions* options);

// The estimates of `world_from_camera` (one per frame, in order); the first pose is exact.
// `stream` separates the two tours of an episode.
std::vector<Rigid3d> DriftPoses(const std::vector<Rigid3d>& world_from_camera, const PoseDriftOptions& options,
                                uint64_t stream);

}  // namespace smnet::sim
