// What a monitoring system reads from a running server (docs/server.md, "Metrics"): counters of tours and
// uploads and per-stage latency histograms, kept from what the front end hands the service and what the
// service publishes, and written in the Prometheus text exposition format (version 0.0.4).
//
//   metric                                  type       what
//   smnet_build_info{version}               gauge      1
//   smnet_model_info{model}                 gauge      1 per loaded model ("name version")
//   smnet_start_time_seconds                gauge      when the server started, Unix time
//   smnet_resident_memory_bytes             gauge      the process's resident set (/proc/self/statm)
//   smnet_environments                      gauge      environments the server holds
//   smnet_queue_depth, smnet_queue_capacity gauge      committed tours waiting or in progress, and the limit
//   smnet_upload_chunks_total               counter    chunks received
//   smnet_upload_bytes_total                counter    their payload bytes
//   smnet_tours_total{state}                counter    tours that reached done, failed or busy
//   smnet_stage_seconds{stage}              histogram  per tour: decode (each chunk's intake: CRC, Draco,
//                                                      storage), queue (queued to detecting), detect
//                                                      (detecting to matching), match (matching to done)
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "proto/messages.h"
#include "server/service/service.h"

namespace smnet::service {

class ServiceMetrics {
 public:
  ServiceMetrics();
  ~ServiceMetrics();
  ServiceMetrics(const ServiceMetrics&) = delete;
  ServiceMetrics& operator=(const ServiceMetrics&) = delete;

  // A chunk handed to Service::OnChunk: its payload bytes and the seconds the call took.
  void ObserveChunk(size_t payload_bytes, double seconds);
  // A status the service published: its state changes give the tour counters and stage times, timed at the
  // call (steady clock). Safe to call from any thread.
  void ObserveStatus(const proto::TourStatus& status);
  // The exposition text of these metrics and of the gauges in `health`.
  std::string Exposition(const proto::ServerHealth& health) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// An Outbox that records every status in `metrics` and passes statuses and reports on to `inner`.
class MetricsOutbox : public Outbox {
 public:
  MetricsOutbox(Outbox* inner, ServiceMetrics* metrics) : inner_(inner), metrics_(metrics) {}
  void Status(const proto::TourStatus& status) override {
    metrics_->ObserveStatus(status);
    inner_->Status(status);
  }
  void Report(const proto::ChangeReport& report) override { inner_->Report(report); }
  void Forget(const std::string& environment) override { inner_->Forget(environment); }

 private:
  Outbox* inner_;
  ServiceMetrics* metrics_;
};

}  // namespace smnet::service
