#include "sim/episode.h"

#include <algorithm>
#include <atomic>
#include <map>
#include <memory>

#include <tbb/parallel_for.h>

#include "common/error.h"
#include "common/options.h"
#include "sim/place_visibility.h"

namespace smnet::sim {
namespace {

// Frames rendered at once before their points are added, in order, to the clouds.
constexpr size_t kFrameBatch = 16;

void ReadCameraOptions(const OptionsNode& node, EpisodeOptions* options) {
  int width = options->camera.width;
  int height = options->camera.height;
  double hfov = 90.0;
  node.Get("width", &width);
  node.Get("height", &height);
  node.Get("hfov_degrees", &hfov);
  CheckOptionRange("camera", "hfov_degrees", hfov, 10.0, 170.0);
  options->camera = PinholeCamera::FromFov(width, height, hfov);
  node.Get("height_above_floor", &options->camera_height);
  node.Get("tilt_down_degrees", &options->tilt_down_degrees);
}

void ReadEpisodeSection(const OptionsNode& node, EpisodeOptions* options) {
  node.Get("max_height_above_camera", &options->max_height_above_camera);
  node.Get("voxel_size", &options->voxel_grid.voxel_size);
  node.Get("min_observed_voxels", &options->min_observed_voxels);
  node.Get("min_seen_place_samples", &options->min_seen_place_samples);
  node.Get("keep_frames", &options->keep_frames);
}

void ReadCaptureSection(const OptionsNode& node, EpisodeOptions* options) {
  if (node.Has("sensor")) {
    const OptionsNode sensor = node.Child("sensor");
    ReadOptions(sensor, &options->sensor);
    sensor.CheckNoUnknownKeys();
  }
  if (node.Has("pose_drift")) {
    const OptionsNode drift = node.Child("pose_drift");
    ReadOptions(drift, &options->pose_drift);
    drift.CheckNoUnknownKeys();
  }
  node.Get("delivery", &options->delivery);
  if (node.Has("fusion")) {
    const OptionsNode fusion = node.Child("fusion");
    ReadOptions(fusion, &options->fusion);
    fusion.CheckNoUnknownKeys();
  }
}

// Reads one section with `read`, rejects unknown keys and names the section in errors from Check().
template <typename Read, typename Check>
void LoadSection(const OptionsNode& root, const std::string& section, Read read, Check check) {
  if (!root.Has(section)) return;
  const OptionsNode node = root.Child(section);
  read(node);
  node.CheckNoUnknownKeys();
  try {
    check();
  } catch (const OptionsError& e) {
    throw OptionsError(node.Where("") + e.what());
  }
}

// Renders a tour of `scene` with `renderer` (built on it) and accumulates its cloud and the voxels seen of each object.
TourRecord RenderTour(const Scene& scene, const EmbreeRenderer& renderer, const NavigationMap& nav,
                      const EpisodeOptions& options, double floor_z, std::mt19937_64* rng,
                      std::map<int64_t, int>* observed_voxels, const std::function<void(double)>& progress,
                      double progress_offset) {
  TourRecord record;
  const Tour tour = PlanTour(nav, options.tour, rng);
  record.agent = tour.poses;
  for (const AgentPose& pose : tour.poses) {
    record.world_from_camera.push_back(AgentCameraPose(pose.xy.x(), pose.xy.y(), pose.heading, floor_z,
                                                       options.camera_height, options.tilt_down_degrees));
  }
  // The sensor's noise and the tracking drift of this tour; the ideal capture draws nothing, so its
  // episodes stay as they were.
  SensorOptions sensor = options.sensor;
  PoseDriftOptions drift = options.pose_drift;
  if (sensor.enabled) sensor.seed = static_cast<uint32_t>((*rng)());
  drift.seed = sensor.enabled ? static_cast<uint32_t>((*rng)()) : 0u;
  // The device fuses its frames with the poses it estimated.
  record.device_world_from_camera = DriftPoses(record.world_from_camera, drift, 0);
  const std::vector<Rigid3d>& estimated = record.device_world_from_camera;
  const bool fused = options.delivery == "fused";
  std::unique_ptr<TsdfFusion> fusion;
  if (fused) fusion = std::make_unique<TsdfFusion>(options.camera, options.fusion);
  VoxelGridAccumulator cloud(options.voxel_grid);
  std::map<int64_t, VoxelGridAccumulator> object_voxels;
  const size_t n = record.world_from_camera.size();
  for (size_t begin = 0; begin < n; begin += kFrameBatch) {
    const size_t end = std::min(n, begin + kFrameBatch);
    std::vector<RgbdFrame> frames(end - begin);
    std::vector<PointCloud> points(end - begin);
    std::vector<std::vector<int32_t>> instances(end - begin);
    tbb::parallel_for(begin, end, [&](size_t i) {
      frames[i - begin] = renderer.Render(options.camera, record.world_from_camera[i], sensor, i);
      points[i - begin] = UnprojectFrame(frames[i - begin], options.camera, estimated[i],
                                         options.max_height_above_camera, &instances[i - begin]);
    });
    for (size_t k = 0; k < frames.size(); ++k) {
      if (fused) {
        fusion->Integrate(frames[k], estimated[begin + k], begin + k);
      } else {
        cloud.Add(points[k]);
      }
      std::map<int64_t, PointCloud> per_object;
      for (size_t p = 0; p < points[k].size(); ++p) {
        const int32_t instance = instances[k][p];
        if (instance < 0) continue;
        const int64_t uid = scene.instances[instance].object_uid;
        if (uid < 0) continue;
        per_object[uid].Add(points[k].positions[p], points[k].colors[p]);
      }
      for (const auto& [uid, object_points] : per_object) {
        auto it = object_voxels.try_emplace(uid, options.voxel_grid).first;
        it->second.Add(object_points);
      }
      if (options.keep_frames) record.frames.push_back(std::move(frames[k]));
    }
    if (progress) progress(progress_offset + 0.5 * static_cast<double>(end) / static_cast<double>(n));
  }
  record.cloud = fused ? fusion->ExtractVertices() : cloud.Result();
  record.num_points = static_cast<int64_t>(record.cloud.size());
  for (const auto& [uid, voxels] : object_voxels) (*observed_voxels)[uid] = static_cast<int>(voxels.num_voxels());
  return record;
}

// Whether the tour `record`, rendered with `renderer`, saw the place of each object of `layout`
// (boxes in the tour's frame), by uid.
std::map<int64_t, bool> PlacesSeenByTour(const EmbreeRenderer& renderer, const EpisodeOptions& options,
                                         const TourRecord& record, const Layout& layout) {
  std::vector<Box3> places;
  for (const PlacedObject& object : layout.objects) places.push_back(object.box);
  const PlaceVisibility visibility(renderer, options.camera, record.world_from_camera);
  const std::vector<bool> seen = visibility.PlacesSeen(places, options.min_seen_place_samples);
  std::map<int64_t, bool> by_uid;
  for (size_t i = 0; i < layout.objects.size(); ++i) by_uid[layout.objects[i].uid] = seen[i];
  return by_uid;
}

}  // namespace

void EpisodeOptions::Check() const {
  environment.Check();
  navigation.Check();
  layout.Check();
  tour.Check();
  camera.Check();
  CheckOptionRange("EpisodeOptions", "camera_height", camera_height, 0.2, 3.0);
  CheckOptionRange("EpisodeOptions", "tilt_down_degrees", tilt_down_degrees, -89.0, 89.0);
  CheckOptionRange("EpisodeOptions", "max_height_above_camera", max_height_above_camera, -1.0, 10.0);
  voxel_grid.Check();
  sensor.Check();
  pose_drift.Check();
  if (delivery != "voxels" && delivery != "fused") {
    throw OptionsError("EpisodeOptions.delivery = " + delivery + ": must be voxels or fused");
  }
  fusion.Check();
  CheckOptionRange("EpisodeOptions", "min_observed_voxels", min_observed_voxels, 1, 1000000);
  CheckOptionRange("EpisodeOptions", "min_seen_place_samples", min_seen_place_samples, 1, kNumPlaceSamples);
  if (environment_up_axis != "y" && environment_up_axis != "z") {
    throw OptionsError("EpisodeOptions.environment_up_axis = " + environment_up_axis + ": must be y or z");
  }
  CheckOptionPositive("EpisodeOptions", "environment_scale", environment_scale);
}

EpisodeOptions LoadEpisodeOptions(const std::string& path, const std::string& preset, const std::string& capture) {
  EpisodeOptions options;
  const OptionsNode root = OptionsNode::LoadFile(path);
  const std::string environment_section = "environment_" + preset;
  if (!root.Has(environment_section)) {
    throw OptionsError(path + ": no section '" + environment_section + "' for preset '" + preset + "'");
  }
  LoadOptions(root.Child(environment_section), &options.environment);
  if (root.Has("navigation")) LoadOptions(root.Child("navigation"), &options.navigation);
  if (root.Has("layout")) LoadOptions(root.Child("layout"), &options.layout);
  if (root.Has("tour")) LoadOptions(root.Child("tour"), &options.tour);
  // A preset may override tour options, for flats too small for the paper's clearances.
  if (root.Has("tour_" + preset)) LoadOptions(root.Child("tour_" + preset), &options.tour);
  LoadSection(root, "camera", [&](const OptionsNode& n) { ReadCameraOptions(n, &options); },
              [&] { options.Check(); });
  LoadSection(root, "episode", [&](const OptionsNode& n) { ReadEpisodeSection(n, &options); },
              [&] { options.Check(); });
  const std::string capture_section = "capture_" + capture;
  if (capture != "ideal" && !root.Has(capture_section)) {
    throw OptionsError(path + ": no section '" + capture_section + "' for capture '" + capture + "'");
  }
  LoadSection(root, capture_section, [&](const OptionsNode& n) { ReadCaptureSection(n, &options); },
              [&] { options.Check(); });
  // Sections of other presets and captures are known keys this one does not read.
  for (const std::string& key : root.Keys()) {
    if (key.rfind("environment_", 0) == 0 || key.rfind("tour_", 0) == 0 || key.rfind("capture_", 0) == 0) root.Has(key);
  }
  root.CheckNoUnknownKeys();
  options.Check();
  return options;
}

EpisodeWorld BuildEpisodeWorld(const EpisodeOptions& options, const AssetLibrary& assets, Split split, uint64_t seed) {
  options.Check();
  // Independent streams for the environment, the layouts and each tour, so one part changing
  // its number of draws does not change the others.
  std::mt19937_64 seeder(seed);
  EpisodeWorld world;
  const uint32_t environment_seed = static_cast<uint32_t>(seeder());
  std::mt19937_64 layout_rng(seeder());
  world.tour_seed_a = seeder();
  world.tour_seed_b = seeder();
  world.environment = options.environment_mesh.empty()
                          ? GenerateEnvironment(options.environment, environment_seed, assets, split)
                          : LoadEnvironment(options.environment_mesh, options.environment_up_axis,
                                            options.environment_scale);
  const NavigationMap empty_nav(world.environment.scene, world.environment, options.navigation);
  world.layouts = SampleLayouts(world.environment, empty_nav, assets, split, options.layout, &layout_rng);
  world.scene_a = SceneWithObjects(world.environment, world.layouts.initial, assets, Yaw3d());
  world.scene_b = SceneWithObjects(world.environment, world.layouts.modified_in_a, assets, world.layouts.b_from_a);
  return world;
}

Episode GenerateEpisode(const EpisodeOptions& options, const AssetLibrary& assets, Split split, uint64_t seed,
                        const std::string& id, const std::function<void(double)>& progress) {
  const EpisodeWorld world = BuildEpisodeWorld(options, assets, split, seed);
  const Environment& environment = world.environment;
  const LayoutPair& layouts = world.layouts;
  Episode episode;
  episode.id = id;
  episode.split = split;
  episode.seed = seed;
  episode.camera = options.camera;
  episode.floor_area_m2 = environment.floor_area_m2;
  episode.num_rooms = static_cast<int>(environment.rooms.size());
  episode.b_from_a = layouts.b_from_a;

  // Tours walk among the objects of their own layout, in their own frame, on independent paths.
  // Each tour then looks for the other layout's places in its own scene: B's boxes moved into
  // frame A (modified_in_a, as sampled) and A's boxes moved into frame B by b_from_a.
  std::map<int64_t, int> seen_a, seen_b;
  std::map<int64_t, bool> place_seen_in_a, place_seen_in_b;
  {
    const NavigationMap nav_a(world.scene_a, environment, options.navigation);
    const EmbreeRenderer renderer(world.scene_a);
    std::mt19937_64 rng(world.tour_seed_a);
    episode.a =
        RenderTour(world.scene_a, renderer, nav_a, options, environment.floor_z, &rng, &seen_a, progress, 0.0);
    place_seen_in_a = PlacesSeenByTour(renderer, options, episode.a, layouts.modified_in_a);
  }
  {
    const NavigationMap nav_b(world.scene_b, environment, options.navigation, layouts.b_from_a);
    const EmbreeRenderer renderer(world.scene_b);
    std::mt19937_64 rng(world.tour_seed_b);
    episode.b =
        RenderTour(world.scene_b, renderer, nav_b, options, environment.floor_z, &rng, &seen_b, progress, 0.5);
    place_seen_in_b =
        PlacesSeenByTour(renderer, options, episode.b, TransformLayout(layouts.initial, layouts.b_from_a));
  }

  std::map<int64_t, ObjectTruth> truths;
  for (const auto& [uid, state] : layouts.states) {
    ObjectTruth& truth = truths[uid];
    truth.uid = uid;
    truth.state = state;
  }
  const auto fill = [&](const Layout& layout, bool in_a) {
    for (const PlacedObject& object : layout.objects) {
      ObjectTruth& truth = truths.at(object.uid);
      truth.category = object.category;
      truth.instance = object.instance;
      truth.label = assets.CategoryName(object.category);
      truth.has_place_seen = true;
      const std::map<int64_t, int>& seen = in_a ? seen_a : seen_b;
      const auto it = seen.find(object.uid);
      const int voxels = it == seen.end() ? 0 : it->second;
      if (in_a) {
        truth.in_a = true;
        truth.box_a = object.box;
        truth.observed_voxels_a = voxels;
        truth.observed_a = voxels >= options.min_observed_voxels;
        truth.place_seen_in_b = place_seen_in_b.at(object.uid);
      } else {
        truth.in_b = true;
        truth.box_b = object.box;
        truth.observed_voxels_b = voxels;
        truth.observed_b = voxels >= options.min_observed_voxels;
        truth.place_seen_in_a = place_seen_in_a.at(object.uid);
      }
    }
  };
  fill(layouts.initial, true);
  fill(layouts.modified, false);
  for (auto& [uid, truth] : truths) episode.objects.push_back(std::move(truth));
  if (progress) progress(1.0);
  return episode;
}

TourViews TourViewsOf(const Episode& episode, const TourRecord& tour) {
  TourViews views;
  views.camera = episode.camera;
  views.world_from_camera = tour.device_world_from_camera;
  return views;
}

}  // namespace smnet::sim
