// Following the change reports the server publishes (docs/protocol.md, "Change reports"): a background
// thread hands each report to a callback, and FetchLatestReport reads an environment's latest once.
// ChangeReport is TRANSIENT_LOCAL, so a subscriber that joins late first gets each environment's latest.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "common/options.h"
#include "proto/bus.h"
#include "proto/messages.h"

namespace smnet::client {

struct ReportSubscriberOptions {
  // Only reports of this environment (its partition); empty: every environment ("env.*", which DDS
  // Security's permissions grant only to clients allowed to read every environment).
  std::string environment;
  // How long the constructor waits for a live server (its health writer), seconds; 0: do not wait
  // (reports arrive whenever a server appears).
  double server_timeout_s = 10.0;

  // Throws OptionsError naming the field that is out of range or not a valid name.
  void Check() const;
};
void ReadOptions(const OptionsNode& node, ReportSubscriberOptions* options);

class ReportSubscriber {
 public:
  // Called on the subscriber's thread, one report at a time; it must not throw (an exception is logged
  // and the report dropped).
  using Callback = std::function<void(const proto::ChangeReport&)>;

  // Makes the reader, waits for the server (throws Error "no smnet server on DDS domain N (...) answered
  // within T s" when server_timeout_s > 0 and none answers), then starts the thread. The bus must outlive
  // the subscriber.
  ReportSubscriber(proto::Bus& bus, const ReportSubscriberOptions& options, Callback callback);
  // Stops the thread, waiting for a callback in progress.
  ~ReportSubscriber();
  ReportSubscriber(const ReportSubscriber&) = delete;
  ReportSubscriber& operator=(const ReportSubscriber&) = delete;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The latest change report of `environment`: waits up to `server_timeout_s` for the server, then up to
// `settle_s` more for the report (TRANSIENT_LOCAL delivers it right after the match). Empty when the
// server has none (an unknown environment, or none of its tours is done); throws Error when no server
// answers.
std::optional<proto::ChangeReport> FetchLatestReport(proto::Bus& bus, const std::string& environment,
                                                     double server_timeout_s, double settle_s = 2.0);

}  // namespace smnet::client
