// The points the viewer draws (/api/points, server/service/viewer_routes.h): each environment's latest tour,
// read from the data directory, thinned by a stride to at most max_points and encoded as
//
//   bytes      field
//   4          "SMPT"
//   4          uint32 n, little-endian
//   12 n       n x 3 float32 xyz, metres, in the tour's frame
//   3 n        n x 3 uint8 rgb (grey where the tour has no colours)
//
// Decoding a 2M-point tour takes about a second, so it happens once per (environment, tour, checksum) on a
// background thread: Warm starts it when a report is published or the server starts, and a page that asks
// before it is done waits for that computation instead of starting a second one. The points of at most
// max_environments environments are kept, the most recently asked for or warmed.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <future>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "proto/messages.h"
#include "server/service/http_endpoint.h"
#include "server/service/service.h"
#include "server/service/tour_store.h"

namespace smnet::service {

class ViewerPoints {
 public:
  // Reads tours from the data directory at `data_dir`; max_points >= 1, max_environments >= 1.
  ViewerPoints(std::string data_dir, int max_points, int max_environments);
  // Stops the thread; a Get still waiting gets an error.
  ~ViewerPoints();
  ViewerPoints(const ViewerPoints&) = delete;
  ViewerPoints& operator=(const ViewerPoints&) = delete;

  // Starts encoding the points of `report.tour_b` in the background unless they are cached or on the way; returns
  // at once. A newer report of the environment replaces the cached tour.
  void Warm(const proto::ChangeReport& report);
  // The encoded points of `report.tour_b` (200, application/octet-stream), from the cache or, ahead of any
  // queued warming, from the thread. Throws Error when the data directory lacks the tour or a chunk is bad;
  // a failed tour is not cached, so the next call tries again.
  HttpReply Get(const proto::ChangeReport& report);
  // Whether the points of `report.tour_b` are encoded and kept, not only on the way.
  bool Cached(const proto::ChangeReport& report) const;

 private:
  // What the thread made of one tour: its reply, or why it has none. A message rather than an exception
  // crosses the threads, so that each caller throws its own (an exception_ptr shared between threads is
  // released through libstdc++'s uninstrumented reference count, which ThreadSanitizer reports).
  struct Encoded {
    HttpReply reply;
    std::string error;
  };
  struct Entry {
    std::string key;  // "<env>/<tour>/<checksum>"
    std::shared_future<Encoded> encoded;
    uint64_t used = 0;  // the value of uses_ when last asked for or warmed
  };
  struct Job {
    proto::ChangeReport report;
    std::string key;
    std::promise<Encoded> promise;
  };

  // Under mutex_: the entry of `report`, queued (at the front when `urgent`) if it is not cached yet.
  std::shared_future<Encoded> Request(const proto::ChangeReport& report, bool urgent);
  void Run();
  HttpReply Encode(const proto::ChangeReport& report) const;

  const TourStore store_;
  const int max_points_;
  const size_t max_environments_;
  uint64_t uses_ = 0;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::map<std::string, Entry> cache_;  // by environment
  std::deque<Job> queue_;
  std::thread thread_;
};

// An Outbox that passes everything on to `inner` and warms the viewer's points of each published report.
class ViewerPointsOutbox : public Outbox {
 public:
  ViewerPointsOutbox(Outbox* inner, ViewerPoints* points) : inner_(inner), points_(points) {}
  void Status(const proto::TourStatus& status) override { inner_->Status(status); }
  void Report(const proto::ChangeReport& report) override {
    inner_->Report(report);
    points_->Warm(report);
  }
  void Forget(const std::string& environment) override { inner_->Forget(environment); }

 private:
  Outbox* inner_;
  ViewerPoints* points_;
};

}  // namespace smnet::service
