// The identities of one environment's objects across its tours, and the answers to "where did X go":
// per uid, where it is (or was last seen), where it was before its last move, and when it last changed.
// An object reported unobserved (a tour did not see its place) stays present at its last box with the
// state unobserved, until a tour sees it again or its place empty. Rebuilt on start by applying the stored
// change reports in tour order.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/box3.h"
#include "common/object_state.h"
#include "common/rigid_transform.h"
#include "proto/messages.h"

namespace smnet::service {

class ObjectHistory {
 public:
  // Applies the change report of the environment's next done tour. `env_from_b` maps that tour's frame to
  // the environment frame (the frame of its first tour); boxes are kept in the environment frame. An object
  // changes when it is first seen, moved, added or removed, and when it becomes or stops being unobserved;
  // unchanged, or unobserved again, keeps its last change. Without `env_from_b` (a tour that did not align
  // with the environment, so its boxes have no place in it) known objects keep their boxes and take the
  // report's state, and objects seen only by that tour reserve their uids but get no record.
  void Apply(const proto::ChangeReport& report, const std::optional<Yaw3d>& env_from_b);

  // Largest uid seen so far (0 when none).
  uint64_t max_uid() const { return max_uid_; }
  bool Has(uint64_t uid) const { return records_.count(uid) > 0; }
  // Labels of every object seen, sorted, each once.
  std::vector<std::string> Labels() const;

  // The location of `uid`, boxes mapped by `latest_from_env` into the latest tour's frame. The uid must be
  // known (Has).
  proto::ObjectLocation Locate(uint64_t uid, const Yaw3d& latest_from_env) const;
  // Every object of `label`, by uid.
  std::vector<proto::ObjectLocation> ByLabel(const std::string& label, const Yaw3d& latest_from_env) const;
  // Reports applied so far; the n-th Apply call applies report n (1-based).
  int64_t num_reports() const { return applied_; }
  // Every object whose last change came from a report after report `since` (1-based, as num_reports), by uid.
  std::vector<proto::ObjectLocation> ChangedSince(int64_t since, const Yaw3d& latest_from_env) const;

 private:
  struct Record {
    std::string label;
    ObjectState state = ObjectState::kAdded;
    bool present = true;
    Box3 now;  // environment frame
    std::string now_tour;
    bool has_was = false;
    Box3 was;  // environment frame
    std::string was_tour;
    std::string changed_tour;
    int64_t changed_order = 0;
    uint64_t changed_ns = 0;
  };

  std::map<uint64_t, Record> records_;
  uint64_t max_uid_ = 0;
  int64_t applied_ = 0;
};

}  // namespace smnet::service
