// Reading JSON documents with errors that name the file and the JSON path ("f.json: $.objects[3].score: ...").
// Internal to the .cc files of libraries that link nlohmann_json; not part of any public header.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "common/box3.h"
#include "common/rigid_transform.h"
#include "common/tour_views.h"

namespace smnet {

class JsonReader {
 public:
  using json = nlohmann::json;

  // `source` names the document (usually its path) at the start of every error.
  explicit JsonReader(std::string source) : source_(std::move(source)) {}

  // Parses `text`; throws InputError "<source>: not valid JSON: ..." when it is not JSON.
  json Parse(const std::string& text) const;

  [[noreturn]] void Fail(const std::string& path, const std::string& what) const;

  // The member `key` of the object `value` at `path`.
  const json& Field(const json& value, const std::string& path, const char* key) const;
  double Number(const json& value, const std::string& path) const;  // finite
  int64_t Integer(const json& value, const std::string& path) const;
  uint64_t Unsigned(const json& value, const std::string& path) const;
  std::string String(const json& value, const std::string& path) const;
  bool Bool(const json& value, const std::string& path) const;
  // `value` as an array, of exactly `size` items when size > 0.
  const json& Array(const json& value, const std::string& path, size_t size = 0) const;
  Eigen::Vector3d Vector3(const json& value, const std::string& path) const;
  // The optional array member `key` of `object` as floats, of exactly `size` values when size > 0, each in
  // [lo, hi] (else the error at its index says `range`); empty when the member is absent.
  std::vector<float> OptionalFloats(const json& object, const std::string& path, const char* key, size_t size,
                                    double lo, double hi, const char* range) const;
  // A Box3 {"center": [3], "size": [3] all > 0, "yaw": radians}.
  Box3 Box(const json& value, const std::string& path) const;
  // A pose [tx, ty, tz, qw, qx, qy, qz] (metres, then a non-zero quaternion, normalised on reading).
  Rigid3d Pose(const json& value, const std::string& path) const;
  // A camera {"width", "height", "fx", "fy", "cx", "cy"} (pixels) that passes PinholeCamera::Check.
  PinholeCamera Camera(const json& value, const std::string& path) const;
  // Checks "schema" and "version" of a smnet document.
  void CheckSchema(const json& doc, const char* schema, int version) const;

 private:
  std::string source_;
};

// The JSON object of a Box3 that JsonReader::Box reads back exactly.
nlohmann::json BoxToJsonValue(const Box3& box);
// The JSON arrays and objects that JsonReader::Pose and JsonReader::Camera read back exactly.
nlohmann::json PoseToJsonValue(const Rigid3d& pose);
nlohmann::json CameraToJsonValue(const PinholeCamera& camera);

}  // namespace smnet
