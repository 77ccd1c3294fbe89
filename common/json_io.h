// Boxes and object maps to and from JSON; the schema is documented in docs/formats.md.
//
// Box3:       {"center": [x, y, z], "size": [sx, sy, sz], "yaw": radians}   (metres, z up)
// MapObject:  {"uid": 17, "label": "chair", "score": 0.97, "box": Box3, "descriptor": [floats]}
// ObjectMap:  {"schema": "smnet.object_map", "version": 1, "env": "lab", "tour": "t1",
//              "descriptor_dim": 256, "objects": [MapObject...]}
#pragma once

#include <string>

#include "common/box3.h"
#include "common/object_map.h"

namespace smnet {

// Box3 as a compact JSON object string.
std::string BoxToJson(const Box3& box);
// Throws InputError naming the field when `json` is not a valid Box3.
Box3 BoxFromJson(const std::string& json);

// The object map as JSON text (pretty when `indent` >= 0).
std::string ObjectMapToJson(const ObjectMap& map, int indent = 1);
// Parses and validates (ObjectMap::Check) an object map; errors name `source` and the JSON path.
ObjectMap ObjectMapFromJson(const std::string& json, const std::string& source);

// Writes atomically (temporary file, fsync, rename); throws InputError naming the path on failure.
void WriteObjectMap(const std::string& path, const ObjectMap& map);
ObjectMap ReadObjectMap(const std::string& path);

}  // namespace smnet
