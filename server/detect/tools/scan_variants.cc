#include "server/detect/tools/scan_variants.h"

#include <cmath>
#include <cstdlib>
#include <random>
#include <sstream>

#include <Eigen/Geometry>

#include "common/angles.h"
#include "common/error.h"
#include "common/point_cloud_ops.h"
#include "common/random.h"

namespace smnet::detect {
namespace {

double ParseNumber(const std::string& key, const std::string& value, double lo, double hi) {
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(v) || v < lo || v > hi) {
    std::ostringstream message;
    message << "scan variant: " << key << "=" << value << " must be a number in [" << lo << ", " << hi << "]";
    throw InputError(message.str());
  }
  return v;
}

}  // namespace

std::string ScanVariant::Name() const {
  std::ostringstream out;
  const auto add = [&](const char* key, double v) {
    if (v != 0.0) out << (out.tellp() > 0 ? "," : "") << key << "=" << v;
  };
  add("spacing", spacing);
  add("tilt", tilt_degrees);
  add("yaw", yaw_degrees);
  add("floor", floor_offset);
  add("noise", noise);
  add("outliers", outliers);
  const std::string name = out.str();
  return name.empty() ? "none" : name;
}

ScanVariant ParseScanVariant(const std::string& text) {
  ScanVariant variant;
  if (text.empty() || text == "none") return variant;
  if (text.back() == ',' || text.front() == ',' || text.find(",,") != std::string::npos) {
    throw InputError("scan variant: '" + text + "' has an empty item");
  }
  std::stringstream items(text);
  std::string item;
  while (std::getline(items, item, ',')) {
    const size_t eq = item.find('=');
    if (eq == std::string::npos) throw InputError("scan variant: '" + item + "' is not key=value");
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    if (key == "spacing") {
      variant.spacing = ParseNumber(key, value, 0.0, 0.5);
    } else if (key == "tilt") {
      variant.tilt_degrees = ParseNumber(key, value, -45.0, 45.0);
    } else if (key == "yaw") {
      variant.yaw_degrees = ParseNumber(key, value, -360.0, 360.0);
    } else if (key == "floor") {
      variant.floor_offset = ParseNumber(key, value, -100.0, 100.0);
    } else if (key == "noise") {
      variant.noise = ParseNumber(key, value, 0.0, 0.5);
    } else if (key == "outliers") {
      variant.outliers = ParseNumber(key, value, 0.0, 1.0);
    } else if (key == "seed") {
      variant.seed = static_cast<uint64_t>(ParseNumber(key, value, 0.0, 4294967295.0));
    } else {
      throw InputError("scan variant: unknown key '" + key + "' (spacing, tilt, yaw, floor, noise, outliers, seed)");
    }
  }
  return variant;
}

void ApplyScanVariant(const ScanVariant& variant, LabeledScene* scene) {
  PointCloud& cloud = scene->cloud;
  if (variant.spacing > 0.0 && !cloud.empty()) {
    VoxelGridOptions grid;
    grid.voxel_size = variant.spacing;
    cloud = VoxelDownsample(cloud, grid);
  }
  std::mt19937_64 rng(Mix64(variant.seed));
  if (variant.noise > 0.0) {
    std::normal_distribution<float> gauss(0.0f, static_cast<float>(variant.noise));
    for (Eigen::Vector3f& p : cloud.positions) p += Eigen::Vector3f(gauss(rng), gauss(rng), gauss(rng));
  }
  if (variant.outliers > 0.0 && !cloud.empty()) {
    const Eigen::Vector3f lo = cloud.MinBound() - Eigen::Vector3f::Ones(), hi = cloud.MaxBound() + Eigen::Vector3f::Ones();
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    const size_t count = static_cast<size_t>(variant.outliers * static_cast<double>(cloud.size()));
    for (size_t i = 0; i < count; ++i) {
      const Eigen::Vector3f u(unit(rng), unit(rng), unit(rng));
      cloud.Add(lo + u.cwiseProduct(hi - lo), Rgb(static_cast<uint8_t>(255 * unit(rng)), 128, 128));
    }
  }
  Eigen::Vector3d pivot = Eigen::Vector3d::Zero();
  if (!cloud.empty()) pivot = (0.5f * (cloud.MinBound() + cloud.MaxBound())).cast<double>();
  pivot.z() = scene->floor_z;
  const Eigen::Matrix3d rotation =
      (Eigen::AngleAxisd(variant.yaw_degrees * M_PI / 180.0, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(variant.tilt_degrees * M_PI / 180.0, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  const Eigen::Vector3d shift(0.0, 0.0, variant.floor_offset);
  const auto move = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d { return rotation * (p - pivot) + pivot + shift; };
  const Eigen::Matrix3f rf = rotation.cast<float>();
  const Eigen::Vector3f pf = pivot.cast<float>(), sf = shift.cast<float>();
  for (Eigen::Vector3f& p : cloud.positions) p = rf * (p - pf) + pf + sf;
  for (LabeledBox& labeled : scene->boxes) {
    Box3& box = labeled.box;
    box.center = move(box.center);
    const Eigen::Vector3d heading = rotation * Eigen::Vector3d(std::cos(box.yaw), std::sin(box.yaw), 0.0);
    box.yaw = WrapAngle(std::atan2(heading.y(), heading.x()));
  }
  scene->floor_z += variant.floor_offset;
}

}  // namespace smnet::detect
