// Which work a free worker takes next. Tours of one environment run one at a time and in order (each
// builds on the map of the one before), different environments concurrently; a worker with no committed
// tour to take detects a receiving tour's settled windows (TourStream) instead.
#pragma once

#include <optional>
#include <string>

#include "server/service/environment_state.h"

namespace smnet::service {

class TourScheduler {
 public:
  struct Job {
    std::string environment;
    std::string tour;
    // Run some of the tour's ready stream windows (TourStream::RunReady) rather than process the tour.
    bool stream = false;
  };

  // The next job, its environment marked running (the caller clears it when the job ends), or none:
  // first the head of the queue of an environment no worker is busy with, the environments taken in turn
  // after the one served last so that one environment's tours cannot starve another's; else a tour whose
  // stream may have ready windows, of an environment no worker is busy with. Call with the service's lock.
  std::optional<Job> Next(Environments* environments);

 private:
  // The environment whose committed tour was taken last.
  std::string last_served_;
};

}  // namespace smnet::service
