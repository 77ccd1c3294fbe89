#include "server/match/change_states.h"

#include "common/error.h"
#include "common/options.h"

namespace smnet::match {

const char* ChangeStateName(ChangeState state) {
  switch (state) {
    case ChangeState::kUnchanged:
      return "unchanged";
    case ChangeState::kMoved:
      return "moved";
    case ChangeState::kAdded:
      return "added";
    case ChangeState::kRemoved:
      return "removed";
  }
  return "unknown";
}

ChangeState ChangeStateFromName(const std::string& name) {
  for (int s = 0; s < kNumChangeStates; ++s) {
    const ChangeState state = static_cast<ChangeState>(s);
    if (name == ChangeStateName(state)) return state;
  }
  throw InputError("unknown object state '" + name + "' (expected unchanged, moved, added or removed)");
}

void ChangeOptions::Check() const { CheckOptionPositive("ChangeOptions", "moved_threshold_m", moved_threshold_m); }

void ReadOptions(const OptionsNode& node, ChangeOptions* options) {
  node.Get("moved_threshold_m", &options->moved_threshold_m);
}

std::vector<ObjectChange> ClassifyChanges(const std::vector<Box3>& boxes_a, const std::vector<Box3>& boxes_b,
                                          const MatchResult& match, const Yaw3d& b_from_a,
                                          const ChangeOptions& options) {
  options.Check();
  match.Check(static_cast<int>(boxes_a.size()), static_cast<int>(boxes_b.size()));
  std::vector<ObjectChange> changes;
  changes.reserve(match.pairs.size() + match.unmatched_a.size() + match.unmatched_b.size());
  for (const auto& [i, j] : match.pairs) {
    ObjectChange change;
    change.index_a = i;
    change.index_b = j;
    change.displacement = boxes_b[j].center - b_from_a * boxes_a[i].center;
    change.state =
        change.displacement.norm() > options.moved_threshold_m ? ChangeState::kMoved : ChangeState::kUnchanged;
    changes.push_back(change);
  }
  for (const int i : match.unmatched_a) {
    ObjectChange change;
    change.index_a = i;
    change.state = ChangeState::kRemoved;
    changes.push_back(change);
  }
  for (const int j : match.unmatched_b) {
    ObjectChange change;
    change.index_b = j;
    change.state = ChangeState::kAdded;
    changes.push_back(change);
  }
  return changes;
}

}  // namespace smnet::match
