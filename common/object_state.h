// The state of one object between two tours A and B of an environment, as the server reports it and the
// generator's ground truth gives it:
//   unchanged:  in its place in both tours;
//   moved:      in both tours, at another place;
//   added:      only in the later tour B;
//   removed:    only in tour A, and B saw its place empty;
//   unobserved: the other tour never saw the object's place, so nothing can be said.
#pragma once

#include <cstdint>
#include <string>

namespace smnet {

// The order is that of the IDL enum ObjectState (proto/smnet.idl); new states go at the end.
enum class ObjectState : uint8_t { kUnchanged, kMoved, kAdded, kRemoved, kUnobserved };
constexpr int kNumObjectStates = 5;

// "unchanged", "moved", "added", "removed", "unobserved".
const char* ObjectStateName(ObjectState state);
// The state of one of those names; throws InputError naming `name` and the valid names for any other.
ObjectState ObjectStateFromName(const std::string& name);

}  // namespace smnet
