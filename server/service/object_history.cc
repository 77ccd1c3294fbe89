#include "server/service/object_history.h"

#include <set>

namespace smnet::service {

void ObjectHistory::Apply(const proto::ChangeReport& report, const std::optional<Yaw3d>& env_from_b) {
  ++applied_;
  for (const proto::ObjectChange& change : report.objects) {
    max_uid_ = std::max(max_uid_, change.uid);
    if (!env_from_b && !records_.count(change.uid)) continue;
    Record& record = records_[change.uid];
    const bool first_sighting = record.label.empty();
    record.label = change.label;
    if (change.has_after && env_from_b) {
      if (change.state == ObjectState::kMoved && !first_sighting) {
        record.has_was = true;
        record.was = record.now;
        record.was_tour = record.now_tour;
      }
      record.now = env_from_b->Apply(change.after);
      record.now_tour = report.tour_b;
      record.present = true;
    } else if (first_sighting && change.has_before && env_from_b) {
      record.now = env_from_b->Apply(change.before);
      record.now_tour = report.tour_a;
    }
    if (change.state == ObjectState::kRemoved) record.present = false;
    // Moved, added and removed change the object, becoming or ending unobserved changes what is known of it;
    // unchanged, and unobserved again, keep its last change.
    const bool unobserved = change.state == ObjectState::kUnobserved;
    const bool object_changed = change.state != ObjectState::kUnchanged && !unobserved;
    if (first_sighting || object_changed || unobserved != (record.state == ObjectState::kUnobserved)) {
      record.state = change.state;
      record.changed_tour = report.tour_b;
      record.changed_order = applied_;
      record.changed_ns = report.stamp_ns;
    }
  }
}

std::vector<std::string> ObjectHistory::Labels() const {
  std::set<std::string> labels;
  for (const auto& [uid, record] : records_) labels.insert(record.label);
  return {labels.begin(), labels.end()};
}

proto::ObjectLocation ObjectHistory::Locate(uint64_t uid, const Yaw3d& latest_from_env) const {
  const Record& record = records_.at(uid);
  proto::ObjectLocation location;
  location.uid = uid;
  location.label = record.label;
  location.state = record.state;
  location.present = record.present;
  location.now = latest_from_env.Apply(record.now);
  location.now_tour = record.now_tour;
  location.has_was = record.has_was;
  if (record.has_was) {
    location.was = latest_from_env.Apply(record.was);
    location.was_tour = record.was_tour;
  }
  location.changed_tour = record.changed_tour;
  location.changed_ns = record.changed_ns;
  return location;
}

std::vector<proto::ObjectLocation> ObjectHistory::ByLabel(const std::string& label, const Yaw3d& latest_from_env) const {
  std::vector<proto::ObjectLocation> locations;
  for (const auto& [uid, record] : records_) {
    if (record.label == label) locations.push_back(Locate(uid, latest_from_env));
  }
  return locations;
}

std::vector<proto::ObjectLocation> ObjectHistory::ChangedSince(int64_t since, const Yaw3d& latest_from_env) const {
  std::vector<proto::ObjectLocation> locations;
  for (const auto& [uid, record] : records_) {
    if (record.changed_order > since) locations.push_back(Locate(uid, latest_from_env));
  }
  return locations;
}

}  // namespace smnet::service
