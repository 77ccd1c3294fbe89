#include "common/json_reader.h"

#include <cmath>

#include "common/error.h"

namespace smnet {

JsonReader::json JsonReader::Parse(const std::string& text) const {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    // Syntax errors and numbers too large for a double (out_of_range 406) alike.
    throw InputError(source_ + ": not valid JSON: " + e.what());
  }
}

void JsonReader::Fail(const std::string& path, const std::string& what) const {
  throw InputError(source_ + ": " + path + ": " + what);
}

const JsonReader::json& JsonReader::Field(const json& value, const std::string& path, const char* key) const {
  if (!value.is_object()) Fail(path, "expected an object");
  const auto it = value.find(key);
  if (it == value.end()) Fail(path, std::string("missing field '") + key + "'");
  return *it;
}

double JsonReader::Number(const json& value, const std::string& path) const {
  if (!value.is_number()) Fail(path, "expected a number");
  const double v = value.get<double>();
  if (!std::isfinite(v)) Fail(path, "must be finite");
  return v;
}

int64_t JsonReader::Integer(const json& value, const std::string& path) const {
  if (!value.is_number_integer()) Fail(path, "expected an integer");
  return value.get<int64_t>();
}

uint64_t JsonReader::Unsigned(const json& value, const std::string& path) const {
  if (!value.is_number_unsigned()) Fail(path, "expected a non-negative integer");
  return value.get<uint64_t>();
}

std::string JsonReader::String(const json& value, const std::string& path) const {
  if (!value.is_string()) Fail(path, "expected a string");
  return value.get<std::string>();
}

bool JsonReader::Bool(const json& value, const std::string& path) const {
  if (!value.is_boolean()) Fail(path, "expected true or false");
  return value.get<bool>();
}

const JsonReader::json& JsonReader::Array(const json& value, const std::string& path, size_t size) const {
  if (!value.is_array()) Fail(path, "expected an array");
  if (size > 0 && value.size() != size) Fail(path, "expected an array of " + std::to_string(size) + " items");
  return value;
}

std::vector<float> JsonReader::OptionalFloats(const json& object, const std::string& path, const char* key,
                                              size_t size, double lo, double hi, const char* range) const {
  std::vector<float> floats;
  const auto it = object.find(key);
  if (it == object.end()) return floats;
  const std::string array_path = path + "." + key;
  if (!it->is_array()) Fail(array_path, "expected an array of numbers");
  const json& array = Array(*it, array_path, size);
  floats.reserve(array.size());
  for (size_t k = 0; k < array.size(); ++k) {
    const std::string item_path = array_path + "[" + std::to_string(k) + "]";
    const double v = Number(array[k], item_path);
    if (!(v >= lo && v <= hi)) Fail(item_path, range);
    floats.push_back(static_cast<float>(v));
  }
  return floats;
}

Eigen::Vector3d JsonReader::Vector3(const json& value, const std::string& path) const {
  if (!value.is_array() || value.size() != 3) Fail(path, "expected an array of 3 numbers");
  return Eigen::Vector3d(Number(value[0], path + "[0]"), Number(value[1], path + "[1]"), Number(value[2], path + "[2]"));
}

Box3 JsonReader::Box(const json& value, const std::string& path) const {
  Box3 box;
  box.center = Vector3(Field(value, path, "center"), path + ".center");
  box.size = Vector3(Field(value, path, "size"), path + ".size");
  box.yaw = Number(Field(value, path, "yaw"), path + ".yaw");
  for (int i = 0; i < 3; ++i) {
    if (box.size[i] <= 0.0) Fail(path + ".size[" + std::to_string(i) + "]", "must be > 0");
  }
  return box;
}

void JsonReader::CheckSchema(const json& doc, const char* schema, int version) const {
  if (String(Field(doc, "$", "schema"), "$.schema") != schema) Fail("$.schema", std::string("expected \"") + schema + "\"");
  const json& v = Field(doc, "$", "version");
  if (!v.is_number_integer() || v.get<int64_t>() != version) {
    Fail("$.version", "unsupported version (this build reads version " + std::to_string(version) + ")");
  }
}

Rigid3d JsonReader::Pose(const json& value, const std::string& path) const {
  const json& array = Array(value, path, 7);
  double v[7];
  for (int k = 0; k < 7; ++k) v[k] = Number(array[k], path + "[" + std::to_string(k) + "]");
  const Eigen::Quaterniond rotation(v[3], v[4], v[5], v[6]);
  if (rotation.norm() < 1e-6) Fail(path, "the rotation quaternion is zero");
  return Rigid3d(rotation, Eigen::Vector3d(v[0], v[1], v[2]));
}

PinholeCamera JsonReader::Camera(const json& value, const std::string& path) const {
  const auto size = [&](const char* key) {
    const int64_t v = Integer(Field(value, path, key), path + "." + key);
    if (v < 1 || v > 16384) Fail(path + "." + key, "must be in [1, 16384]");
    return static_cast<int>(v);
  };
  const auto number = [&](const char* key) { return Number(Field(value, path, key), path + "." + key); };
  PinholeCamera camera;
  camera.width = size("width");
  camera.height = size("height");
  camera.fx = number("fx");
  camera.fy = number("fy");
  camera.cx = number("cx");
  camera.cy = number("cy");
  if (camera.fx <= 0.0) Fail(path + ".fx", "must be > 0");
  if (camera.fy <= 0.0) Fail(path + ".fy", "must be > 0");
  try {
    camera.Check();
  } catch (const OptionsError& e) {
    Fail(path, e.what());
  }
  return camera;
}

nlohmann::json PoseToJsonValue(const Rigid3d& pose) {
  return nlohmann::json::array({pose.translation.x(), pose.translation.y(), pose.translation.z(), pose.rotation.w(),
                                pose.rotation.x(), pose.rotation.y(), pose.rotation.z()});
}

nlohmann::json CameraToJsonValue(const PinholeCamera& camera) {
  return nlohmann::json{{"width", camera.width}, {"height", camera.height}, {"fx", camera.fx},
                        {"fy", camera.fy},       {"cx", camera.cx},         {"cy", camera.cy}};
}

nlohmann::json BoxToJsonValue(const Box3& box) {
  return nlohmann::json{{"center", {box.center.x(), box.center.y(), box.center.z()}},
                        {"size", {box.size.x(), box.size.y(), box.size.z()}},
                        {"yaw", box.yaw}};
}

}  // namespace smnet
