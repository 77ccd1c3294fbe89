// The smnet service without its transport: it takes tour chunks, commits and object queries, keeps each
// environment's tours, maps, identities and latest change report, processes committed tours on worker
// threads (tours of one environment in order, different environments concurrently), persists everything
// it accepts under its data directory, and says what happened through an Outbox. The DDS front end
// (dds_front_end.h) feeds it from the protocol's topics and publishes what it says.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "proto/messages.h"
#include "server/service/service_options.h"
#include "server/service/tour_pipeline.h"

namespace smnet::service {

// Where the service sends statuses, reports and replies. Called from the service's threads, never while
// the service holds its lock, so an implementation may block (a reliable DDS write) or call back in.
class Outbox {
 public:
  virtual ~Outbox() = default;
  virtual void Status(const proto::TourStatus& status) = 0;
  virtual void Report(const proto::ChangeReport& report) = 0;
  // The service forgot `environment` (an abandoned upload's, limits.abandoned_upload_s): what the outbox
  // holds of it may go, so that environments that come and go do not accumulate.
  virtual void Forget(const std::string& environment) { (void)environment; }
};

class Service {
 public:
  // Makes the stages of one worker (each worker runs its own detector).
  using StagesFactory = std::function<std::unique_ptr<TourStages>()>;

  // Checks the options, makes the stages of every worker (model errors surface here), reloads the data
  // directory (done tours, their maps and identities; committed tours not done are queued again, in their
  // order; chunks of uncommitted tours are kept), sends the latest report of every environment and every
  // tour's status (for readers that join late), and starts the workers. Throws OptionsError, or
  // InputError naming a model file or the data directory.
  Service(const ServiceOptions& options, const StagesFactory& make_stages, Outbox* outbox);
  // Stop(), then releases everything.
  ~Service();
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Handle one message each. A bad message never throws: its problem goes out as the tour's status (or,
  // for a message that names no valid tour, to the log). Call OnChunk and OnCommit from one thread.
  void OnChunk(const proto::TourChunk& chunk);
  void OnCommit(const proto::TourCommit& commit);
  proto::ObjectQueryReply OnQuery(const proto::ObjectQuery& query) const;

  // Fails commits whose chunks did not arrive in time and sends statuses held back by status_period_s;
  // call it a few times a second.
  void Tick();

  proto::ServerHealth Health() const;
  // The latest change report of every environment, and the status of every tour.
  std::vector<proto::ChangeReport> LatestReports() const;
  std::vector<proto::TourStatus> Statuses() const;

  // Waits until no tour is queued or being processed; false when `timeout` passes first.
  bool WaitIdle(std::chrono::milliseconds timeout) const;
  // Stops taking commits, abandons a detection in flight at its next window (the tour stays committed on
  // disk and is processed again after a restart), lets a tour that is already matching finish, and joins
  // the workers. Idempotent.
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace smnet::service
