#include "server/service/tour_scheduler.h"

namespace smnet::service {

std::optional<TourScheduler::Job> TourScheduler::Next(Environments* environments) {
  auto it = environments->upper_bound(last_served_);
  for (size_t k = 0; k < environments->size(); ++k, ++it) {
    if (it == environments->end()) it = environments->begin();
    auto& [env_name, env] = *it;
    if (!env.running && !env.queue.empty()) {
      env.running = true;
      last_served_ = env_name;
      return Job{env_name, env.queue.front(), false};
    }
  }
  for (auto& [env_name, env] : *environments) {
    if (env.running) continue;
    for (const auto& [name, tour] : env.tours) {
      if (tour.stream && tour.stream_ready) {
        env.running = true;
        return Job{env_name, name, true};
      }
    }
  }
  return std::nullopt;
}

}  // namespace smnet::service
