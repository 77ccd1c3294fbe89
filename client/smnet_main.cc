// smnet: the command line of the smnet client (docs/client.md). Uploads a tour to the smnet server and
// follows its processing, prints change reports as they come, asks where objects are, shows the servers
// and tours on the bus, and draws an environment's latest change report as a top-down PNG.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "client/bus_errors.h"
#include "common/draco_codec.h"
#include "client/change_picture.h"
#include "client/cli_output.h"
#include "client/query_client.h"
#include "client/report_subscriber.h"
#include "client/status_client.h"
#include "client/tour_source.h"
#include "client/tour_uploader.h"
#include "common/error.h"
#include "common/ids.h"
#include "common/logging.h"
#include "proto/bus.h"
#include "proto/message_json.h"

namespace {

using namespace smnet;
using namespace smnet::client;

std::atomic<bool> g_stop{false};

void OnSignal(int) { g_stop = true; }

void StopOnSignals() {
  struct sigaction action = {};
  action.sa_handler = OnSignal;
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
}

// The Cyclone DDS configuration used when --config is not given: the repository's configs/cyclonedds.xml
// when run from a checkout, else the one installed beside this program (PREFIX/share/smnet/).
std::string DefaultDdsConfig() {
  namespace fs = std::filesystem;
  const std::string checkout = "configs/cyclonedds.xml";
  std::error_code error;
  if (fs::is_regular_file(checkout, error)) return checkout;
  const fs::path installed = fs::read_symlink("/proc/self/exe", error).parent_path().parent_path() / "share/smnet/cyclonedds.xml";
  if (!error && fs::is_regular_file(installed, error)) return installed.string();
  return checkout;
}

// The options every command that talks to a server shares.
struct BusFlags {
  int domain = 0;
  std::string config = DefaultDdsConfig();
  double timeout_s = 10.0;
  std::string log_level = "info";

  proto::BusOptions Options() const {
    proto::BusOptions options;
    options.domain_id = domain;
    options.config_file = config;
    return options;
  }
};

void AddBusFlags(CLI::App* command, BusFlags* flags) {
  command->add_option("--domain", flags->domain, "DDS domain id, the server's bus.domain_id (default 0)")
      ->check(CLI::Range(0, 229));
  command->add_option("--config", flags->config,
                      "Cyclone DDS XML configuration, the server's bus.config_file (default configs/cyclonedds.xml, "
                      "else PREFIX/share/smnet/cyclonedds.xml of an installed smnet; \"\" for CYCLONEDDS_URI or "
                      "Cyclone's defaults)");
  command->add_option("--timeout", flags->timeout_s, "seconds to wait for the server before giving up (default 10)")
      ->check(CLI::Range(0.1, 3600.0));
  command->add_option("--log-level", flags->log_level, "trace, debug, info, warn, error, off (default info)");
}

std::string Millions(uint64_t points) {
  char text[32];
  if (points >= 1000000) {
    std::snprintf(text, sizeof(text), "%.2fM", points * 1e-6);
  } else if (points >= 1000) {
    std::snprintf(text, sizeof(text), "%.1fk", points * 1e-3);
  } else {
    std::snprintf(text, sizeof(text), "%llu", static_cast<unsigned long long>(points));
  }
  return text;
}

int Upload(const BusFlags& flags, const std::string& environment, const std::string& tour, const std::string& source_arg,
           double processing_timeout_s, bool keep_points, bool replace) {
  CheckName(environment, EnvIdTag::kWhat);
  CheckName(tour, TourIdTag::kWhat);
  // Bad input fails before anything waits for the server.
  const TourSource source = ResolveTourSource(source_arg);
  PointCloud cloud;
  if (!source.HasFrames()) cloud = ReadSourceCloud(source);

  TourUploaderOptions options;
  options.environment = environment;
  options.tour = tour;
  options.server_timeout_s = flags.timeout_s;
  options.processing_timeout_s = processing_timeout_s;
  options.replace = replace;
  // An episode's tour is already on the generator's 3 cm grid.
  options.voxelize_points = !keep_points && source.kind != TourSource::Kind::kEpisodeCloud;
  // The same cloud sent the same way is the same upload, so that running it again after the client died
  // continues it; frames get a random id per upload.
  if (!source.HasFrames()) {
    const auto bytes = [](const auto& values) {
      return std::make_pair(reinterpret_cast<const uint8_t*>(values.data()), values.size() * sizeof(values[0]));
    };
    const auto [positions, positions_size] = bytes(cloud.positions);
    const auto [colors, colors_size] = bytes(cloud.colors);
    const uint32_t how = Crc32(reinterpret_cast<const uint8_t*>(tour.data()), tour.size(), options.voxelize_points);
    options.upload_id = uint64_t{Crc32(positions, positions_size)} << 32 | Crc32(colors, colors_size, how);
    if (options.upload_id == 0) options.upload_id = 1;
  }
  ProgressDisplay display(isatty(STDERR_FILENO) == 1);
  const auto on_progress = [&](const UploadProgress& progress) {
    if (!progress.event.empty()) {
      display.End();
      spdlog::warn("{}", progress.event);
      return;
    }
    if (progress.phase != UploadProgress::Phase::kProcessing) return;
    const proto::TourStatus& status = progress.status;
    std::string detail;
    if (status.state == proto::TourState::kReceiving) {
      detail = std::to_string(status.chunks_received) + "/" + std::to_string(progress.chunks_sent) + " chunks at the server";
      if (!status.missing_chunks.empty()) detail += ", " + std::to_string(status.missing_chunks.size()) + " missing";
    } else {
      detail = status.reason;
    }
    if (progress.chunks_resent > 0) detail += " (" + std::to_string(progress.chunks_resent) + " chunks re-sent)";
    std::optional<double> fraction;
    if (status.state == proto::TourState::kReceiving && progress.chunks_sent > 0) {
      fraction = static_cast<double>(status.chunks_received) / progress.chunks_sent;
    } else if (status.state == proto::TourState::kDetecting || status.state == proto::TourState::kMatching) {
      fraction = status.progress;
    }
    display.Show(proto::TourStateName(status.state), fraction, detail);
  };

  proto::Bus bus(flags.Options());
  TourUploader uploader(bus, options, on_progress);
  spdlog::info("uploading {} as {}/{} on {}", source.description, environment, tour, DescribeBus(bus.options()));
  const auto show_upload = [&](double fraction) {
    display.Show("upload", fraction,
                 Millions(uploader.points_kept()) + " points kept, " + std::to_string(uploader.chunks_sent()) +
                     " chunks sent");
  };
  if (source.HasFrames()) {
    for (size_t i = 0; i < source.frames.size(); ++i) {
      const FrameFiles& files = source.frames[i];
      uploader.AddFrame(ReadFrame(source, files), source.camera, files.world_from_camera);
      show_upload(static_cast<double>(i + 1) / source.frames.size());
    }
  } else {
    uploader.AddViews(source.Views());
    // Fed in slices, as a device streams its points, so the bar moves with the chunks.
    constexpr size_t kSlice = 50000;
    PointCloud slice;
    for (size_t begin = 0; begin < cloud.size(); begin += kSlice) {
      const size_t end = std::min(cloud.size(), begin + kSlice);
      slice.positions.assign(cloud.positions.begin() + begin, cloud.positions.begin() + end);
      if (cloud.HasColors()) slice.colors.assign(cloud.colors.begin() + begin, cloud.colors.begin() + end);
      uploader.AddPoints(slice);
      show_upload(static_cast<double>(end) / cloud.size());
    }
  }
  const UploadResult result = uploader.Finish();
  display.End();
  const std::string name = environment + "/" + tour;
  if (result.state != proto::TourState::kDone) throw Error(name + " failed: " + result.reason);
  spdlog::info("{}: done; {} chunks, {} points sent{}", name, result.chunk_count, result.point_count,
               result.chunks_resent > 0 ? ", " + std::to_string(result.chunks_resent) + " chunks re-sent" : "");
  if (result.report) {
    std::cout << FormatReport(*result.report) << std::flush;
  } else {
    spdlog::warn("{}: {}", name, result.reason);
  }
  return 0;
}

int Watch(const BusFlags& flags, const std::string& environment, bool as_json, int count) {
  CheckName(environment, EnvIdTag::kWhat);
  StopOnSignals();
  proto::Bus bus(flags.Options());
  std::mutex mutex;
  std::condition_variable arrived;
  std::deque<proto::ChangeReport> queue;
  ReportSubscriberOptions options;
  options.environment = environment;
  options.server_timeout_s = flags.timeout_s;
  ReportSubscriber subscriber(bus, options, [&](const proto::ChangeReport& report) {
    std::lock_guard<std::mutex> guard(mutex);
    queue.push_back(report);
    arrived.notify_one();
  });
  spdlog::info("watching the change reports of {} on {}{}", environment, DescribeBus(bus.options()),
               count > 0 ? " until " + std::to_string(count) + " have come" : " (Ctrl-C stops)");
  int printed = 0;
  while (!g_stop && (count == 0 || printed < count)) {
    std::unique_lock<std::mutex> lock(mutex);
    arrived.wait_for(lock, std::chrono::milliseconds(200), [&] { return !queue.empty(); });
    while (!queue.empty() && (count == 0 || printed < count)) {
      const proto::ChangeReport report = std::move(queue.front());
      queue.pop_front();
      std::cout << (as_json ? proto::ChangeReportToJson(report, -1) + "\n" : FormatReport(report) + "\n") << std::flush;
      ++printed;
    }
  }
  return 0;
}

int Query(const BusFlags& flags, const std::string& environment, const std::string& label,
          const std::optional<uint64_t>& uid, const std::string& since, const std::string& client_id,
          bool as_json) {
  CheckName(environment, EnvIdTag::kWhat);
  const int given = (label.empty() ? 0 : 1) + (uid ? 1 : 0) + (since.empty() ? 0 : 1);
  if (given != 1) throw InputError("smnet query: give exactly one of LABEL, --uid N or --since TOUR");
  const proto::ObjectQuery query = !label.empty() ? LabelQuery(environment, label)
                                   : uid          ? UidQuery(environment, *uid)
                                                  : ChangesSinceQuery(environment, since);
  proto::Bus bus(flags.Options());
  QueryClientOptions options;
  options.server_timeout_s = flags.timeout_s;
  options.client_id = client_id;
  options.Check();
  QueryClient client(bus, options);
  const proto::ObjectQueryReply reply =
      client.Query(query, std::chrono::milliseconds(static_cast<int64_t>(flags.timeout_s * 1000.0)));
  if (!reply.ok) throw Error(reply.error);
  std::cout << (as_json ? proto::QueryReplyToJson(reply) + "\n" : FormatLocations(reply)) << std::flush;
  return 0;
}

int Status(const BusFlags& flags, const std::vector<std::string>& environments, bool as_json) {
  StatusReadOptions options;
  options.environments = environments;
  options.server_timeout_s = flags.timeout_s;
  options.Check();
  proto::Bus bus(flags.Options());
  const ServerSnapshot snapshot = ReadServerSnapshot(bus, options);
  std::cout << (as_json ? SnapshotToJson(snapshot) + "\n" : FormatSnapshot(snapshot)) << std::flush;
  return 0;
}

int Report(const BusFlags& flags, const std::string& environment, const std::string& png,
           const std::string& points_arg, double pixels_per_metre) {
  CheckName(environment, EnvIdTag::kWhat);
  ChangePictureOptions picture;
  picture.pixels_per_metre = pixels_per_metre;
  picture.Check();
  std::optional<TourSource> source;
  if (!points_arg.empty()) source = ResolveTourSource(points_arg);
  proto::Bus bus(flags.Options());
  const std::optional<proto::ChangeReport> report = FetchLatestReport(bus, environment, flags.timeout_s);
  if (!report) {
    throw Error("no change report of environment '" + environment + "' on " + DescribeBus(bus.options()) +
                ": the server has no done tour of it (an unknown environment, or its first tour is not done yet)");
  }
  PointCloud points;
  if (source) {
    spdlog::info("drawing the report over {} (it should be tour {}, the report's frame)", source->description,
                 report->tour_b);
    points = LoadSourcePoints(*source, TourUploaderOptions().voxel_grid, TourUploaderOptions().max_height_above_camera);
  }
  const ChangePicture drawn = DrawChangePicture(*report, points, picture);
  WriteRgbPng(png, drawn.image);
  std::cout << FormatReport(*report) << std::flush;
  spdlog::info("wrote {} ({}x{} pixels, {:.1f} pixels per metre)", png, drawn.image.width, drawn.image.height,
               drawn.pixels_per_metre);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"smnet: upload tours to the smnet server, follow its change reports and ask where objects are"};
  app.require_subcommand(1);
  BusFlags flags;

  CLI::App* upload = app.add_subcommand("upload", "upload a tour and wait for its change report");
  std::string environment, tour, source;
  double processing_timeout_s = 3600.0;
  bool keep_points = false, replace = false;
  upload->add_option("ENV", environment, "environment name")->required();
  upload->add_option("TOUR", tour, "tour name, unique in the environment")->required();
  upload->add_option("SOURCE", source,
                     "file.ply, file.pcd, file.drc, EPISODE_DIR/a or EPISODE_DIR/b, or a folder of frames.json, a TUM "
                     "RGB-D sequence or a ScanNet export (docs/client.md)")
      ->required();
  upload->add_option("--processing-timeout", processing_timeout_s,
                     "seconds to wait for the server to finish the tour (default 3600)")
      ->check(CLI::Range(1.0, 7.0 * 86400.0));
  upload->add_flag("--keep-points", keep_points,
                   "send a .ply, .pcd or .drc cloud as it is, without the 3 cm voxel grid (a cloud already on a grid)");
  upload->add_flag("--replace", replace,
                   "replace the tour of this name, which must be the environment's latest, with this content");
  AddBusFlags(upload, &flags);

  CLI::App* watch = app.add_subcommand("watch", "print each change report of an environment as it comes");
  bool as_json = false;
  int count = 0;
  watch->add_option("ENV", environment, "environment name")->required();
  watch->add_flag("--json", as_json, "one smnet.change_report JSON document per line");
  watch->add_option("--count", count, "stop after this many reports (default 0: until Ctrl-C)")
      ->check(CLI::Range(0, 1000000));
  AddBusFlags(watch, &flags);

  CLI::App* query = app.add_subcommand("query", "where objects of a label are and were, one object, or what changed");
  std::string label, since;
  uint64_t uid = 0;
  query->add_option("ENV", environment, "environment name")->required();
  query->add_option("LABEL", label, "every object of this label");
  CLI::Option* uid_option = query->add_option("--uid", uid, "the object with this uid");
  query->add_option("--since", since, "every object that changed in a tour after this one");
  std::string client_id;
  query->add_option("--client", client_id,
                    "this client's name, where the reply comes (under DDS Security: the name its permissions were made "
                    "for; default smnet-<host>-<pid>-<n>)");
  query->add_flag("--json", as_json, "the reply as smnet.query_reply JSON");
  AddBusFlags(query, &flags);

  CLI::App* status = app.add_subcommand("status", "the servers alive and every tour's state");
  std::vector<std::string> status_environments;
  status->add_option("ENV", status_environments,
                     "only the tours of these environments (default every one, which DDS Security grants only to a "
                     "client allowed to read every environment)");
  status->add_flag("--json", as_json, "as smnet.status JSON");
  AddBusFlags(status, &flags);

  CLI::App* report = app.add_subcommand("report", "draw an environment's latest change report as a top-down PNG");
  std::string png, points;
  double pixels_per_metre = ChangePictureOptions().pixels_per_metre;
  report->add_option("ENV", environment, "environment name")->required();
  report->add_option("--png", png, "the picture to write")->required();
  report->add_option("--points", points, "draw over the points of this SOURCE (as for upload; the report's tour_b)");
  report->add_option("--pixels-per-metre", pixels_per_metre, "picture scale (default 30)");
  AddBusFlags(report, &flags);

  CLI11_PARSE(app, argc, argv);
  return RunTool("smnet", flags.log_level, [&] {
    if (upload->parsed()) return Upload(flags, environment, tour, source, processing_timeout_s, keep_points, replace);
    if (watch->parsed()) return Watch(flags, environment, as_json, count);
    if (query->parsed()) {
      const std::optional<uint64_t> wanted = uid_option->count() > 0 ? std::optional<uint64_t>(uid) : std::nullopt;
      return Query(flags, environment, label, wanted, since, client_id, as_json);
    }
    if (status->parsed()) return Status(flags, status_environments, as_json);
    return Report(flags, environment, png, points, pixels_per_metre);
  });
}
