#include "common/json_io.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/file_io.h"

namespace smnet {
namespace {

using nlohmann::json;

constexpr const char* kObjectMapSchema = "smnet.object_map";
constexpr int kObjectMapVersion = 1;

json BoxJson(const Box3& box) {
  return json{{"center", {box.center.x(), box.center.y(), box.center.z()}},
              {"size", {box.size.x(), box.size.y(), box.size.z()}},
              {"yaw", box.yaw}};
}

// Reads JSON values with errors that name the path inside the document.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const std::string& path, const std::string& what) const {
    throw InputError(source_ + ": " + path + ": " + what);
  }

  const json& Field(const json& object, const std::string& path, const char* key) const {
    if (!object.is_object()) Fail(path, "expected an object");
    const auto it = object.find(key);
    if (it == object.end()) Fail(path, std::string("missing field '") + key + "'");
    return *it;
  }

  double Number(const json& value, const std::string& path) const {
    if (!value.is_number()) Fail(path, "expected a number");
    const double v = value.get<double>();
    if (!std::isfinite(v)) Fail(path, "must be finite");
    return v;
  }

  std::string String(const json& value, const std::string& path) const {
    if (!value.is_string()) Fail(path, "expected a string");
    return value.get<std::string>();
  }

  Eigen::Vector3d Vector3(const json& value, const std::string& path) const {
    if (!value.is_array() || value.size() != 3) Fail(path, "expected an array of 3 numbers");
    return Eigen::Vector3d(Number(value[0], path + "[0]"), Number(value[1], path + "[1]"),
                           Number(value[2], path + "[2]"));
  }

  Box3 Box(const json& value, const std::string& path) const {
    Box3 box;
    box.center = Vector3(Field(value, path, "center"), path + ".center");
    box.size = Vector3(Field(value, path, "size"), path + ".size");
    box.yaw = Number(Field(value, path, "yaw"), path + ".yaw");
    for (int i = 0; i < 3; ++i) {
      if (box.size[i] <= 0.0) Fail(path + ".size[" + std::to_string(i) + "]", "must be > 0");
    }
    return box;
  }

 private:
  std::string source_;
};

json Parse(const std::string& text, const std::string& source) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError(source + ": not valid JSON: " + e.what());
  }
}

}  // namespace

std::string BoxToJson(const Box3& box) { return BoxJson(box).dump(); }

Box3 BoxFromJson(const std::string& text) {
  const Reader reader("box");
  return reader.Box(Parse(text, "box"), "$");
}

std::string ObjectMapToJson(const ObjectMap& map, int indent) {
  json objects = json::array();
  for (const MapObject& o : map.objects) {
    objects.push_back(json{{"uid", o.uid.value()},
                           {"label", o.label},
                           {"score", o.score},
                           {"box", BoxJson(o.box)},
                           {"descriptor", o.descriptor}});
  }
  const json doc{{"schema", kObjectMapSchema},
                 {"version", kObjectMapVersion},
                 {"env", map.env.str()},
                 {"tour", map.tour.str()},
                 {"descriptor_dim", map.descriptor_dim},
                 {"objects", std::move(objects)}};
  return doc.dump(indent);
}

ObjectMap ObjectMapFromJson(const std::string& text, const std::string& source) {
  const Reader reader(source);
  const json doc = Parse(text, source);
  if (reader.String(reader.Field(doc, "$", "schema"), "$.schema") != kObjectMapSchema) {
    reader.Fail("$.schema", std::string("expected \"") + kObjectMapSchema + "\"");
  }
  const json& version = reader.Field(doc, "$", "version");
  if (!version.is_number_integer() || version.get<int>() != kObjectMapVersion) {
    reader.Fail("$.version", "unsupported version (this build reads version " + std::to_string(kObjectMapVersion) +
                                 ")");
  }
  ObjectMap map;
  try {
    const std::string env = reader.String(reader.Field(doc, "$", "env"), "$.env");
    const std::string tour = reader.String(reader.Field(doc, "$", "tour"), "$.tour");
    if (!env.empty()) map.env = EnvId(env);
    if (!tour.empty()) map.tour = TourId(tour);
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
  const json& dim = reader.Field(doc, "$", "descriptor_dim");
  if (!dim.is_number_integer() || dim.get<int64_t>() < 0 || dim.get<int64_t>() > 65536) {
    reader.Fail("$.descriptor_dim", "expected an integer in [0, 65536]");
  }
  map.descriptor_dim = dim.get<int>();
  const json& objects = reader.Field(doc, "$", "objects");
  if (!objects.is_array()) reader.Fail("$.objects", "expected an array");
  map.objects.reserve(objects.size());
  for (size_t i = 0; i < objects.size(); ++i) {
    const std::string path = "$.objects[" + std::to_string(i) + "]";
    const json& o = objects[i];
    MapObject object;
    const json& uid = reader.Field(o, path, "uid");
    if (!uid.is_number_unsigned() && !(uid.is_number_integer() && uid.get<int64_t>() >= 0)) {
      reader.Fail(path + ".uid", "expected a non-negative integer");
    }
    object.uid = ObjectUid(uid.get<uint64_t>());
    object.label = reader.String(reader.Field(o, path, "label"), path + ".label");
    if (object.label.empty()) reader.Fail(path + ".label", "must not be empty");
    object.score = reader.Number(reader.Field(o, path, "score"), path + ".score");
    if (object.score < 0.0 || object.score > 1.0) reader.Fail(path + ".score", "must be in [0, 1]");
    object.box = reader.Box(reader.Field(o, path, "box"), path + ".box");
    const json& descriptor = reader.Field(o, path, "descriptor");
    if (!descriptor.is_array()) reader.Fail(path + ".descriptor", "expected an array of numbers");
    if (descriptor.size() != static_cast<size_t>(map.descriptor_dim)) {
      reader.Fail(path + ".descriptor", "has " + std::to_string(descriptor.size()) + " values, descriptor_dim is " +
                                            std::to_string(map.descriptor_dim));
    }
    object.descriptor.reserve(descriptor.size());
    for (size_t k = 0; k < descriptor.size(); ++k) {
      object.descriptor.push_back(
          static_cast<float>(reader.Number(descriptor[k], path + ".descriptor[" + std::to_string(k) + "]")));
    }
    map.objects.push_back(std::move(object));
  }
  map.Check();
  return map;
}

void WriteObjectMap(const std::string& path, const ObjectMap& map) {
  map.Check();
  WriteFileAtomically(path, ObjectMapToJson(map));
}

ObjectMap ReadObjectMap(const std::string& path) { return ObjectMapFromJson(ReadFileToString(path), path); }

}  // namespace smnet
