#include "sim/episode_io.h"

#include <filesystem>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/draco_codec.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/json_reader.h"

namespace smnet::sim {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kEpisodeSchema = "smnet.episode";
constexpr const char* kManifestSchema = "smnet.dataset";
constexpr int kFormatVersion = 1;

// Stored clouds keep 14-bit positions (about 2 mm over 30 m) and let Draco reorder points.
DracoEncodeOptions StoredCloudEncoding() {
  DracoEncodeOptions options;
  options.position_bits = 14;
  options.speed = 5;
  return options;
}

json TourJson(const TourRecord& tour) {
  json agent = json::array(), cameras = json::array();
  for (const AgentPose& pose : tour.agent) agent.push_back({pose.xy.x(), pose.xy.y(), pose.heading});
  json device = json::array();
  for (const Rigid3d& pose : tour.world_from_camera) cameras.push_back(PoseToJsonValue(pose));
  for (const Rigid3d& pose : tour.device_world_from_camera) device.push_back(PoseToJsonValue(pose));
  json out{{"steps", tour.agent.size()}, {"points", tour.num_points}, {"agent", agent},
           {"world_from_camera", cameras}};
  if (!tour.device_world_from_camera.empty()) out["device_world_from_camera"] = device;
  return out;
}

// One layout's presence of an object; `place_seen_key` names its place-seen flag, written when `has_place_seen`.
json PresenceJson(bool present, const Box3& box, int voxels, bool observed, bool has_place_seen,
                  const char* place_seen_key, bool place_seen) {
  if (!present) return nullptr;
  json presence{{"box", BoxToJsonValue(box)}, {"observed_voxels", voxels}, {"observed", observed}};
  if (has_place_seen) presence[place_seen_key] = place_seen;
  return presence;
}

json ParseFile(const std::string& path) { return JsonReader(path).Parse(ReadFileToString(path)); }

ObjectState ParseState(const JsonReader& reader, const std::string& name, const std::string& path) {
  for (ObjectState state : {ObjectState::kUnchanged, ObjectState::kMoved, ObjectState::kRemoved, ObjectState::kAdded}) {
    if (name == ObjectStateName(state)) return state;
  }
  if (name == ObjectStateName(ObjectState::kUnobserved)) {
    reader.Fail(path, "state 'unobserved' is not a truth state: the truth says what happened to each object");
  }
  reader.Fail(path, "unknown state '" + name + "' (unchanged, moved, removed, added)");
}

TourRecord ReadTour(const JsonReader& reader, const json& value, const std::string& path) {
  TourRecord tour;
  tour.num_points = reader.Integer(reader.Field(value, path, "points"), path + ".points");
  const json& agent = reader.Array(reader.Field(value, path, "agent"), path + ".agent");
  for (size_t i = 0; i < agent.size(); ++i) {
    const std::string p = path + ".agent[" + std::to_string(i) + "]";
    const json& a = reader.Array(agent[i], p, 3);
    AgentPose pose;
    pose.xy = Eigen::Vector2d(reader.Number(a[0], p), reader.Number(a[1], p));
    pose.heading = reader.Number(a[2], p);
    tour.agent.push_back(pose);
  }
  const auto read_poses = [&](const char* key, std::vector<Rigid3d>* poses) {
    const json& cameras = reader.Array(reader.Field(value, path, key), path + "." + key);
    if (cameras.size() != agent.size()) reader.Fail(path + "." + key, "not one pose per agent step");
    for (size_t i = 0; i < cameras.size(); ++i) {
      poses->push_back(reader.Pose(cameras[i], path + "." + key + "[" + std::to_string(i) + "]"));
    }
  };
  read_poses("world_from_camera", &tour.world_from_camera);
  if (value.contains("device_world_from_camera")) {
    read_poses("device_world_from_camera", &tour.device_world_from_camera);
  } else {
    tour.device_world_from_camera = tour.world_from_camera;
  }
  return tour;
}

std::string FramePath(const std::string& dir, const char* layout, size_t index, const char* kind) {
  char name[64];
  std::snprintf(name, sizeof(name), "frames_%s/%06zu_%s.png", layout, index, kind);
  return (fs::path(dir) / name).string();
}

void WriteFrames(const TourRecord& tour, const std::string& dir, const char* layout) {
  fs::create_directories(fs::path(dir) / (std::string("frames_") + layout));
  for (size_t i = 0; i < tour.frames.size(); ++i) {
    const RgbdFrame& frame = tour.frames[i];
    cv::Mat depth(frame.height, frame.width, CV_16UC1);
    cv::Mat color(frame.height, frame.width, CV_8UC3);
    for (int y = 0; y < frame.height; ++y) {
      for (int x = 0; x < frame.width; ++x) {
        const size_t p = static_cast<size_t>(y) * frame.width + x;
        depth.at<uint16_t>(y, x) = static_cast<uint16_t>(std::min(65535.0, std::round(frame.depth[p] * 1000.0)));
        const Rgb& c = frame.color[p];
        color.at<cv::Vec3b>(y, x) = cv::Vec3b(c[2], c[1], c[0]);
      }
    }
    std::vector<uint8_t> png;
    cv::imencode(".png", depth, png);
    WriteFileAtomically(FramePath(dir, layout, i, "depth"), png.data(), png.size());
    cv::imencode(".png", color, png);
    WriteFileAtomically(FramePath(dir, layout, i, "color"), png.data(), png.size());
  }
}

std::vector<RgbdFrame> ReadFrames(const std::string& dir, const char* layout, size_t count) {
  std::vector<RgbdFrame> frames(count);
  for (size_t i = 0; i < count; ++i) {
    const std::string depth_path = FramePath(dir, layout, i, "depth");
    const std::string color_path = FramePath(dir, layout, i, "color");
    const cv::Mat depth = cv::imread(depth_path, cv::IMREAD_UNCHANGED);
    const cv::Mat color = cv::imread(color_path, cv::IMREAD_COLOR);
    if (depth.empty() || depth.type() != CV_16UC1) throw InputError(depth_path + ": not a 16-bit depth PNG");
    if (color.empty() || color.size() != depth.size()) throw InputError(color_path + ": missing or not the depth's size");
    RgbdFrame& frame = frames[i];
    frame.width = depth.cols;
    frame.height = depth.rows;
    for (int y = 0; y < depth.rows; ++y) {
      for (int x = 0; x < depth.cols; ++x) {
        frame.depth.push_back(depth.at<uint16_t>(y, x) / 1000.0f);
        const cv::Vec3b c = color.at<cv::Vec3b>(y, x);
        frame.color.emplace_back(c[2], c[1], c[0]);
        frame.instance.push_back(-1);
      }
    }
  }
  return frames;
}

}  // namespace

void WriteEpisode(const Episode& episode, const std::string& dir) {
  fs::create_directories(dir);
  json objects = json::array(), matches = json::array();
  for (const ObjectTruth& o : episode.objects) {
    objects.push_back(json{{"uid", o.uid},
                           {"label", o.label},
                           {"category", o.category},
                           {"instance", o.instance},
                           {"state", ObjectStateName(o.state)},
                           {"a", PresenceJson(o.in_a, o.box_a, o.observed_voxels_a, o.observed_a, o.has_place_seen,
                                              "place_seen_in_b", o.place_seen_in_b)},
                           {"b", PresenceJson(o.in_b, o.box_b, o.observed_voxels_b, o.observed_b, o.has_place_seen,
                                              "place_seen_in_a", o.place_seen_in_a)}});
    if (o.in_a && o.in_b) matches.push_back(o.uid);
  }
  const json doc{{"schema", kEpisodeSchema},
                 {"version", kFormatVersion},
                 {"id", episode.id},
                 {"split", SplitName(episode.split)},
                 {"seed", episode.seed},
                 {"preset", episode.preset},
                 {"floor_area_m2", episode.floor_area_m2},
                 {"num_rooms", episode.num_rooms},
                 {"camera", CameraToJsonValue(episode.camera)},
                 {"b_from_a",
                  {{"yaw", episode.b_from_a.yaw},
                   {"translation", {episode.b_from_a.translation.x(), episode.b_from_a.translation.y(),
                                    episode.b_from_a.translation.z()}}}},
                 {"objects", objects},
                 {"matches", matches},
                 {"frames", !episode.a.frames.empty()},
                 {"tours", {{"a", TourJson(episode.a)}, {"b", TourJson(episode.b)}}}};
  WriteDrc((fs::path(dir) / "a.drc").string(), episode.a.cloud, StoredCloudEncoding());
  WriteDrc((fs::path(dir) / "b.drc").string(), episode.b.cloud, StoredCloudEncoding());
  if (!episode.a.frames.empty()) WriteFrames(episode.a, dir, "a");
  if (!episode.b.frames.empty()) WriteFrames(episode.b, dir, "b");
  // The episode file goes last, so a directory with an episode.json is complete.
  WriteFileAtomically((fs::path(dir) / "episode.json").string(), doc.dump(1));
}

Episode ReadEpisode(const std::string& dir, bool load_clouds, bool load_frames) {
  const std::string path = (fs::path(dir) / "episode.json").string();
  const json doc = ParseFile(path);
  const JsonReader reader(path);
  reader.CheckSchema(doc, kEpisodeSchema, kFormatVersion);
  Episode episode;
  episode.id = reader.String(reader.Field(doc, "$", "id"), "$.id");
  try {
    episode.split = ParseSplit(reader.String(reader.Field(doc, "$", "split"), "$.split"));
  } catch (const InputError& e) {
    reader.Fail("$.split", e.what());
  }
  episode.seed = reader.Unsigned(reader.Field(doc, "$", "seed"), "$.seed");
  episode.preset = reader.String(reader.Field(doc, "$", "preset"), "$.preset");
  episode.floor_area_m2 = reader.Number(reader.Field(doc, "$", "floor_area_m2"), "$.floor_area_m2");
  episode.num_rooms = static_cast<int>(reader.Integer(reader.Field(doc, "$", "num_rooms"), "$.num_rooms"));
  episode.camera = reader.Camera(reader.Field(doc, "$", "camera"), "$.camera");
  const json& b_from_a = reader.Field(doc, "$", "b_from_a");
  episode.b_from_a.yaw = reader.Number(reader.Field(b_from_a, "$.b_from_a", "yaw"), "$.b_from_a.yaw");
  const json& t = reader.Array(reader.Field(b_from_a, "$.b_from_a", "translation"), "$.b_from_a.translation", 3);
  episode.b_from_a.translation = Eigen::Vector3d(reader.Number(t[0], "$.b_from_a.translation"),
                                                 reader.Number(t[1], "$.b_from_a.translation"),
                                                 reader.Number(t[2], "$.b_from_a.translation"));
  const json& objects = reader.Array(reader.Field(doc, "$", "objects"), "$.objects");
  for (size_t i = 0; i < objects.size(); ++i) {
    const std::string p = "$.objects[" + std::to_string(i) + "]";
    const json& o = objects[i];
    ObjectTruth truth;
    truth.uid = reader.Integer(reader.Field(o, p, "uid"), p + ".uid");
    truth.label = reader.String(reader.Field(o, p, "label"), p + ".label");
    truth.category = static_cast<int>(reader.Integer(reader.Field(o, p, "category"), p + ".category"));
    truth.instance = static_cast<int>(reader.Integer(reader.Field(o, p, "instance"), p + ".instance"));
    truth.state = ParseState(reader, reader.String(reader.Field(o, p, "state"), p + ".state"), p + ".state");
    // Episodes written before the place-seen flags have none; a newer one has one in every presence.
    int num_presences = 0, num_place_seen = 0;
    for (const char* layout : {"a", "b"}) {
      const json& presence = reader.Field(o, p, layout);
      if (presence.is_null()) continue;
      const std::string q = p + "." + layout;
      const Box3 box = reader.Box(reader.Field(presence, q, "box"), q + ".box");
      const int voxels = static_cast<int>(reader.Integer(reader.Field(presence, q, "observed_voxels"), q + ".observed_voxels"));
      const bool observed = reader.Bool(reader.Field(presence, q, "observed"), q + ".observed");
      const char* place_seen_key = layout[0] == 'a' ? "place_seen_in_b" : "place_seen_in_a";
      const bool has_place_seen = presence.contains(place_seen_key);
      const bool place_seen = has_place_seen && reader.Bool(presence.at(place_seen_key), q + "." + place_seen_key);
      ++num_presences;
      num_place_seen += has_place_seen ? 1 : 0;
      if (layout[0] == 'a') {
        truth.in_a = true;
        truth.box_a = box;
        truth.observed_voxels_a = voxels;
        truth.observed_a = observed;
        truth.place_seen_in_b = place_seen;
      } else {
        truth.in_b = true;
        truth.box_b = box;
        truth.observed_voxels_b = voxels;
        truth.observed_b = observed;
        truth.place_seen_in_a = place_seen;
      }
    }
    if (num_place_seen != 0 && num_place_seen != num_presences) {
      reader.Fail(p, "place_seen_in_b / place_seen_in_a given for one layout but not the other");
    }
    truth.has_place_seen = num_place_seen > 0;
    const bool consistent = (truth.state == ObjectState::kRemoved && truth.in_a && !truth.in_b) ||
                            (truth.state == ObjectState::kAdded && !truth.in_a && truth.in_b) ||
                            ((truth.state == ObjectState::kMoved || truth.state == ObjectState::kUnchanged) &&
                             truth.in_a && truth.in_b);
    if (!consistent) reader.Fail(p, "state " + std::string(ObjectStateName(truth.state)) + " disagrees with a/b presence");
    episode.objects.push_back(truth);
  }
  const json& tours = reader.Field(doc, "$", "tours");
  episode.a = ReadTour(reader, reader.Field(tours, "$.tours", "a"), "$.tours.a");
  episode.b = ReadTour(reader, reader.Field(tours, "$.tours", "b"), "$.tours.b");
  if (load_clouds) {
    const DecodeLimits limits;
    episode.a.cloud = ReadDrc((fs::path(dir) / "a.drc").string(), limits);
    episode.b.cloud = ReadDrc((fs::path(dir) / "b.drc").string(), limits);
    for (const TourRecord* tour : {&episode.a, &episode.b}) {
      if (static_cast<int64_t>(tour->cloud.size()) != tour->num_points) {
        throw InputError(dir + ": a cloud holds " + std::to_string(tour->cloud.size()) + " points, episode.json says " +
                         std::to_string(tour->num_points));
      }
    }
  }
  if (load_frames) {
    if (!reader.Bool(reader.Field(doc, "$", "frames"), "$.frames")) {
      throw InputError(path + ": the episode was generated without frames (smnet-sim generate --frames)");
    }
    episode.a.frames = ReadFrames(dir, "a", episode.a.agent.size());
    episode.b.frames = ReadFrames(dir, "b", episode.b.agent.size());
  }
  return episode;
}

std::vector<ManifestEntry> DatasetManifest::OfSplit(Split split) const {
  std::vector<ManifestEntry> out;
  for (const ManifestEntry& entry : episodes) {
    if (entry.split == split) out.push_back(entry);
  }
  return out;
}

void WriteManifest(const DatasetManifest& manifest, const std::string& dataset_dir) {
  fs::create_directories(dataset_dir);
  json episodes = json::array();
  for (const ManifestEntry& e : manifest.episodes) {
    episodes.push_back(json{{"id", e.id}, {"split", SplitName(e.split)}, {"seed", e.seed}});
  }
  const json doc{{"schema", kManifestSchema}, {"version", kFormatVersion}, {"preset", manifest.preset},
                 {"seed", manifest.seed}, {"episodes", episodes}};
  WriteFileAtomically((fs::path(dataset_dir) / "manifest.json").string(), doc.dump(1));
}

DatasetManifest ReadManifest(const std::string& dataset_dir) {
  const std::string path = (fs::path(dataset_dir) / "manifest.json").string();
  const json doc = ParseFile(path);
  const JsonReader reader(path);
  reader.CheckSchema(doc, kManifestSchema, kFormatVersion);
  DatasetManifest manifest;
  manifest.preset = reader.String(reader.Field(doc, "$", "preset"), "$.preset");
  manifest.seed = reader.Unsigned(reader.Field(doc, "$", "seed"), "$.seed");
  const json& episodes = reader.Array(reader.Field(doc, "$", "episodes"), "$.episodes");
  for (size_t i = 0; i < episodes.size(); ++i) {
    const std::string p = "$.episodes[" + std::to_string(i) + "]";
    ManifestEntry entry;
    entry.id = reader.String(reader.Field(episodes[i], p, "id"), p + ".id");
    if (entry.id.empty() || entry.id.find('/') != std::string::npos || entry.id[0] == '.') {
      reader.Fail(p + ".id", "'" + entry.id + "' is not a plain directory name");
    }
    try {
      entry.split = ParseSplit(reader.String(reader.Field(episodes[i], p, "split"), p + ".split"));
    } catch (const InputError& e) {
      reader.Fail(p + ".split", e.what());
    }
    entry.seed = reader.Unsigned(reader.Field(episodes[i], p, "seed"), p + ".seed");
    manifest.episodes.push_back(entry);
  }
  return manifest;
}

Dataset::Dataset(std::string dir) : dir_(std::move(dir)), manifest_(ReadManifest(dir_)) {}

Episode Dataset::Load(const std::string& id, bool load_clouds, bool load_frames) const {
  Episode episode = ReadEpisode((fs::path(dir_) / id).string(), load_clouds, load_frames);
  if (episode.id != id) throw InputError(dir_ + "/" + id + "/episode.json: its id is '" + episode.id + "'");
  return episode;
}

}  // namespace smnet::sim
