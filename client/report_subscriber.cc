#include "client/report_subscriber.h"

#include <atomic>
#include <chrono>
#include <thread>

#include <spdlog/spdlog.h>

#include "client/bus_errors.h"
#include "common/error.h"
#include "common/ids.h"

namespace smnet::client {
namespace {

using Clock = std::chrono::steady_clock;

std::chrono::milliseconds Milliseconds(double seconds) {
  return std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000.0 + 0.5));
}

// The partition of `environment`'s reports, or every environment's for an empty name.
proto::Partitions ReportPartitions(const std::string& environment) {
  return {environment.empty() ? std::string(proto::kEveryEnvironment) : proto::EnvironmentPartition(environment)};
}

}  // namespace

void ReportSubscriberOptions::Check() const {
  if (!environment.empty() && !IsValidName(environment)) {
    throw OptionsError("ReportSubscriberOptions.environment = '" + environment +
                       "': must be empty or 1-64 characters of [A-Za-z0-9_.-], not starting with '.'");
  }
  CheckOptionRange("ReportSubscriberOptions", "server_timeout_s", server_timeout_s, 0.0, 3600.0);
}

void ReadOptions(const OptionsNode& node, ReportSubscriberOptions* options) {
  node.Get("environment", &options->environment);
  node.Get("server_timeout_s", &options->server_timeout_s);
}

struct ReportSubscriber::Impl {
  Impl(proto::Bus& bus, const ReportSubscriberOptions& o, Callback c)
      : options(o), callback(std::move(c)), reader(bus, ReportPartitions(o.environment)), health(bus) {}

  void Run() {
    while (!stop) {
      for (const proto::ChangeReport& report : reader.Take(std::chrono::milliseconds(100), 16)) {
        if (!options.environment.empty() && report.environment != options.environment) continue;
        try {
          callback(report);
        } catch (const std::exception& e) {
          spdlog::error("change report of {} (tour {}) dropped: the callback threw: {}", report.environment,
                        report.tour_b, e.what());
        }
      }
    }
  }

  const ReportSubscriberOptions options;
  const Callback callback;
  proto::Reader<proto::ChangeReport> reader;
  proto::Reader<proto::ServerHealth> health;
  std::atomic<bool> stop{false};
  std::thread thread;
};

ReportSubscriber::ReportSubscriber(proto::Bus& bus, const ReportSubscriberOptions& options, Callback callback) {
  options.Check();
  SMNET_CHECK_MSG(static_cast<bool>(callback), "ReportSubscriber needs a callback");
  impl_ = std::make_unique<Impl>(bus, options, std::move(callback));
  // The report writer of an environment appears with its first status, so this waits for a live server.
  if (options.server_timeout_s > 0.0 &&
      !impl_->health.WaitForWriters(1, Milliseconds(options.server_timeout_s))) {
    throw NoServerError(bus.options(), options.server_timeout_s);
  }
  impl_->thread = std::thread([this] { impl_->Run(); });
}

ReportSubscriber::~ReportSubscriber() {
  impl_->stop = true;
  impl_->thread.join();
}

std::optional<proto::ChangeReport> FetchLatestReport(proto::Bus& bus, const std::string& environment,
                                                     double server_timeout_s, double settle_s) {
  CheckName(environment, EnvIdTag::kWhat);
  proto::Reader<proto::ChangeReport> reader(bus, ReportPartitions(environment));
  proto::Reader<proto::ServerHealth> health(bus);
  if (!health.WaitForWriters(1, Milliseconds(server_timeout_s))) throw NoServerError(bus.options(), server_timeout_s);
  // A server that knows the environment has its report writer, which then matches and delivers.
  const Clock::time_point deadline = Clock::now() + Milliseconds(settle_s);
  reader.WaitForWriters(1, Milliseconds(settle_s));
  std::optional<proto::ChangeReport> latest;
  while (!latest && Clock::now() < deadline) {
    for (proto::ChangeReport& report : reader.Take(std::chrono::milliseconds(100), 16)) {
      if (report.environment == environment) latest = std::move(report);
    }
  }
  return latest;
}

}  // namespace smnet::client
