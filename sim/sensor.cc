#include "sim/sensor.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "common/options.h"
#include "common/random.h"
#include "sim/renderer.h"

namespace smnet::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

uint64_t PixelHash(uint32_t seed, uint64_t frame_index, uint64_t pixel) {
  return Mix64(Mix64(Mix64(seed) + frame_index) + pixel);
}

// A uniform sample in [0, 1) of stream `salt` that depends only on (seed, frame, pixel).
float PixelUniform(uint32_t seed, uint64_t frame_index, uint64_t pixel, uint64_t salt) {
  return static_cast<float>(Mix64(PixelHash(seed, frame_index, pixel) ^ salt) >> 40) * 0x1.0p-24f;
}

// A standard normal value at knot `k` of stream `salt`.
double KnotGaussian(uint32_t seed, uint64_t salt, int64_t k) {
  return PixelGaussian(seed ^ 0x9e3779b9u, salt, static_cast<uint64_t>(k));
}

// Smooth standard-normal-ish noise over frames: knots every `period` frames, cosine-interpolated.
double SmoothNoise(uint32_t seed, uint64_t salt, double frame, double period) {
  const double x = frame / period;
  const int64_t k = static_cast<int64_t>(std::floor(x));
  const double t = 0.5 - 0.5 * std::cos(kPi * (x - static_cast<double>(k)));
  return (1.0 - t) * KnotGaussian(seed, salt, k) + t * KnotGaussian(seed, salt, k + 1);
}

}  // namespace

float PixelGaussian(uint32_t seed, uint64_t frame_index, uint64_t pixel) {
  const uint64_t h = PixelHash(seed, frame_index, pixel);
  const float u1 = (static_cast<float>(h >> 40) + 1.0f) * 0x1.0p-24f;       // (0, 1]
  const float u2 = static_cast<float>((h >> 16) & 0xFFFFFFu) * 0x1.0p-24f;  // [0, 1)
  return std::sqrt(-2.0f * std::log(u1)) * std::cos(2.0f * static_cast<float>(kPi) * u2);
}

void SensorOptions::Check() const {
  CheckOptionRange("SensorOptions", "sigma_at_1m", sigma_at_1m, 0.0, 1.0);
  CheckOptionRange("SensorOptions", "quantization_at_1m", quantization_at_1m, 0.0, 0.1);
  CheckOptionRange("SensorOptions", "min_range", min_range, 0.0, 100.0);
  CheckOptionRange("SensorOptions", "max_range", max_range, 0.0, 1000.0);
  if (max_range > 0.0 && max_range <= min_range) {
    throw OptionsError("SensorOptions.max_range must be 0 or above min_range");
  }
  CheckOptionRange("SensorOptions", "dropout_grazing_degrees", dropout_grazing_degrees, 0.0, 90.0);
  CheckOptionRange("SensorOptions", "dark_luminance", dark_luminance, 0.0, 255.0);
  CheckOptionRange("SensorOptions", "dark_dropout", dark_dropout, 0.0, 1.0);
  CheckOptionRange("SensorOptions", "random_dropout", random_dropout, 0.0, 1.0);
  CheckOptionRange("SensorOptions", "flying_edge_jump", flying_edge_jump, 0.001, 100.0);
  CheckOptionRange("SensorOptions", "flying_probability", flying_probability, 0.0, 1.0);
  CheckOptionRange("SensorOptions", "exposure_stops", exposure_stops, 0.0, 4.0);
  CheckOptionRange("SensorOptions", "white_balance", white_balance, 0.0, 0.5);
  CheckOptionRange("SensorOptions", "color_period_frames", color_period_frames, 1.0, 1e6);
  CheckOptionRange("SensorOptions", "pixel_noise", pixel_noise, 0.0, 128.0);
}

void ReadOptions(const OptionsNode& node, SensorOptions* options) {
  node.Get("enabled", &options->enabled);
  node.Get("sigma_at_1m", &options->sigma_at_1m);
  node.Get("quantization_at_1m", &options->quantization_at_1m);
  node.Get("min_range", &options->min_range);
  node.Get("max_range", &options->max_range);
  node.Get("dropout_grazing_degrees", &options->dropout_grazing_degrees);
  node.Get("dark_luminance", &options->dark_luminance);
  node.Get("dark_dropout", &options->dark_dropout);
  node.Get("random_dropout", &options->random_dropout);
  node.Get("flying_edge_jump", &options->flying_edge_jump);
  node.Get("flying_probability", &options->flying_probability);
  node.Get("exposure_stops", &options->exposure_stops);
  node.Get("white_balance", &options->white_balance);
  node.Get("color_period_frames", &options->color_period_frames);
  node.Get("pixel_noise", &options->pixel_noise);
}

void ApplySensor(const SensorOptions& options, uint64_t frame_index, const std::vector<float>& cos_incidence,
                 RgbdFrame* frame) {
  if (!options.enabled) return;
  const int width = frame->width, height = frame->height;
  const size_t n = static_cast<size_t>(width) * static_cast<size_t>(height);
  const std::vector<float> ideal = frame->depth;
  const float sigma_at_1m = static_cast<float>(options.sigma_at_1m);
  const float quantum_at_1m = static_cast<float>(options.quantization_at_1m);
  const float cos_dropout = static_cast<float>(std::cos(options.dropout_grazing_degrees * kPi / 180.0));
  for (size_t i = 0; i < n; ++i) {
    const float t = ideal[i];
    if (t <= 0.0f) continue;
    const Rgb& c = frame->color[i];
    const float luminance = 0.299f * c.x() + 0.587f * c.y() + 0.114f * c.z();
    const bool dark = luminance < options.dark_luminance &&
                      PixelUniform(options.seed, frame_index, i, 1) < options.dark_dropout;
    const bool speckle = PixelUniform(options.seed, frame_index, i, 2) < options.random_dropout;
    if (cos_incidence[i] < cos_dropout || dark || speckle) {
      frame->depth[i] = 0.0f;
      continue;
    }
    float depth = t + sigma_at_1m * t * t * PixelGaussian(options.seed, frame_index, i);
    if (quantum_at_1m > 0.0f) {
      const float quantum = quantum_at_1m * t * t;
      depth = std::round(depth / quantum) * quantum;
    }
    depth = std::max(depth, 0.0f);
    if ((options.min_range > 0.0 && depth < options.min_range) || (options.max_range > 0.0 && depth > options.max_range)) {
      depth = 0.0f;
    }
    frame->depth[i] = depth;
  }
  if (options.flying_probability > 0.0) {
    // Pixels at a jump of the ideal depth blend their depth with the farther or nearer neighbour's.
    const float jump = static_cast<float>(options.flying_edge_jump);
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        const size_t i = static_cast<size_t>(v) * width + u;
        if (frame->depth[i] <= 0.0f) continue;
        float other = 0.0f;
        for (const auto& [du, dv] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
          const int uu = u + du, vv = v + dv;
          if (uu < 0 || vv < 0 || uu >= width || vv >= height) continue;
          const float d = ideal[static_cast<size_t>(vv) * width + uu];
          if (d > 0.0f && std::abs(d - ideal[i]) > jump && std::abs(d - ideal[i]) > std::abs(other - ideal[i])) other = d;
        }
        if (other <= 0.0f || PixelUniform(options.seed, frame_index, i, 3) >= options.flying_probability) continue;
        const float w = PixelUniform(options.seed, frame_index, i, 4);
        frame->depth[i] = frame->depth[i] + w * (other - ideal[i]);
      }
    }
  }
  if (options.exposure_stops > 0.0 || options.white_balance > 0.0 || options.pixel_noise > 0.0) {
    const double f = static_cast<double>(frame_index);
    const double exposure = std::exp2(options.exposure_stops * SmoothNoise(options.seed, 10, f, options.color_period_frames));
    Eigen::Array3f gain;
    for (int ch = 0; ch < 3; ++ch) {
      gain[ch] = static_cast<float>(
          exposure * std::max(0.2, 1.0 + options.white_balance * SmoothNoise(options.seed, 11 + ch, f, options.color_period_frames)));
    }
    const float noise = static_cast<float>(options.pixel_noise);
    for (size_t i = 0; i < n; ++i) {
      Eigen::Array3f c = frame->color[i].cast<float>().array() * gain;
      if (noise > 0.0f) {
        for (int ch = 0; ch < 3; ++ch) c[ch] += noise * PixelGaussian(options.seed + 1 + ch, frame_index, i);
      }
      frame->color[i] = c.max(0.0f).min(255.0f).round().cast<uint8_t>().matrix();
    }
  }
}

void PoseDriftOptions::Check() const {
  CheckOptionRange("PoseDriftOptions", "translation_sigma", translation_sigma, 0.0, 10.0);
  CheckOptionRange("PoseDriftOptions", "yaw_sigma_degrees", yaw_sigma_degrees, 0.0, 45.0);
  CheckOptionRange("PoseDriftOptions", "correlation_length", correlation_length, 0.01, 1e6);
}

void ReadOptions(const OptionsNode& node, PoseDriftOptions* options) {
  node.Get("translation_sigma", &options->translation_sigma);
  node.Get("yaw_sigma_degrees", &options->yaw_sigma_degrees);
  node.Get("correlation_length", &options->correlation_length);
}

std::vector<Rigid3d> DriftPoses(const std::vector<Rigid3d>& world_from_camera, const PoseDriftOptions& options,
                                uint64_t stream) {
  options.Check();
  std::vector<Rigid3d> drifted = world_from_camera;
  if (world_from_camera.empty() || (options.translation_sigma == 0.0 && options.yaw_sigma_degrees == 0.0)) {
    return drifted;
  }
  // Each error decays by exp(-d / length) over a step of d metres and gains the noise that keeps its
  // standard deviation at sigma; the first pose's error is 0.
  const Eigen::Vector3d sigma(options.translation_sigma, options.translation_sigma, options.translation_sigma / 3.0);
  const double yaw_sigma = options.yaw_sigma_degrees * kPi / 180.0;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  double yaw = 0.0;
  for (size_t i = 1; i < world_from_camera.size(); ++i) {
    const Eigen::Vector3d& p = world_from_camera[i].translation;
    const double travelled = (p - world_from_camera[i - 1].translation).norm() +
                             0.3 * world_from_camera[i].rotation.angularDistance(world_from_camera[i - 1].rotation);
    const double keep = std::exp(-travelled / options.correlation_length);
    const double fresh = std::sqrt(1.0 - keep * keep);
    for (int a = 0; a < 3; ++a) {
      offset[a] = keep * offset[a] + fresh * sigma[a] * PixelGaussian(options.seed, stream, 4 * i + a);
    }
    yaw = keep * yaw + fresh * yaw_sigma * PixelGaussian(options.seed, stream, 4 * i + 3);
    // The yaw error turns the camera about its own position.
    drifted[i].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())) * world_from_camera[i].rotation;
    drifted[i].translation = p + offset;
  }
  return drifted;
}

}  // namespace smnet::sim
