#include "server/service/tour_store.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include <spdlog/spdlog.h>

#include "common/error.h"
#include "common/file_io.h"
#include "common/json_io.h"
#include "common/json_reader.h"
#include "proto/message_json.h"

namespace smnet::service {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kCommitSchema = "smnet.tour_commit";
constexpr int kCommitVersion = 1;

std::string ChunkName(uint32_t index) {
  char name[32];
  std::snprintf(name, sizeof(name), "%08u.chunk", index);
  return name;
}

// The index of a chunk file name written by ChunkName, or -1 for any other name.
int64_t ChunkIndex(const std::string& name) {
  if (name.size() != 14 || name.compare(8, 6, ".chunk") != 0) return -1;
  int64_t index = 0;
  for (size_t i = 0; i < 8; ++i) {
    if (name[i] < '0' || name[i] > '9') return -1;
    index = index * 10 + (name[i] - '0');
  }
  return index <= UINT32_MAX ? index : -1;
}

void MakeDirectories(const fs::path& path) {
  std::error_code error;
  fs::create_directories(path, error);
  if (error) throw InputError(path.string() + ": cannot create the directory: " + error.message());
}

StoredCommit CommitFromJson(const std::string& text, const std::string& source) {
  const JsonReader reader(source);
  const json doc = reader.Parse(text);
  reader.CheckSchema(doc, kCommitSchema, kCommitVersion);
  StoredCommit stored;
  stored.commit.environment = reader.String(reader.Field(doc, "$", "environment"), "$.environment");
  stored.commit.tour = reader.String(reader.Field(doc, "$", "tour"), "$.tour");
  stored.commit.chunk_count = static_cast<uint32_t>(reader.Unsigned(reader.Field(doc, "$", "chunk_count"), "$.chunk_count"));
  stored.commit.point_count = reader.Unsigned(reader.Field(doc, "$", "point_count"), "$.point_count");
  stored.commit.checksum = static_cast<uint32_t>(reader.Unsigned(reader.Field(doc, "$", "checksum"), "$.checksum"));
  // Commits stored before uploads had ids read as upload 0.
  if (doc.contains("upload")) stored.commit.upload = reader.Unsigned(doc["upload"], "$.upload");
  // Commits stored before tours had views read as a plain cloud's.
  if (doc.contains("views")) {
    const json& views = doc["views"];
    const json& camera = reader.Field(views, "$.views", "camera");
    PinholeCamera& c = stored.commit.views.camera;
    if (camera.is_array()) {
      // The first servers with views (2026-12-24) stored the camera as [width, height, fx, fy, cx, cy].
      reader.Array(camera, "$.views.camera", 6);
      c.width = static_cast<int>(reader.Integer(camera[0], "$.views.camera[0]"));
      c.height = static_cast<int>(reader.Integer(camera[1], "$.views.camera[1]"));
      c.fx = reader.Number(camera[2], "$.views.camera[2]");
      c.fy = reader.Number(camera[3], "$.views.camera[3]");
      c.cx = reader.Number(camera[4], "$.views.camera[4]");
      c.cy = reader.Number(camera[5], "$.views.camera[5]");
    } else {
      c = reader.Camera(camera, "$.views.camera");
    }
    const json& poses = reader.Array(reader.Field(views, "$.views", "world_from_camera"), "$.views.world_from_camera");
    for (size_t i = 0; i < poses.size(); ++i) {
      stored.commit.views.world_from_camera.push_back(
          reader.Pose(poses[i], "$.views.world_from_camera[" + std::to_string(i) + "]"));
    }
    try {
      stored.commit.views.Check();
    } catch (const InputError& e) {
      reader.Fail("$.views", e.what());
    }
  }
  stored.order = reader.Integer(reader.Field(doc, "$", "order"), "$.order");
  stored.committed_ns = reader.Unsigned(reader.Field(doc, "$", "committed_ns"), "$.committed_ns");
  return stored;
}

}  // namespace

TourStore::TourStore(std::string data_dir) : data_dir_(std::move(data_dir)) {
  MakeDirectories(fs::path(data_dir_) / "envs");
}

std::string TourStore::TourDir(const EnvId& env, const TourId& tour) const {
  return (fs::path(data_dir_) / "envs" / env.str() / "tours" / tour.str()).string();
}

void TourStore::WriteUpload(const EnvId& env, const TourId& tour, uint64_t upload) {
  MakeDirectories(TourDir(env, tour));
  WriteFileAtomically((fs::path(TourDir(env, tour)) / "upload.json").string(), json{{"upload", upload}}.dump());
}

void TourStore::WriteChunk(const EnvId& env, const TourId& tour, uint32_t index, const std::vector<uint8_t>& payload) {
  const fs::path dir = fs::path(TourDir(env, tour)) / "chunks";
  MakeDirectories(dir);
  WriteFileAtomically((dir / ChunkName(index)).string(), payload.data(), payload.size());
}

std::vector<uint8_t> TourStore::ReadChunk(const EnvId& env, const TourId& tour, uint32_t index) const {
  const std::string bytes = ReadFileToString((fs::path(TourDir(env, tour)) / "chunks" / ChunkName(index)).string());
  return std::vector<uint8_t>(bytes.begin(), bytes.end());
}

void TourStore::WriteCommit(const EnvId& env, const TourId& tour, const StoredCommit& stored) {
  json doc{{"schema", kCommitSchema},
           {"version", kCommitVersion},
           {"environment", stored.commit.environment},
           {"tour", stored.commit.tour},
           {"chunk_count", stored.commit.chunk_count},
           {"point_count", stored.commit.point_count},
           {"checksum", stored.commit.checksum},
           {"upload", stored.commit.upload},
           {"order", stored.order},
           {"committed_ns", stored.committed_ns}};
  const TourViews& views = stored.commit.views;
  if (!views.empty()) {
    json poses = json::array();
    for (const Rigid3d& pose : views.world_from_camera) poses.push_back(PoseToJsonValue(pose));
    doc["views"] = {{"camera", CameraToJsonValue(views.camera)}, {"world_from_camera", poses}};
  }
  MakeDirectories(TourDir(env, tour));
  WriteFileAtomically((fs::path(TourDir(env, tour)) / "commit.json").string(), doc.dump(1));
}

void TourStore::WriteDetections(const EnvId& env, const TourId& tour, const ObjectMap& map) {
  WriteObjectMap((fs::path(TourDir(env, tour)) / "detections.json").string(), map);
}

ObjectMap TourStore::ReadDetections(const EnvId& env, const TourId& tour) const {
  return ReadObjectMap((fs::path(TourDir(env, tour)) / "detections.json").string());
}

void TourStore::WriteResult(const EnvId& env, const TourId& tour, const ObjectMap& map,
                            const proto::ChangeReport& report) {
  const fs::path dir = TourDir(env, tour);
  WriteObjectMap((dir / "map.json").string(), map);
  WriteFileAtomically((dir / "report.json").string(), proto::ChangeReportToJson(report));
}

ObjectMap TourStore::ReadMap(const EnvId& env, const TourId& tour) const {
  return ReadObjectMap((fs::path(TourDir(env, tour)) / "map.json").string());
}

proto::ChangeReport TourStore::ReadReport(const EnvId& env, const TourId& tour) const {
  const std::string path = (fs::path(TourDir(env, tour)) / "report.json").string();
  return proto::ChangeReportFromJson(ReadFileToString(path), path);
}

void TourStore::MarkFailed(const EnvId& env, const TourId& tour, const std::string& reason) {
  const fs::path dir = TourDir(env, tour);
  MakeDirectories(dir);
  WriteFileAtomically((dir / "failed.json").string(), json{{"reason", reason}}.dump(1));
  std::error_code error;
  fs::remove_all(dir / "chunks", error);
  fs::remove(dir / "detections.json", error);
}

void TourStore::RemoveTour(const EnvId& env, const TourId& tour) {
  std::error_code error;
  fs::remove_all(TourDir(env, tour), error);
  if (error) throw InputError(TourDir(env, tour) + ": cannot remove: " + error.message());
}

void TourStore::SupersedeTour(const EnvId& env, const TourId& tour, int64_t order) {
  const fs::path superseded = fs::path(data_dir_) / "envs" / env.str() / "superseded";
  MakeDirectories(superseded);
  RenameDurably(TourDir(env, tour), (superseded / (std::to_string(order) + "-" + tour.str())).string());
}

uint64_t TourStore::SupersededMaxUid(const EnvId& env) const {
  const fs::path superseded = fs::path(data_dir_) / "envs" / env.str() / "superseded";
  uint64_t max_uid = 0;
  std::error_code error;
  if (!fs::is_directory(superseded, error)) return 0;
  for (const fs::directory_entry& entry : fs::directory_iterator(superseded, error)) {
    const fs::path path = entry.path() / "report.json";
    try {
      for (const proto::ObjectChange& change : proto::ChangeReportFromJson(ReadFileToString(path.string()), path.string()).objects) {
        max_uid = std::max(max_uid, change.uid);
      }
    } catch (const Error& e) {
      spdlog::warn("{}", e.what());
    }
  }
  return max_uid;
}

void TourStore::RemoveEnvironment(const EnvId& env) {
  const fs::path dir = fs::path(data_dir_) / "envs" / env.str();
  std::error_code error;
  fs::remove_all(dir, error);
  if (error) throw InputError(dir.string() + ": cannot remove: " + error.message());
}

int64_t TourStore::EnvironmentBytes(const EnvId& env) const {
  const fs::path dir = fs::path(data_dir_) / "envs" / env.str();
  int64_t bytes = 0;
  std::error_code error;
  for (fs::recursive_directory_iterator it(dir, error), end; !error && it != end; it.increment(error)) {
    std::error_code ignored;
    if (it->is_regular_file(ignored)) {
      const uintmax_t size = it->file_size(ignored);
      if (!ignored) bytes += static_cast<int64_t>(size);
    }
  }
  return bytes;
}

void TourStore::DeleteInterruptedWrites() {
  std::error_code error;
  for (fs::recursive_directory_iterator it(fs::path(data_dir_) / "envs", error), end; !error && it != end;
       it.increment(error)) {
    const std::string name = it->path().filename().string();
    std::error_code ignored;
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0 && it->is_regular_file(ignored)) {
      fs::remove(it->path(), ignored);
    }
  }
}

std::optional<StoredCommit> TourStore::ReadCommit(const EnvId& env, const TourId& tour) const {
  const fs::path path = fs::path(TourDir(env, tour)) / "commit.json";
  if (!fs::exists(path)) return std::nullopt;
  return CommitFromJson(ReadFileToString(path.string()), path.string());
}

std::vector<StoredTour> TourStore::Scan() const {
  std::vector<StoredTour> tours;
  const fs::path envs = fs::path(data_dir_) / "envs";
  std::vector<fs::path> env_dirs;
  for (const fs::directory_entry& entry : fs::directory_iterator(envs)) {
    if (entry.is_directory()) env_dirs.push_back(entry.path());
  }
  std::sort(env_dirs.begin(), env_dirs.end());
  for (const fs::path& env_dir : env_dirs) {
    if (!IsValidName(env_dir.filename().string())) {
      spdlog::warn("{}: not an environment id, skipped", env_dir.string());
      continue;
    }
    const EnvId env(env_dir.filename().string());
    if (!fs::is_directory(env_dir / "tours")) continue;
    std::vector<fs::path> tour_dirs;
    for (const fs::directory_entry& entry : fs::directory_iterator(env_dir / "tours")) {
      if (entry.is_directory()) tour_dirs.push_back(entry.path());
    }
    std::sort(tour_dirs.begin(), tour_dirs.end());
    for (const fs::path& dir : tour_dirs) {
      if (!IsValidName(dir.filename().string())) {
        spdlog::warn("{}: not a tour id, skipped", dir.string());
        continue;
      }
      StoredTour stored;
      stored.env = env;
      stored.tour = TourId(dir.filename().string());
      if (fs::is_directory(dir / "chunks")) {
        for (const fs::directory_entry& entry : fs::directory_iterator(dir / "chunks")) {
          const int64_t index = ChunkIndex(entry.path().filename().string());
          if (index >= 0) stored.chunks.push_back(static_cast<uint32_t>(index));
        }
      }
      std::sort(stored.chunks.begin(), stored.chunks.end());
      try {
        if (fs::exists(dir / "failed.json")) {
          const std::string path = (dir / "failed.json").string();
          const JsonReader reader(path);
          stored.failure = reader.String(reader.Field(reader.Parse(ReadFileToString(path)), "$", "reason"), "$.reason");
        }
        if (fs::exists(dir / "upload.json")) {
          const std::string path = (dir / "upload.json").string();
          const JsonReader reader(path);
          stored.upload = reader.Unsigned(reader.Field(reader.Parse(ReadFileToString(path)), "$", "upload"), "$.upload");
        }
        stored.commit = ReadCommit(env, stored.tour);
        stored.has_detections = fs::exists(dir / "detections.json");
        stored.done = fs::exists(dir / "report.json") && fs::exists(dir / "map.json");
      } catch (const Error& e) {
        stored.failure = e.what();
      }
      tours.push_back(std::move(stored));
    }
  }
  return tours;
}

}  // namespace smnet::service
