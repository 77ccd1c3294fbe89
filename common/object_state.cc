#include "common/object_state.h"

#include "common/error.h"

namespace smnet {

const char* ObjectStateName(ObjectState state) {
  switch (state) {
    case ObjectState::kUnchanged:
      return "unchanged";
    case ObjectState::kMoved:
      return "moved";
    case ObjectState::kAdded:
      return "added";
    case ObjectState::kRemoved:
      return "removed";
    case ObjectState::kUnobserved:
      return "unobserved";
  }
  return "unknown";
}

ObjectState ObjectStateFromName(const std::string& name) {
  std::string names;
  for (int s = 0; s < kNumObjectStates; ++s) {
    const ObjectState state = static_cast<ObjectState>(s);
    if (name == ObjectStateName(state)) return state;
    names += std::string(s == 0 ? "" : s + 1 == kNumObjectStates ? " or " : ", ") + ObjectStateName(state);
  }
  throw InputError("unknown object state '" + name + "' (expected " + names + ")");
}

}  // namespace smnet
