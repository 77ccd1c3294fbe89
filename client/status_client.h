// What `smnet status` shows: the servers alive on the bus with their health samples, and the latest status
// of every tour they know (both topics are TRANSIENT_LOCAL, so one reading sees them all).
#pragma once

#include <string>
#include <vector>

#include "common/options.h"
#include "proto/bus.h"
#include "proto/messages.h"

namespace smnet::client {

struct StatusReadOptions {
  // Only the tours of these environments (their partitions); empty: every environment ("env.*", which DDS
  // Security's permissions grant only to clients allowed to read every environment).
  std::vector<std::string> environments;
  // How long to wait for a server's health sample, seconds.
  double server_timeout_s = 10.0;
  // After the first health sample, samples are taken until no status of a tour not seen yet has come for
  // this long, seconds; updates of known tours (a busy server sends them all the time) do not extend it.
  double settle_s = 0.5;

  // Throws OptionsError naming the field that is out of range or the environment that is not a valid name.
  void Check() const;
};
void ReadOptions(const OptionsNode& node, StatusReadOptions* options);

struct ServerSnapshot {
  // Servers whose health writer is alive (ServerHealth's 5 s lease).
  int alive_servers = 0;
  // The latest health sample of each server, by server_id.
  std::vector<proto::ServerHealth> servers;
  // The latest status of each tour, by environment, then tour.
  std::vector<proto::TourStatus> tours;
};

// Reads the health and tour statuses on `bus`; throws Error "no smnet server on DDS domain N (...) answered
// within T s" when no health sample comes within server_timeout_s.
ServerSnapshot ReadServerSnapshot(proto::Bus& bus, const StatusReadOptions& options = {});

}  // namespace smnet::client
