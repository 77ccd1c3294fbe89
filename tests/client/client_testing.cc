#include "tests/client/client_testing.h"

#include <cstdio>
#include <fstream>
#include <sstream>

#include "client/png_io.h"

namespace smnet::client::testing {

namespace fs = std::filesystem;

ScratchDir::ScratchDir(const std::string& name)
    : path_(fs::temp_directory_path() / ("smnet_client_test_" + name + "_" + std::to_string(getpid()))) {
  fs::remove_all(path_);
  fs::create_directories(path_);
}

ScratchDir::~ScratchDir() {
  std::error_code error;
  fs::remove_all(path_, error);
}

Box3 UnitBox(const Eigen::Vector3d& center) {
  Box3 box;
  box.center = center;
  box.size = Eigen::Vector3d::Ones();
  return box;
}

proto::ObjectChange MakeChange(uint64_t uid, const std::string& label, ObjectState state,
                               const Eigen::Vector3d& before, const Eigen::Vector3d& after) {
  proto::ObjectChange change;
  change.uid = uid;
  change.label = label;
  change.state = state;
  change.has_before = state != ObjectState::kAdded;
  change.has_after = state != ObjectState::kRemoved;
  if (change.has_before) change.before = UnitBox(before);
  if (change.has_after) change.after = UnitBox(after);
  if (change.has_before && change.has_after) change.displacement = after - before;
  change.confidence = 0.99;
  return change;
}

Rigid3d LookingAlongX(const Eigen::Vector3d& position) {
  Eigen::Matrix3d rotation;
  rotation.col(0) = Eigen::Vector3d(0, -1, 0);
  rotation.col(1) = Eigen::Vector3d(0, 0, -1);
  rotation.col(2) = Eigen::Vector3d(1, 0, 0);
  return Rigid3d(Eigen::Quaterniond(rotation), position);
}

void WriteFramesFolder(const std::string& dir, const PinholeCamera& camera, const std::vector<RgbdFrame>& frames,
                       const std::vector<Rigid3d>& poses) {
  fs::create_directories(dir);
  std::ostringstream json;
  json.precision(17);
  json << "{\"camera\": {\"width\": " << camera.width << ", \"height\": " << camera.height << ", \"fx\": " << camera.fx
       << ", \"fy\": " << camera.fy << ", \"cx\": " << camera.cx << ", \"cy\": " << camera.cy << "},\n \"frames\": [";
  for (size_t i = 0; i < frames.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06zu", i);
    Gray16Image depth;
    depth.width = frames[i].width;
    depth.height = frames[i].height;
    depth.values = frames[i].depth_mm;
    WriteGray16Png(dir + "/" + name + "_depth.png", depth);
    RgbImage color(frames[i].width, frames[i].height, Rgb(0, 0, 0));
    for (size_t p = 0; p < frames[i].color.size(); ++p) {
      color.Set(static_cast<int>(p % frames[i].width), static_cast<int>(p / frames[i].width), frames[i].color[p]);
    }
    WriteRgbPng(dir + "/" + name + "_color.png", color);
    const Rigid3d& pose = poses[i];
    json << (i ? ",\n  " : "\n  ") << "{\"depth\": \"" << name << "_depth.png\", \"color\": \"" << name
         << "_color.png\", \"world_from_camera\": [" << pose.translation.x() << ", " << pose.translation.y() << ", "
         << pose.translation.z() << ", " << pose.rotation.w() << ", " << pose.rotation.x() << ", "
         << pose.rotation.y() << ", " << pose.rotation.z() << "]}";
  }
  json << "]}\n";
  std::ofstream(dir + "/frames.json") << json.str();
}

RgbdFrame FlatFrame(const PinholeCamera& camera, uint16_t depth_mm) {
  RgbdFrame frame;
  frame.width = camera.width;
  frame.height = camera.height;
  frame.depth_mm.assign(static_cast<size_t>(camera.width) * camera.height, depth_mm);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      frame.color.emplace_back(static_cast<uint8_t>(20 * u), static_cast<uint8_t>(30 * v), static_cast<uint8_t>(77));
    }
  }
  return frame;
}

}  // namespace smnet::client::testing
