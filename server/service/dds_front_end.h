// The service on the protocol's DDS topics (proto/topics.h) and partitions (proto/partitions.h): chunks and
// commits feed Service::OnChunk and OnCommit on one intake thread, queries are answered on another, and
// statuses, reports, replies and the periodic health sample are published. A chunk, commit or query whose
// writer is not in the partition of the environment it names (and, for a query, of the client it names)
// is refused and logged: under DDS Security the writer's partitions are what its permissions grant.
#pragma once

#include <atomic>
#include <memory>

#include "proto/bus.h"
#include "server/service/metrics.h"
#include "server/service/service.h"

namespace smnet::service {

// The Outbox that publishes; it must be constructed before the Service that talks through it.
class DdsOutbox : public Outbox {
 public:
  explicit DdsOutbox(proto::Bus& bus);
  ~DdsOutbox() override;

  void Status(const proto::TourStatus& status) override;
  void Report(const proto::ChangeReport& report) override;
  // Deletes the environment's writers, which disposes its statuses and report for every reader.
  void Forget(const std::string& environment) override;
  // Environments with writers now, for tests.
  size_t EnvironmentsWithWriters() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Serves `service` on `bus` until `stop` becomes true (a signal handler sets it): reads and answers, ticks
// the service and publishes its health every `health_period_s`. A write that fails is logged and dropped.
// When `metrics` is set, each chunk's size and intake time go to it.
void ServeOnBus(proto::Bus& bus, Service& service, double health_period_s, const std::atomic<bool>& stop,
                ServiceMetrics* metrics = nullptr);

}  // namespace smnet::service
