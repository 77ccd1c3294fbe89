#include "client/status_client.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <string>
#include <utility>

#include "client/bus_errors.h"
#include "common/error.h"
#include "common/ids.h"

namespace smnet::client {
namespace {

using Clock = std::chrono::steady_clock;

std::chrono::milliseconds Milliseconds(double seconds) {
  return std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000.0 + 0.5));
}

}  // namespace

void StatusReadOptions::Check() const {
  for (const std::string& environment : environments) {
    if (!IsValidName(environment)) {
      throw OptionsError("StatusReadOptions.environments: '" + environment +
                         "' is not 1-64 characters of [A-Za-z0-9_.-], not starting with '.'");
    }
  }
  CheckOptionRange("StatusReadOptions", "server_timeout_s", server_timeout_s, 0.001, 3600.0);
  CheckOptionRange("StatusReadOptions", "settle_s", settle_s, 0.0, 60.0);
}

void ReadOptions(const OptionsNode& node, StatusReadOptions* options) {
  node.Get("environments", &options->environments);
  node.Get("server_timeout_s", &options->server_timeout_s);
  node.Get("settle_s", &options->settle_s);
}

ServerSnapshot ReadServerSnapshot(proto::Bus& bus, const StatusReadOptions& options) {
  options.Check();
  proto::Reader<proto::ServerHealth> health_reader(bus);
  proto::Partitions partitions;
  for (const std::string& environment : options.environments) partitions.push_back(proto::EnvironmentPartition(environment));
  if (partitions.empty()) partitions.push_back(proto::kEveryEnvironment);
  proto::Reader<proto::TourStatus> status_reader(bus, partitions);
  std::map<std::string, proto::ServerHealth> servers;
  std::map<std::pair<std::string, std::string>, proto::TourStatus> tours;
  const auto take_health = [&](std::chrono::milliseconds timeout) {
    std::vector<proto::ServerHealth> samples = health_reader.Take(timeout, 64);
    for (proto::ServerHealth& health : samples) servers[health.server_id] = std::move(health);
    return !samples.empty();
  };
  // Takes the statuses that came; true when one is of a tour not seen before.
  const auto take_statuses = [&](std::chrono::milliseconds timeout) {
    bool new_tour = false;
    for (proto::TourStatus& status : status_reader.Take(timeout, 256)) {
      auto [it, inserted] = tours.insert_or_assign({status.environment, status.tour}, std::move(status));
      new_tour |= inserted;
    }
    return new_tour;
  };
  if (!take_health(Milliseconds(options.server_timeout_s))) throw NoServerError(bus.options(), options.server_timeout_s);
  // The server has a status writer per environment it knows (its health lists them), which may match a
  // moment after its health writer.
  size_t known = 0;
  for (const auto& [id, health] : servers) {
    for (const std::string& environment : health.environments) {
      known += options.environments.empty() || std::find(options.environments.begin(), options.environments.end(),
                                                         environment) != options.environments.end();
    }
  }
  status_reader.WaitForWriters(static_cast<int>(known), Milliseconds(options.server_timeout_s));
  // Health samples come periodically, so only statuses of new tours extend the reading, never past the
  // timeout: a server busy with uploads updates its tours' statuses several times a second.
  const Clock::time_point give_up = Clock::now() + Milliseconds(options.server_timeout_s);
  Clock::time_point quiet_end = Clock::now() + Milliseconds(options.settle_s);
  while (Clock::now() < std::min(quiet_end, give_up)) {
    take_health(std::chrono::milliseconds(0));
    if (take_statuses(std::chrono::milliseconds(50))) quiet_end = Clock::now() + Milliseconds(options.settle_s);
  }
  ServerSnapshot snapshot;
  snapshot.alive_servers = health_reader.MatchedWriters();
  for (auto& [id, health] : servers) snapshot.servers.push_back(std::move(health));
  for (auto& [key, status] : tours) snapshot.tours.push_back(std::move(status));
  return snapshot;
}

}  // namespace smnet::client
