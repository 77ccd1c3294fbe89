#include "client/tour_source.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <set>
#include <string_view>

#include <nlohmann/json.hpp>

#include "client/jpeg_io.h"
#include "client/png_io.h"
#include "client/voxel_filter.h"
#include "common/draco_codec.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/json_reader.h"
#include "common/pcd_io.h"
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

void CheckFrameFilesExist(const JsonReader& reader, const FrameFiles& files, const std::string& path) {
  if (!IsFile(files.depth_png)) reader.Fail(path + ".depth", "no such file '" + files.depth_png + "'");
  if (!IsFile(files.color_image)) reader.Fail(path + ".color", "no such file '" + files.color_image + "'");
}

// A tour of an smnet-sim episode (docs/episode_format.md): its frames when they exist, else its cloud.
TourSource ReadEpisodeTour(const fs::path& dir, const std::string& tour) {
  const std::string json_path = (dir / "episode.json").string();
  const JsonReader reader(json_path);
  const json doc = reader.Parse(ReadFileToString(json_path));
  reader.CheckSchema(doc, "smnet.episode", 1);
  const fs::path frames_dir = dir / ("frames_" + tour);
  TourSource source;
  source.camera = reader.Camera(reader.Field(doc, "$", "camera"), "$.camera");
  // The poses the device estimated and built its cloud with; episodes written before them have only the
  // true ones.
  const std::string tour_path = "$.tours." + tour;
  const json& tour_value = reader.Field(reader.Field(doc, "$", "tours"), "$.tours", tour.c_str());
  const char* poses_key =
      tour_value.contains("device_world_from_camera") ? "device_world_from_camera" : "world_from_camera";
  const std::string poses_path = tour_path + "." + poses_key;
  const json& poses = reader.Array(reader.Field(tour_value, tour_path, poses_key), poses_path);
  if (reader.Bool(reader.Field(doc, "$", "frames"), "$.frames") && IsDirectory(frames_dir)) {
    source.kind = TourSource::Kind::kEpisodeFrames;
    for (size_t i = 0; i < poses.size(); ++i) {
      char name[32];
      FrameFiles files;
      std::snprintf(name, sizeof(name), "%06zu_depth.png", i);
      files.depth_png = (frames_dir / name).string();
      std::snprintf(name, sizeof(name), "%06zu_color.png", i);
      files.color_image = (frames_dir / name).string();
      files.world_from_camera = reader.Pose(poses[i], poses_path + "[" + std::to_string(i) + "]");
      if (!IsFile(files.depth_png)) throw InputError(files.depth_png + ": no such file (frame " + std::to_string(i) + ")");
      if (!IsFile(files.color_image)) throw InputError(files.color_image + ": no such file (frame " + std::to_string(i) + ")");
      source.frames.push_back(std::move(files));
    }
    if (source.frames.empty()) reader.Fail(poses_path, "the tour has no frames");
    source.description = "episode " + dir.string() + " tour " + tour + ": " + std::to_string(source.frames.size()) +
                         " RGB-D frames";
    return source;
  }
  source.kind = TourSource::Kind::kEpisodeCloud;
  for (size_t i = 0; i < poses.size(); ++i) {
    source.cloud_world_from_camera.push_back(reader.Pose(poses[i], poses_path + "[" + std::to_string(i) + "]"));
  }
  source.cloud_path = (dir / (tour + ".drc")).string();
  if (!IsFile(source.cloud_path)) throw InputError(source.cloud_path + ": no such file (the episode's tour " + tour + ")");
  source.description = "episode " + dir.string() + " tour " + tour + ": " + source.cloud_path;
  return source;
}

// The non-empty, non-comment lines of a text file, each split at white space, with its line number.
struct TextLine {
  int number = 0;
  std::vector<std::string> tokens;
};

std::vector<TextLine> ReadTextLines(const fs::path& path) {
  std::ifstream file(path);
  if (!file) throw InputError(path.string() + ": cannot be read");
  std::vector<TextLine> lines;
  std::string line;
  int number = 0;
  while (std::getline(file, line)) {
    ++number;
    TextLine text{number, {}};
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      const size_t start = i;
      while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      if (i > start) text.tokens.push_back(line.substr(start, i - start));
    }
    if (text.tokens.empty() || text.tokens[0][0] == '#') continue;
    lines.push_back(std::move(text));
  }
  return lines;
}

double ParseDouble(const std::string& token, const std::string& where) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (error != std::errc() || end != token.data() + token.size()) {
    throw InputError(where + ": '" + token + "' is not a number");
  }
  return value;
}

std::string Where(const fs::path& path, int line) { return path.string() + ":" + std::to_string(line); }

// A 4 x 4 matrix as ScanNet writes its poses and intrinsics: four rows of four numbers.
Eigen::Matrix4d ReadMatrix4(const fs::path& path) {
  const std::vector<TextLine> lines = ReadTextLines(path);
  if (lines.size() != 4) throw InputError(path.string() + ": " + std::to_string(lines.size()) + " rows, a 4 x 4 matrix has 4");
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    const TextLine& line = lines[static_cast<size_t>(r)];
    if (line.tokens.size() != 4) throw InputError(Where(path, line.number) + ": " + std::to_string(line.tokens.size()) + " numbers, a row has 4");
    for (int c = 0; c < 4; ++c) m(r, c) = ParseDouble(line.tokens[static_cast<size_t>(c)], Where(path, line.number));
  }
  return m;
}

// A ScanNet pose, world_from_camera; std::nullopt when it holds a non-finite value, ScanNet's mark of a frame
// whose tracking was lost.
std::optional<Rigid3d> ReadMatrixPose(const fs::path& path) {
  const Eigen::Matrix4d m = ReadMatrix4(path);
  if (!m.allFinite()) return std::nullopt;
  const Eigen::Matrix3d rotation = m.topLeftCorner<3, 3>();
  if ((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3 || rotation.determinant() < 0.0) {
    throw InputError(path.string() + ": the upper-left 3 x 3 block is not a rotation");
  }
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-6) {
    throw InputError(path.string() + ": the last row is not 0 0 0 1");
  }
  return Rigid3d(Eigen::Quaterniond(rotation).normalized(), m.topRightCorner<3, 1>());
}

// A ScanNet intrinsics file, whose upper-left 3 x 3 is the camera matrix, for images of width x height pixels.
PinholeCamera ReadMatrixCamera(const fs::path& path, int width, int height) {
  const Eigen::Matrix3d k = ReadMatrix4(path).topLeftCorner<3, 3>();
  if (k(0, 1) != 0.0 || k(1, 0) != 0.0 || k(2, 0) != 0.0 || k(2, 1) != 0.0 || k(2, 2) != 1.0) {
    throw InputError(path.string() + ": not a pinhole camera matrix (fx 0 cx / 0 fy cy / 0 0 1)");
  }
  const PinholeCamera camera{width, height, k(0, 0), k(1, 1), k(0, 2), k(1, 2)};
  try {
    camera.Check();
  } catch (const OptionsError& e) {
    throw InputError(path.string() + ": " + e.what());
  }
  return camera;
}

// A TUM RGB-D sequence (vision.in.tum.de/data/datasets/rgbd-dataset/file_formats).
TourSource ReadTumSequence(const fs::path& dir) {
  TourSource source;
  source.kind = TourSource::Kind::kTum;
  source.depth_units_per_m = 5000.0;
  // The colour camera of each Freiburg Kinect (TUM's calibration page; distortion is not modelled), or
  // the ROS defaults TUM gives for other sensors. The depth images are registered to the colour camera.
  const std::string name = dir.filename().string();
  std::string sensor = "ROS default";
  source.camera = PinholeCamera{640, 480, 525.0, 525.0, 319.5, 239.5};
  if (name.find("freiburg1") != std::string::npos) {
    source.camera = PinholeCamera{640, 480, 517.3, 516.5, 318.6, 255.3};
    sensor = "freiburg1";
  } else if (name.find("freiburg2") != std::string::npos) {
    source.camera = PinholeCamera{640, 480, 520.9, 521.0, 325.1, 249.7};
    sensor = "freiburg2";
  } else if (name.find("freiburg3") != std::string::npos) {
    source.camera = PinholeCamera{640, 480, 535.4, 539.2, 320.1, 247.6};
    sensor = "freiburg3";
  }
  struct Stamped {
    double t = 0.0;
    std::string file;
    Rigid3d pose;
  };
  const auto read_list = [&](const char* list) {
    const fs::path path = dir / list;
    std::vector<Stamped> items;
    for (const TextLine& line : ReadTextLines(path)) {
      if (line.tokens.size() != 2) throw InputError(Where(path, line.number) + ": expected 'timestamp filename'");
      Stamped item{ParseDouble(line.tokens[0], Where(path, line.number)), (dir / line.tokens[1]).string(), {}};
      if (!IsFile(item.file)) throw InputError(Where(path, line.number) + ": no such file '" + item.file + "'");
      items.push_back(std::move(item));
    }
    return items;
  };
  const std::vector<Stamped> depths = read_list("depth.txt");
  std::vector<Stamped> colors = read_list("rgb.txt");
  std::vector<Stamped> poses;
  const fs::path truth = dir / "groundtruth.txt";
  for (const TextLine& line : ReadTextLines(truth)) {
    if (line.tokens.size() != 8) throw InputError(Where(truth, line.number) + ": expected 'timestamp tx ty tz qx qy qz qw'");
    double v[8];
    for (int k = 0; k < 8; ++k) v[k] = ParseDouble(line.tokens[static_cast<size_t>(k)], Where(truth, line.number));
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (!(q.norm() > 1e-6) || !std::isfinite(q.norm())) throw InputError(Where(truth, line.number) + ": the quaternion is zero or not finite");
    poses.push_back(Stamped{v[0], {}, Rigid3d(q.normalized(), Eigen::Vector3d(v[1], v[2], v[3]))});
  }
  const auto by_time = [](const Stamped& a, const Stamped& b) { return a.t < b.t; };
  std::sort(colors.begin(), colors.end(), by_time);
  std::sort(poses.begin(), poses.end(), by_time);
  // The item of `sorted` nearest to t, if within 0.02 s.
  const auto nearest = [&](const std::vector<Stamped>& sorted, double t) -> const Stamped* {
    const auto after = std::lower_bound(sorted.begin(), sorted.end(), Stamped{t, {}, {}}, by_time);
    const Stamped* best = nullptr;
    if (after != sorted.end()) best = &*after;
    if (after != sorted.begin() && (best == nullptr || t - std::prev(after)->t < best->t - t)) best = &*std::prev(after);
    return best != nullptr && std::abs(best->t - t) <= 0.02 ? best : nullptr;
  };
  size_t unmatched = 0;
  for (const Stamped& depth : depths) {
    const Stamped* color = nearest(colors, depth.t);
    const Stamped* pose = nearest(poses, depth.t);
    if (color == nullptr || pose == nullptr) {
      ++unmatched;
      continue;
    }
    source.frames.push_back(FrameFiles{depth.file, color->file, pose->pose});
  }
  if (source.frames.empty()) {
    throw InputError(dir.string() + ": none of the " + std::to_string(depths.size()) +
                     " depth images has a colour image and a ground-truth pose within 0.02 s");
  }
  source.description = "TUM RGB-D sequence " + dir.string() + ": " + std::to_string(source.frames.size()) +
                       " RGB-D frames (" + std::to_string(unmatched) + " depth images without a colour image or pose within 0.02 s), " +
                       sensor + " camera";
  return source;
}

// A ScanNet-style export, as ScanNet's SensReader writes it.
TourSource ReadScanNetFolder(const fs::path& dir) {
  TourSource source;
  source.kind = TourSource::Kind::kScanNet;
  std::vector<std::pair<long, std::string>> numbered;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir / "color")) {
    const std::string stem = entry.path().stem().string();
    long index = -1;
    const auto [end, error] = std::from_chars(stem.data(), stem.data() + stem.size(), index);
    if (error != std::errc() || end != stem.data() + stem.size() || index < 0) continue;  // not a frame
    numbered.emplace_back(index, entry.path().string());
  }
  std::sort(numbered.begin(), numbered.end());
  if (numbered.empty()) throw InputError((dir / "color").string() + ": no colour frames (N.jpg)");
  size_t lost = 0;
  for (const auto& [index, color] : numbered) {
    const std::string n = std::to_string(index);
    const fs::path depth = dir / "depth" / (n + ".png");
    const fs::path pose = dir / "pose" / (n + ".txt");
    if (!IsFile(depth)) throw InputError(depth.string() + ": no such file (the depth of colour frame " + color + ")");
    if (!IsFile(pose)) throw InputError(pose.string() + ": no such file (the pose of colour frame " + color + ")");
    const std::optional<Rigid3d> world_from_camera = ReadMatrixPose(pose);
    if (!world_from_camera) {
      ++lost;
      continue;
    }
    source.frames.push_back(FrameFiles{depth.string(), color, *world_from_camera});
  }
  if (source.frames.empty()) throw InputError(dir.string() + ": every one of its " + std::to_string(lost) + " frames has a non-finite pose");
  // The cameras' sizes are those of the first frame's images.
  const Gray16Image first_depth = ReadGray16Png(source.frames[0].depth_png);
  const RgbImage first_color = ReadRgbImage(source.frames[0].color_image);
  source.camera = ReadMatrixCamera(dir / "intrinsic" / "intrinsic_depth.txt", first_depth.width, first_depth.height);
  source.color_camera = ReadMatrixCamera(dir / "intrinsic" / "intrinsic_color.txt", first_color.width, first_color.height);
  source.has_color_camera = true;
  source.description = "ScanNet folder " + dir.string() + ": " + std::to_string(source.frames.size()) + " RGB-D frames (" +
                       std::to_string(lost) + " with a non-finite pose skipped)";
  return source;
}

bool IsTumSequence(const fs::path& dir) {
  return IsFile(dir / "rgb.txt") && IsFile(dir / "depth.txt") && IsFile(dir / "groundtruth.txt");
}

bool IsScanNetFolder(const fs::path& dir) {
  return IsDirectory(dir / "color") && IsDirectory(dir / "depth") && IsDirectory(dir / "pose") && IsDirectory(dir / "intrinsic");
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
  source.camera = reader.Camera(camera, "$.camera");
  const fs::path base = fs::path(path).parent_path();
  const json& frames = reader.Array(reader.Field(doc, "$", "frames"), "$.frames");
  if (frames.empty()) reader.Fail("$.frames", "no frames");
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string p = "$.frames[" + std::to_string(i) + "]";
    CheckKeys(reader, frames[i], p, {"depth", "color", "world_from_camera"});
    FrameFiles files;
    files.depth_png = (base / reader.String(reader.Field(frames[i], p, "depth"), p + ".depth")).string();
    files.color_image = (base / reader.String(reader.Field(frames[i], p, "color"), p + ".color")).string();
    files.world_from_camera = reader.Pose(reader.Field(frames[i], p, "world_from_camera"), p + ".world_from_camera");
    CheckFrameFilesExist(reader, files, p);
    source.frames.push_back(std::move(files));
  }
  source.description = path + ": " + std::to_string(source.frames.size()) + " RGB-D frames";
  return source;
}

TourViews TourSource::Views() const {
  TourViews views;
  if (!HasFrames() && cloud_world_from_camera.empty()) return views;
  views.camera = camera;
  if (HasFrames()) {
    for (const FrameFiles& files : frames) views.world_from_camera.push_back(files.world_from_camera);
  } else {
    views.world_from_camera = cloud_world_from_camera;
  }
  return views;
}

TourSource ResolveTourSource(const std::string& source) {
  if (source.empty()) throw InputError("SOURCE is empty: give a .ply, .pcd or .drc file, an episode tour or a frames folder");
  fs::path path(source);
  if (!path.has_filename()) path = path.parent_path();  // "dir/" names dir
  const std::string extension = path.extension().string();
  if (extension == ".ply" || extension == ".pcd" || extension == ".drc") {
    if (!IsFile(path)) throw InputError(source + ": no such file");
    TourSource tour;
    tour.kind = extension == ".ply" ? TourSource::Kind::kPly : extension == ".pcd" ? TourSource::Kind::kPcd : TourSource::Kind::kDrc;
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
    if (IsTumSequence(path)) return ReadTumSequence(path);
    if (IsScanNetFolder(path)) return ReadScanNetFolder(path);
    if (IsFile(path / "episode.json")) {
      throw InputError("SOURCE '" + source + "' is an episode: name one of its tours, " + (path / "a").string() +
                       " or " + (path / "b").string());
    }
    throw InputError("SOURCE '" + source + "': a folder without frames.json (docs/formats.md describes it), TUM RGB-D's "
                     "rgb.txt, depth.txt and groundtruth.txt, or ScanNet's color/, depth/, pose/ and intrinsic/");
  }
  std::error_code error;
  if (!fs::exists(path, error)) {
    throw InputError("SOURCE '" + source + "': no such file or folder (expected a .ply, .pcd or .drc file, EPISODE_DIR/a, "
                     "EPISODE_DIR/b, or a folder of frames.json, TUM RGB-D or ScanNet frames)");
  }
  throw InputError("SOURCE '" + source + "': not a .ply, .pcd or .drc file, an episode tour (EPISODE_DIR/a or "
                   "EPISODE_DIR/b) or a folder of frames.json, TUM RGB-D or ScanNet frames");
}

PointCloud ReadSourceCloud(const TourSource& source) {
  SMNET_CHECK_MSG(!source.HasFrames(), "ReadSourceCloud of a source with frames");
  if (source.kind == TourSource::Kind::kPly) return ReadPly(source.cloud_path);
  if (source.kind == TourSource::Kind::kPcd) return ReadPcd(source.cloud_path);
  return ReadDrc(source.cloud_path, DecodeLimits());
}

RgbdFrame ReadFrame(const TourSource& source, const FrameFiles& files) {
  const PinholeCamera& camera = source.camera;
  Gray16Image depth = ReadGray16Png(files.depth_png);
  const RgbImage color = ReadRgbImage(files.color_image);
  const auto check_size = [&](const std::string& path, int width, int height, const PinholeCamera& expected) {
    if (width != expected.width || height != expected.height) {
      throw InputError(path + ": " + std::to_string(width) + "x" + std::to_string(height) + " pixels, the camera has " +
                       std::to_string(expected.width) + "x" + std::to_string(expected.height));
    }
  };
  check_size(files.depth_png, depth.width, depth.height, camera);
  check_size(files.color_image, color.width, color.height, source.has_color_camera ? source.color_camera : camera);
  RgbdFrame frame;
  frame.width = depth.width;
  frame.height = depth.height;
  frame.depth_mm = std::move(depth.values);
  if (source.depth_units_per_m != 1000.0) {
    const double to_mm = 1000.0 / source.depth_units_per_m;
    for (uint16_t& d : frame.depth_mm) d = static_cast<uint16_t>(std::min(65535.0, std::round(d * to_mm)));
  }
  frame.color.resize(frame.depth_mm.size());
  if (!source.has_color_camera) {
    for (size_t i = 0; i < frame.color.size(); ++i) frame.color[i] = color.At(static_cast<int>(i % frame.width), static_cast<int>(i / frame.width));
    return frame;
  }
  // Each depth pixel's ray through the colour camera; a pixel whose ray leaves the colour image has no colour
  // and so no depth.
  const PinholeCamera& c = source.color_camera;
  for (int v = 0; v < frame.height; ++v) {
    for (int u = 0; u < frame.width; ++u) {
      const size_t i = static_cast<size_t>(v) * frame.width + u;
      const int uc = static_cast<int>(std::lround(c.cx + c.fx * (u - camera.cx) / camera.fx));
      const int vc = static_cast<int>(std::lround(c.cy + c.fy * (v - camera.cy) / camera.fy));
      if (color.Contains(uc, vc)) {
        frame.color[i] = color.At(uc, vc);
      } else {
        frame.depth_mm[i] = 0;
      }
    }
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
        UnprojectFrame(ReadFrame(source, files), source.camera, files.world_from_camera, max_height_above_camera)));
  }
  return points;
}

}  // namespace smnet::client
