#include "common/object_map.h"

#include <cmath>

#include "common/error.h"

namespace smnet {

void ObjectMap::Check() const {
  if (descriptor_dim < 0) throw InputError("object map: descriptor_dim " + std::to_string(descriptor_dim) + " < 0");
  auto check = [&](const std::vector<MapObject>& list, const char* name) {
    for (size_t i = 0; i < list.size(); ++i) {
      const MapObject& o = list[i];
      const std::string where = std::string("object map: ") + name + "[" + std::to_string(i) + "]";
      if (!o.box.IsValid()) throw InputError(where + ": box must be finite with sizes > 0");
      if (!(o.score >= 0.0 && o.score <= 1.0)) throw InputError(where + ": score must be in [0, 1]");
      if (o.label.empty()) throw InputError(where + ": label is empty");
      if (static_cast<int>(o.descriptor.size()) != descriptor_dim) {
        throw InputError(where + ": descriptor has " + std::to_string(o.descriptor.size()) + " values, expected " +
                         std::to_string(descriptor_dim));
      }
      for (float v : o.descriptor) {
        if (!std::isfinite(v)) throw InputError(where + ": descriptor has a non-finite value");
      }
      for (float p : o.class_probabilities) {
        if (!(p >= 0.0f && p <= 1.0f)) throw InputError(where + ": class_probabilities has a value outside [0, 1]");
      }
    }
  };
  check(objects, "objects");
  check(candidates, "candidates");
}

}  // namespace smnet
