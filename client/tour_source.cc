#include "client/tour_source.h"

#include <filesystem>
#include <initializer_list>
#include <set>

#include <nlohmann/json.hpp>

#include "client/png_io.h"
#include "client/voxel_filter.h"
#include "common/draco_codec.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/json_reader.h"
#include "common/ply_io.h"

namespace smnet::client {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

bool IsFile(const fs::path& path) {
  std::error_code error;
  return fs::is_regular_file(path, error);
}

bool IsDirectory(const fs::path& path) {
  std::error_code error;
  return fs::is_directory(path, error);
}

// Rejects a key of `value` that is not in `allowed`, so a misspelt key is an error rather than ignored.
void CheckKeys(const JsonReader& reader, const json& value, const std::string& path,
               std::initializer_list<const char*> allowed) {
  if (!value.is_object()) reader.Fail(path, "expected an object");
  const std::set<std::string> known(allowed.begin(), allowed.end());
  for (const auto& item : value.items()) {
    if (!known.count(item.key())) {
      std::string list;
      for (const char* key : allowed) list += (list.empty() ? "" : ", ") + std::string(key);
      reader.Fail(path, "unknown field '" + item.key() + "' (expected " + list + ")");
    }
  }
}

PinholeCamera ReadCamera(const JsonReader& reader, const json& value, const std::string& path) {
  PinholeCamera camera;
  const auto integer = [&](const char* key) {
    const int64_t v = reader.Integer(reader.Field(value, path, key), path + "." + key);
    if (v < 1 || v > 16384) reader.Fail(path + "." + key, "must be in [1, 16384]");
    return static_cast<int>(v);
  };
  const auto number = [&](const char* key) { return reader.Number(reader.Field(value, path, key), path + "." + key); };
  camera.width = integer("width");
  camera.height = integer("height");
  camera.fx = number("fx");
  camera.fy = number("fy");
  camera.cx = number("cx");
  camera.cy = number("cy");
  if (camera.fx <= 0.0) reader.Fail(path + ".fx", "must be > 0");
  if (camera.fy <= 0.0) reader.Fail(path + ".fy", "must be > 0");
  return camera;
}

// [tx, ty, tz, qw, qx, qy, qz], the episode format's pose.
Rigid3d ReadPose(const JsonReader& reader, const json& value, const std::string& path) {
  const json& array = reader.Array(value, path, 7);
  double v[7];
  for (int k = 0; k < 7; ++k) v[k] = reader.Number(array[k], path + "[" + std::to_string(k) + "]");
  const Eigen::Quaterniond rotation(v[3], v[4], v[5], v[6]);
  if (rotation.norm() < 1e-6) reader.Fail(path, "the rotation quaternion is zero");
  return Rigid3d(rotation, Eigen::Vector3d(v[0], v[1], v[2]));
}

void CheckFrameFilesExist(const JsonReader& reader, const FrameFiles& files, const std::string& path) {
  if (!IsFile(files.depth_png)) reader.Fail(path + ".depth", "no such file '" + files.depth_png + "'");
  if (!IsFile(files.color_png)) reader.Fail(path + ".color", "no such file '" + files.color_png + "'");
}

// A tour of an smnet-sim episode (docs/episode_format.md): its frames when they exist, else its cloud.
TourSource ReadEpisodeTour(const fs::path& dir, const std::string& tour) {
  const std::string json_path = (dir / "episode.json").string();
  const JsonReader reader(json_path);
  const json doc = reader.Parse(ReadFileToString(json_path));
  reader.CheckSchema(doc, "smnet.episode", 1);
  const fs::path frames_dir = dir / ("frames_" + tour);
  TourSource source;
  if (reader.Bool(reader.Field(doc, "$", "frames"), "$.frames") && IsDirectory(frames_dir)) {
    source.kind = TourSource::Kind::kEpisodeFrames;
    source.camera = ReadCamera(reader, reader.Field(doc, "$", "camera"), "$.camera");
    const std::string tour_path = "$.tours." + tour;
    const json& tour_value = reader.Field(reader.Field(doc, "$", "tours"), "$.tours", tour.c_str());
    const std::string poses_path = tour_path + ".world_from_camera";
    const json& poses = reader.Array(reader.Field(tour_value, tour_path, "world_from_camera"), poses_path);
    for (size_t i = 0; i < poses.size(); ++i) {
      char name[32];
      FrameFiles files;
      std::snprintf(name, sizeof(name), "%06zu_depth.png", i);
      files.depth_png = (frames_dir / name).string();
      std::snprintf(name, sizeof(name), "%06zu_color.png", i);
      files.color_png = (frames_dir / name).string();
      files.world_from_camera = ReadPose(reader, poses[i], poses_path + "[" + std::to_string(i) + "]");
      if (!IsFile(files.depth_png)) throw InputError(files.depth_png + ": no such file (frame " + std::to_string(i) + ")");
      if (!IsFile(files.color_png)) throw InputError(files.color_png + ": no such file (frame " + std::to_string(i) + ")");
      source.frames.push_back(std::move(files));
    }
    if (source.frames.empty()) reader.Fail(poses_path, "the tour has no frames");
    source.description = "episode " + dir.string() + " tour " + tour + ": " + std::to_string(source.frames.size()) +
                         " RGB-D frames";
    return source;
  }
  source.kind = TourSource::Kind::kEpisodeCloud;
  source.cloud_path = (dir / (tour + ".drc")).string();
  if (!IsFile(source.cloud_path)) throw InputError(source.cloud_path + ": no such file (the episode's tour " + tour + ")");
  source.description = "episode " + dir.string() + " tour " + tour + ": " + source.cloud_path;
  return source;
}

}  // namespace

TourSource ReadFramesJson(const std::string& path) {
  const JsonReader reader(path);
  const json doc = reader.Parse(ReadFileToString(path));
  CheckKeys(reader, doc, "$", {"camera", "frames"});
  TourSource source;
  source.kind = TourSource::Kind::kFrames;
  const json& camera = reader.Field(doc, "$", "camera");
  CheckKeys(reader, camera, "$.camera", {"width", "height", "fx", "fy", "cx", "cy"});
  source.camera = ReadCamera(reader, camera, "$.camera");
  const fs::path base = fs::path(path).parent_path();
  const json& frames = reader.Array(reader.Field(doc, "$", "frames"), "$.frames");
  if (frames.empty()) reader.Fail("$.frames", "no frames");
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string p = "$.frames[" + std::to_string(i) + "]";
    CheckKeys(reader, frames[i], p, {"depth", "color", "world_from_camera"});
    FrameFiles files;
    files.depth_png = (base / reader.String(reader.Field(frames[i], p, "depth"), p + ".depth")).string();
    files.color_png = (base / reader.String(reader.Field(frames[i], p, "color"), p + ".color")).string();
    files.world_from_camera = ReadPose(reader, reader.Field(frames[i], p, "world_from_camera"), p + ".world_from_camera");
    CheckFrameFilesExist(reader, files, p);
    source.frames.push_back(std::move(files));
  }
  source.description = path + ": " + std::to_string(source.frames.size()) + " RGB-D frames";
  return source;
}

TourSource ResolveTourSource(const std::string& source) {
  if (source.empty()) throw InputError("SOURCE is empty: give a .ply or .drc file, an episode tour or a frames folder");
  fs::path path(source);
  if (!path.has_filename()) path = path.parent_path();  // "dir/" names dir
  const std::string extension = path.extension().string();
  if (extension == ".ply" || extension == ".drc") {
    if (!IsFile(path)) throw InputError(source + ": no such file");
    TourSource tour;
    tour.kind = extension == ".ply" ? TourSource::Kind::kPly : TourSource::Kind::kDrc;
    tour.cloud_path = path.string();
    tour.description = path.string();
    return tour;
  }
  if (path.filename() == "frames.json") {
    if (!IsFile(path)) throw InputError(source + ": no such file");
    return ReadFramesJson(path.string());
  }
  const std::string name = path.filename().string();
  if ((name == "a" || name == "b") && IsFile(path.parent_path() / "episode.json")) {
    return ReadEpisodeTour(path.parent_path(), name);
  }
  if (IsDirectory(path)) {
    if (IsFile(path / "frames.json")) return ReadFramesJson((path / "frames.json").string());
    if (IsFile(path / "episode.json")) {
      throw InputError("SOURCE '" + source + "' is an episode: name one of its tours, " + (path / "a").string() +
                       " or " + (path / "b").string());
    }
    throw InputError("SOURCE '" + source + "': a folder without frames.json (docs/formats.md describes it)");
  }
  std::error_code error;
  if (!fs::exists(path, error)) {
    throw InputError("SOURCE '" + source + "': no such file or folder (expected a .ply or .drc file, EPISODE_DIR/a, "
                     "EPISODE_DIR/b or a folder with frames.json)");
  }
  throw InputError("SOURCE '" + source + "': not a .ply or .drc file, an episode tour (EPISODE_DIR/a or EPISODE_DIR/b) "
                   "or a folder with frames.json");
}

PointCloud ReadSourceCloud(const TourSource& source) {
  SMNET_CHECK_MSG(!source.HasFrames(), "ReadSourceCloud of a source with frames");
  if (source.kind == TourSource::Kind::kPly) return ReadPly(source.cloud_path);
  return ReadDrc(source.cloud_path, DecodeLimits());
}

RgbdFrame ReadFrame(const FrameFiles& files, const PinholeCamera& camera) {
  Gray16Image depth = ReadGray16Png(files.depth_png);
  const RgbImage color = ReadRgbPng(files.color_png);
  const auto check_size = [&](const std::string& path, int width, int height) {
    if (width != camera.width || height != camera.height) {
      throw InputError(path + ": " + std::to_string(width) + "x" + std::to_string(height) + " pixels, the camera has " +
                       std::to_string(camera.width) + "x" + std::to_string(camera.height));
    }
  };
  check_size(files.depth_png, depth.width, depth.height);
  check_size(files.color_png, color.width, color.height);
  RgbdFrame frame;
  frame.width = depth.width;
  frame.height = depth.height;
  frame.depth_mm = std::move(depth.values);
  frame.color.resize(frame.depth_mm.size());
  for (size_t i = 0; i < frame.color.size(); ++i) {
    frame.color[i] = Rgb(color.rgb[3 * i], color.rgb[3 * i + 1], color.rgb[3 * i + 2]);
  }
  return frame;
}

PointCloud LoadSourcePoints(const TourSource& source, const VoxelGridOptions& voxel_grid,
                            double max_height_above_camera) {
  if (!source.HasFrames()) return ReadSourceCloud(source);
  FirstPointVoxelFilter filter(voxel_grid);
  PointCloud points;
  for (const FrameFiles& files : source.frames) {
    points.Append(filter.Filter(
        UnprojectFrame(ReadFrame(files, source.camera), source.camera, files.world_from_camera, max_height_above_camera)));
  }
  return points;
}

}  // namespace smnet::client
