// The server end to end over loopback DDS, in one process: a ~2M-point tour of 24 x 18 m (a 3 x 3 grid
// of the seeded synthetic room, room after room as it is walked) is uploaded in 100k-point chunks, all at
// once or paced at 1M points per second as a device streams its walk, and the benchmark measures the
// upload (first chunk written to the commit accepted: transport, checks, decoding and fsynced storage, in
// MiB/s and points/s), the commit-to-report latency with the shipped detector and matcher
// (configs/server.yaml; the detector runs while the tour arrives), and the resident memory the process
// holds for the first environment (with the buffers every environment shares) and for each next one once idle.
// Run: ./build/bin/server_bench   (SMNET_SERVER_CONFIG overrides configs/server.yaml)
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "bench/process_memory.h"
#include "common/options.h"
#include "proto/bus.h"
#include "proto/tour_chunks.h"
#include "server/service/dds_front_end.h"
#include "server/service/service.h"
#include "tests/testing/dds_domain.h"
#include "tests/testing/synthetic.h"

namespace smnet::service {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

using bench::ResidentBytes;

struct Server {
  Server() : bus(Options()), outbox(bus) {
    const char* config = std::getenv("SMNET_SERVER_CONFIG");
    const OptionsNode root = OptionsNode::LoadFile(config ? config : "configs/server.yaml");
    LoadOptions(root.Child("service"), &options);
    options.data_dir = (fs::temp_directory_path() / ("smnet_server_bench_" + std::to_string(getpid()))).string();
    fs::remove_all(options.data_dir);
    service = std::make_unique<Service>(options, [this] { return MakeModelStages(options); }, &outbox);
    serving = std::thread([this] { ServeOnBus(bus, *service, options.health_period_s, stop); });
  }
  ~Server() {
    stop = true;
    serving.join();
    service.reset();
    fs::remove_all(options.data_dir);
  }
  static proto::BusOptions Options() {
    proto::BusOptions options;
    options.domain_id = smnet::testing::ClaimTestDomain();
    options.config_file = "configs/cyclonedds.xml";
    return options;
  }

  ServiceOptions options;
  proto::Bus bus;
  DdsOutbox outbox;
  std::unique_ptr<Service> service;
  std::atomic<bool> stop{false};
  std::thread serving;
};

// range(0): environments, each uploading one tour; range(1): 0 all chunks at once, 1 paced at 1M points/s.
void BM_UploadAndProcessTour(benchmark::State& state) {
  const int environments = static_cast<int>(state.range(0));
  const bool paced = state.range(1) == 1;
  state.SetLabel(paced ? "paced at 1M points/s" : "all at once");
  const PointCloud cloud = testing::MakeGridTourCloud(222222, 5);
  Server server;
  // Each environment's uploads go in its partition, as a client sends them.
  std::vector<std::unique_ptr<proto::Writer<proto::TourChunk>>> chunk_writers;
  std::vector<std::unique_ptr<proto::Writer<proto::TourCommit>>> commit_writers;
  for (int e = 0; e < environments; ++e) {
    const proto::Partitions partition{proto::EnvironmentPartition("bench" + std::to_string(e))};
    chunk_writers.push_back(std::make_unique<proto::Writer<proto::TourChunk>>(server.bus, partition));
    commit_writers.push_back(std::make_unique<proto::Writer<proto::TourCommit>>(server.bus, partition));
    chunk_writers.back()->WaitForReaders(1, std::chrono::seconds(10));
    commit_writers.back()->WaitForReaders(1, std::chrono::seconds(10));
  }
  proto::Reader<proto::TourStatus> statuses(server.bus, {proto::kEveryEnvironment});
  proto::Reader<proto::ChangeReport> reports(server.bus, {proto::kEveryEnvironment});
  const double resident_before = ResidentBytes();

  double upload_s = 0.0, latency_s = 0.0, bytes = 0.0;
  // Resident after the first environment's tour: what the next environments add to it is what each holds
  // once idle (the first also pays for the detector's and DDS's buffers, shared by all).
  double resident_after_first = -1.0;
  for (auto _ : state) {
    for (int e = 0; e < environments; ++e) {
      const std::string env = "bench" + std::to_string(e);
      const proto::EncodedTour tour = proto::EncodeTour(env, "a", cloud, proto::ChunkingOptions());
      for (const proto::TourChunk& chunk : tour.chunks) bytes += static_cast<double>(chunk.payload.size());
      const Clock::time_point start = Clock::now();
      double sent_points = 0.0;
      for (const proto::TourChunk& chunk : tour.chunks) {
        chunk_writers[e]->Write(chunk);
        sent_points = std::min<double>(static_cast<double>(cloud.size()),
                                       static_cast<double>(chunk.index + 1) * proto::ChunkingOptions().max_points_per_chunk);
        if (paced) std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(
                                                              std::chrono::duration<double>(sent_points / 1e6)));
      }
      const Clock::time_point committed = Clock::now();
      commit_writers[e]->Write(tour.commit);
      bool queued = false, reported = false;
      while (!reported) {
        for (const proto::TourStatus& s : statuses.Take(std::chrono::milliseconds(5), 256)) {
          if (s.environment != env) continue;
          if (!queued && s.state >= proto::TourState::kQueued) {
            queued = true;
            upload_s += std::chrono::duration<double>(Clock::now() - start).count();
          }
          if (s.state == proto::TourState::kFailed || s.state == proto::TourState::kBusy) {
            state.SkipWithError(("tour failed: " + s.reason).c_str());
            return;
          }
        }
        for (const proto::ChangeReport& r : reports.Take(std::chrono::milliseconds(0))) {
          if (r.environment == env) reported = true;
        }
      }
      latency_s += std::chrono::duration<double>(Clock::now() - committed).count();
      if (e == 0 && resident_after_first < 0.0) resident_after_first = ResidentBytes();
    }
  }
  const double tours = static_cast<double>(state.iterations()) * environments;
  state.counters["upload_MiB_per_s"] = bytes / (1 << 20) / upload_s;
  state.counters["upload_Mpoints_per_s"] = tours * static_cast<double>(cloud.size()) / 1e6 / upload_s;
  state.counters["commit_to_report_s"] = latency_s / tours;
  state.counters["points"] = static_cast<double>(cloud.size());
  state.counters["resident_MiB_first_env"] = (resident_after_first - resident_before) / (1 << 20);
  if (environments > 1) {
    state.counters["resident_MiB_per_idle_env"] =
        (ResidentBytes() - resident_after_first) / (1 << 20) / static_cast<double>(environments - 1);
  }
}
BENCHMARK(BM_UploadAndProcessTour)
    ->Args({1, 0})
    ->Args({1, 1})
    ->Args({4, 0})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

}  // namespace
}  // namespace smnet::service

BENCHMARK_MAIN();
