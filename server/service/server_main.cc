// smnet-server: the long-running service. Keeps every environment's tours, object maps and identities
// under its data directory, takes tour uploads on Cyclone DDS, detects and matches committed tours on
// worker threads and publishes tour statuses, change reports, query replies and its health
// (docs/protocol.md). SIGTERM or SIGINT stops it cleanly: a detection in flight is abandoned and
// resumed at the next start.
#include <algorithm>
#include <atomic>
#include <csignal>
#include <memory>
#include <vector>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "common/logging.h"
#include "common/options.h"
#include "proto/bus.h"
#include "server/service/dds_front_end.h"
#include "server/service/http_endpoint.h"
#include "server/service/metrics.h"
#include "server/service/service.h"
#include "server/service/viewer_routes.h"

namespace {

std::atomic<bool> g_stop{false};

void OnSignal(int) { g_stop = true; }

}  // namespace

int main(int argc, char** argv) {
  using namespace smnet;
  CLI::App app{"smnet-server: detects and matches uploaded tours and reports what changed"};
  std::string config = "configs/server.yaml";
  std::string data_dir;
  std::string dds_config;
  std::string log_level = "info";
  int domain = -1;
  int http_port = -1;
  std::string http_address;
  app.add_option("--config", config, "server options file (sections service and bus)")->check(CLI::ExistingFile);
  app.add_option("--data-dir", data_dir, "override service.data_dir");
  app.add_option("--domain", domain, "override bus.domain_id")->check(CLI::Range(0, 229));
  app.add_option("--dds-config", dds_config, "override bus.config_file (Cyclone DDS XML)")->check(CLI::ExistingFile);
  app.add_option("--http-port", http_port, "override http.port: serve /metrics and /health there (0: no HTTP)")
      ->check(CLI::Range(0, 65535));
  app.add_option("--http-address", http_address, "override http.address (127.0.0.1: loopback only; 0.0.0.0: every interface)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");
  CLI11_PARSE(app, argc, argv);

  return RunTool("smnet-server", log_level, [&] {
    const OptionsNode root = OptionsNode::LoadFile(config);
    service::ServiceOptions options;
    LoadOptions(root.Child("service"), &options);
    proto::BusOptions bus_options;
    LoadOptions(root.Child("bus"), &bus_options);
    service::HttpOptions http_options;
    service::ViewerOptions viewer_options;
    if (root.Has("http")) {
      const OptionsNode http_node = root.Child("http");
      if (http_node.Has("viewer")) LoadOptions(http_node.Child("viewer"), &viewer_options);
      LoadOptions(http_node, &http_options);
    }
    root.CheckNoUnknownKeys();
    if (http_port >= 0) http_options.port = http_port;
    if (!http_address.empty()) http_options.address = http_address;
    if (!data_dir.empty()) options.data_dir = data_dir;
    if (domain >= 0) bus_options.domain_id = domain;
    if (!dds_config.empty()) bus_options.config_file = dds_config;

    struct sigaction action = {};
    action.sa_handler = OnSignal;
    sigaction(SIGTERM, &action, nullptr);
    sigaction(SIGINT, &action, nullptr);

    proto::Bus bus(bus_options);
    service::DdsOutbox dds_outbox(bus);
    service::ServiceMetrics metrics;
    service::MetricsOutbox metrics_outbox(&dds_outbox, &metrics);
    // The viewer's points of every published report are decoded in the background, so a page does not wait.
    const bool viewer = http_options.port != 0 && viewer_options.enabled;
    std::unique_ptr<service::ViewerPoints> viewer_points;
    if (viewer) {
      viewer_points = std::make_unique<service::ViewerPoints>(options.data_dir, viewer_options.max_points,
                                                              viewer_options.cached_environments);
    }
    service::ViewerPointsOutbox viewer_outbox(&metrics_outbox, viewer_points.get());
    service::Outbox* outbox = viewer ? static_cast<service::Outbox*>(&viewer_outbox) : &metrics_outbox;
    service::Service service(options, [&] { return service::MakeModelStages(options); }, outbox);
    std::unique_ptr<service::HttpEndpoint> http;
    if (http_options.port != 0) {
      std::map<std::string, service::HttpHandler> routes;
      if (viewer) {
        routes = service::ViewerRoutes(service, options.data_dir, viewer_options, viewer_points.get());
        // The most recent reports first, as many as the cache keeps.
        std::vector<proto::ChangeReport> reports = service.LatestReports();
        std::sort(reports.begin(), reports.end(), [](const auto& a, const auto& b) { return a.stamp_ns > b.stamp_ns; });
        reports.resize(std::min(reports.size(), static_cast<size_t>(viewer_options.cached_environments)));
        for (const proto::ChangeReport& report : reports) viewer_points->Warm(report);
      }
      http = std::make_unique<service::HttpEndpoint>(
          http_options, [&] { return metrics.Exposition(service.Health()); }, [] { return !g_stop; }, std::move(routes));
    }
    spdlog::info("smnet-server {} serving {} on DDS domain {}", SMNET_VERSION, options.data_dir, bus_options.domain_id);
    service::ServeOnBus(bus, service, options.health_period_s, g_stop, &metrics);
    spdlog::info("stopping: finishing or checkpointing the tour in flight");
    http.reset();
    service.Stop();
    spdlog::info("stopped");
    return 0;
  });
}
