// Pinhole RGB-D rendering of a Scene with Embree, and unprojection of frames into world points.
// Camera frame: x right, y down, z forward (OpenCV), metres.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "common/point_cloud.h"
#include "common/rigid_transform.h"
#include "common/tour_views.h"
#include "sim/mesh.h"
#include "sim/sensor.h"

namespace smnet::sim {

struct RgbdFrame {
  int width = 0;
  int height = 0;
  // Depth along the optical axis per pixel, row-major, metres; 0 where nothing was hit.
  std::vector<float> depth;
  // Albedo with simple shading per pixel, row-major.
  std::vector<Rgb> color;
  // Index into Scene::instances of the surface seen per pixel, -1 where nothing was hit.
  std::vector<int32_t> instance;
};

// Renders one Scene; building it makes the BVH once, Render may be called from many threads.
class EmbreeRenderer {
 public:
  // `include_ceiling` false leaves instances with is_ceiling out (for top-down maps and navigation).
  explicit EmbreeRenderer(const Scene& scene, bool include_ceiling = true);
  ~EmbreeRenderer();
  EmbreeRenderer(const EmbreeRenderer&) = delete;
  EmbreeRenderer& operator=(const EmbreeRenderer&) = delete;

  // The frame seen from `world_from_camera`, through `sensor`'s imperfections (none by default);
  // `frame_index` seeds them.
  RgbdFrame Render(const PinholeCamera& camera, const Rigid3d& world_from_camera,
                   const SensorOptions& sensor = {}, uint64_t frame_index = 0) const;

  // First hit of the ray origin + t * direction (world, direction need not be unit) for t in
  // (0, max_t]; returns false when nothing is hit. `t`, `instance` and the unit `normal` may be null.
  bool CastRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double max_t, double* t,
               int32_t* instance, Eigen::Vector3d* normal) const;

  // Whether anything is hit along origin + t * direction (world, direction need not be unit) for t
  // in (0, max_t]: an Embree occlusion ray, cheaper than CastRay as it stops at any hit.
  bool Occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double max_t) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The world points of a frame, keeping points at most `max_height_above_camera` metres above the
// camera centre (the paper drops higher points, mostly ceiling). `instances`, when not null,
// receives the Scene instance index of each kept point.
PointCloud UnprojectFrame(const RgbdFrame& frame, const PinholeCamera& camera, const Rigid3d& world_from_camera,
                          double max_height_above_camera = 0.5, std::vector<int32_t>* instances = nullptr);

// The camera pose of an agent standing at (x, y) on a floor at height `floor_z` facing `heading`
// (radians about +z from +x), camera `camera_height` metres up and tilted `tilt_down_degrees` down.
Rigid3d AgentCameraPose(double x, double y, double heading, double floor_z, double camera_height,
                        double tilt_down_degrees);

}  // namespace smnet::sim
