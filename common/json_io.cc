#include "common/json_io.h"

#include <cmath>

#include "common/error.h"
#include "common/file_io.h"
#include "common/json_reader.h"

namespace smnet {
namespace {

using nlohmann::json;

constexpr const char* kObjectMapSchema = "smnet.object_map";
constexpr int kObjectMapVersion = 1;

}  // namespace

std::string BoxToJson(const Box3& box) { return BoxToJsonValue(box).dump(); }

Box3 BoxFromJson(const std::string& text) {
  const JsonReader reader("box");
  return reader.Box(reader.Parse(text), "$");
}

std::string ObjectMapToJson(const ObjectMap& map, int indent) {
  auto objects_of = [](const std::vector<MapObject>& list) {
    json objects = json::array();
    for (const MapObject& o : list) {
      json object{{"uid", o.uid.value()},
                  {"label", o.label},
                  {"score", o.score},
                  {"box", BoxToJsonValue(o.box)},
                  {"descriptor", o.descriptor}};
      if (!o.class_probabilities.empty()) object["class_probabilities"] = o.class_probabilities;
      objects.push_back(std::move(object));
    }
    return objects;
  };
  json doc{{"schema", kObjectMapSchema},
           {"version", kObjectMapVersion},
           {"env", map.env.str()},
           {"tour", map.tour.str()},
           {"descriptor_dim", map.descriptor_dim},
           {"objects", objects_of(map.objects)}};
  if (!map.candidates.empty()) doc["candidates"] = objects_of(map.candidates);
  return doc.dump(indent);
}

ObjectMap ObjectMapFromJson(const std::string& text, const std::string& source) {
  const JsonReader reader(source);
  const json doc = reader.Parse(text);
  reader.CheckSchema(doc, kObjectMapSchema, kObjectMapVersion);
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
  auto read_objects = [&](const json& objects, const std::string& name, std::vector<MapObject>* out) {
    if (!objects.is_array()) reader.Fail("$." + name, "expected an array");
    out->reserve(objects.size());
    for (size_t i = 0; i < objects.size(); ++i) {
      const std::string path = "$." + name + "[" + std::to_string(i) + "]";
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
      object.class_probabilities =
          reader.OptionalFloats(o, path, "class_probabilities", 0, 0.0, 1.0, "must be in [0, 1]");
      out->push_back(std::move(object));
    }
  };
  read_objects(reader.Field(doc, "$", "objects"), "objects", &map.objects);
  // Candidates are optional: maps written before them have none.
  if (doc.contains("candidates")) read_objects(doc["candidates"], "candidates", &map.candidates);
  map.Check();
  return map;
}

void WriteObjectMap(const std::string& path, const ObjectMap& map) {
  map.Check();
  WriteFileAtomically(path, ObjectMapToJson(map));
}

ObjectMap ReadObjectMap(const std::string& path) { return ObjectMapFromJson(ReadFileToString(path), path); }

}  // namespace smnet
