#include "server/service/environment_state.h"

#include <spdlog/spdlog.h>

namespace smnet::service {

void Environment::Complete(const std::string& name, ObjectMap map, proto::ChangeReport report, const Yaw3d& b_from_a) {
  const bool first = !latest_map;
  if (first || report.aligned || latest_map->objects.empty()) {
    const Yaw3d env_from_b = first ? Yaw3d() : report.aligned ? env_from_latest * b_from_a.Inverse() : env_from_latest;
    history.Apply(report, env_from_b);
    env_from_latest = env_from_b;
    latest_map = std::move(map);
  } else {
    history.Apply(report, std::nullopt);
    spdlog::warn("{}/{}: not aligned with tour {}, which stays the environment's reference", map.env.str(), name,
                 latest_map->tour.str());
  }
  latest_report = std::move(report);
  done_tours.push_back(name);
  Tour& tour = tours[name];
  tour.state = proto::TourState::kDone;
  tour.progress = 1.0f;
  tour.reason.clear();
  tour.chunks.clear();
  tour.decoded.clear();
  tour.stream.reset();
}

int ActiveTours(const Environments& environments) {
  size_t active = 0;
  for (const auto& [name, env] : environments) active += env.queue.size();
  return static_cast<int>(active);
}

double SecondsSince(Clock::time_point then) {
  return std::chrono::duration<double>(Clock::now() - then).count();
}

}  // namespace smnet::service
