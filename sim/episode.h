// One episode (paper section 3.2): an environment under an initial and a modified layout, an
// egocentric RGB-D tour of each rendered with Embree, the accumulated point clouds and the ground truth.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/box3.h"
#include "common/point_cloud.h"
#include "common/point_cloud_ops.h"
#include "common/rigid_transform.h"
#include "common/tour_views.h"
#include "sim/assets.h"
#include "sim/environment.h"
#include "sim/layout.h"
#include "sim/navigation.h"
#include "sim/reconstruction.h"
#include "sim/renderer.h"
#include "sim/tour.h"

namespace smnet {
class OptionsNode;
}

namespace smnet::sim {

struct EpisodeOptions {
  EnvironmentOptions environment;
  NavigationOptions navigation;
  LayoutOptions layout;
  TourOptions tour;
  PinholeCamera camera = PinholeCamera::FromFov(320, 240, 90.0);
  // Camera height above the floor and downward tilt (paper: 22.5 degrees).
  double camera_height = 1.5;
  double tilt_down_degrees = 22.5;
  // Points higher than this above the camera are dropped (paper: 0.5 m).
  double max_height_above_camera = 0.5;
  VoxelGridOptions voxel_grid;
  // The capture (configs/sim.yaml's capture_<name> sections): the sensor's imperfections and the tracking
  // drift (off: ideal frames and exact poses), and how a tour's cloud is delivered: "voxels" (every
  // frame's points in voxel_grid voxels) or "fused" (the vertices of a TSDF mesh of the frames, as
  // reconstruction tools write them).
  SensorOptions sensor;
  PoseDriftOptions pose_drift;
  std::string delivery = "voxels";
  FusionOptions fusion;
  // An object counts as observed when at least this many 3 cm voxels of it were seen.
  int min_observed_voxels = 20;
  // The other tour saw an object's place when it saw at least this many of the place's 10 sample
  // points (PlaceSamplePoints: centre, octant centres, bottom-face centre), in [1, 10].
  int min_seen_place_samples = 3;
  // When set, the environment is this mesh file (OBJ, PLY, glTF) instead of a procedural one.
  std::string environment_mesh;
  // Its up axis ("y" or "z") and the scale that turns its units into metres.
  std::string environment_up_axis = "z";
  double environment_scale = 1.0;
  // Keep the rendered frames in the episode (for the RGB-D upload path); they are large.
  bool keep_frames = false;
  void Check() const;
};
// Reads the sections environment_<preset>, navigation, layout, tour, camera, episode and capture_<capture>
// of configs/sim.yaml; "ideal" needs no section (ideal frames, exact poses, voxels).
EpisodeOptions LoadEpisodeOptions(const std::string& path, const std::string& preset,
                                  const std::string& capture = "ideal");

// What one layout's tour saw.
struct TourRecord {
  // The accumulated, voxel-downsampled cloud in the layout's frame (empty when not loaded).
  PointCloud cloud;
  // Points in that cloud, known also when the cloud was not loaded.
  int64_t num_points = 0;
  // The agent's poses and the matching camera poses (world_from_camera, layout frame), one per step.
  std::vector<AgentPose> agent;
  std::vector<Rigid3d> world_from_camera;
  // The poses the device estimated (world_from_camera with the capture's tracking drift), with which it
  // fused `cloud` and which it uploads with it; the same as world_from_camera for the ideal capture and in
  // episodes written before them.
  std::vector<Rigid3d> device_world_from_camera;
  // The rendered frames, only when EpisodeOptions::keep_frames.
  std::vector<RgbdFrame> frames;
};

// Ground truth of one object of the episode.
struct ObjectTruth {
  int64_t uid = 0;
  std::string label;
  int category = 0;
  int instance = 0;
  ObjectState state = ObjectState::kUnchanged;
  // Presence, box (in that layout's frame), seen voxels and observed flag in layouts A and B.
  bool in_a = false;
  bool in_b = false;
  Box3 box_a;
  Box3 box_b;
  int observed_voxels_a = 0;
  int observed_voxels_b = 0;
  bool observed_a = false;
  bool observed_b = false;
  // Whether the other tour saw this object's place (PlaceVisibility, at least
  // EpisodeOptions::min_seen_place_samples sample points): place_seen_in_b, for an object in A,
  // whether tour B saw box_a moved into frame B by b_from_a, in B's scene; place_seen_in_a, for an
  // object in B, whether tour A saw box_b moved into frame A, in A's scene. The place is where the
  // object stood in that layout, whatever its state: the object itself may or may not be there in
  // the other scene. A flag is false when the object is not in its layout; both are false and
  // has_place_seen is false in episodes written before these flags.
  bool has_place_seen = false;
  bool place_seen_in_b = false;
  bool place_seen_in_a = false;
};

struct Episode {
  std::string id;
  Split split = Split::kTrain;
  uint64_t seed = 0;
  std::string preset;
  double floor_area_m2 = 0.0;
  int num_rooms = 0;
  PinholeCamera camera = PinholeCamera::FromFov(320, 240, 90.0);
  // The transform from layout A's frame to layout B's (the random motion of the modified environment).
  Yaw3d b_from_a;
  std::vector<ObjectTruth> objects;
  TourRecord a;
  TourRecord b;
};

// The camera and poses of one of `episode`'s tours (its `a` or `b`), as a client uploads them with the tour.
TourViews TourViewsOf(const Episode& episode, const TourRecord& tour);

// The two scenes of an episode before any rendering: the environment, both layouts, and the
// environment with each layout's objects in that layout's frame.
struct EpisodeWorld {
  Environment environment;
  LayoutPair layouts;
  Scene scene_a;
  Scene scene_b;
  // Seeds of the two tours, drawn from the episode seed.
  uint64_t tour_seed_a = 0;
  uint64_t tour_seed_b = 0;
};
EpisodeWorld BuildEpisodeWorld(const EpisodeOptions& options, const AssetLibrary& assets, Split split, uint64_t seed);

// Generates one episode; deterministic in (options, assets' catalog, split, seed, id), whatever
// the number of threads. `progress`, when set, is called with the fraction of frames rendered.
Episode GenerateEpisode(const EpisodeOptions& options, const AssetLibrary& assets, Split split, uint64_t seed,
                        const std::string& id, const std::function<void(double)>& progress = nullptr);

}  // namespace smnet::sim
