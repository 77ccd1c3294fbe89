#include "server/service/dds_front_end.h"

#include <chrono>
#include <mutex>
#include <thread>

#include <spdlog/spdlog.h>

namespace smnet::service {
namespace {

using std::chrono::milliseconds;

// Writes `message`, logging instead of throwing when DDS refuses it.
template <typename M>
void WriteOrLog(proto::Writer<M>& writer, const M& message, const char* what) {
  try {
    writer.Write(message);
  } catch (const std::exception& e) {
    spdlog::error("cannot publish the {}: {}", what, e.what());
  }
}

}  // namespace

struct DdsOutbox::Impl {
  explicit Impl(proto::Bus& bus) : status(bus), report(bus) {}
  std::mutex mutex;
  proto::Writer<proto::TourStatus> status;
  proto::Writer<proto::ChangeReport> report;
};

DdsOutbox::DdsOutbox(proto::Bus& bus) : impl_(std::make_unique<Impl>(bus)) {}
DdsOutbox::~DdsOutbox() = default;

void DdsOutbox::Status(const proto::TourStatus& status) {
  std::lock_guard<std::mutex> guard(impl_->mutex);
  WriteOrLog(impl_->status, status, "tour status");
}

void DdsOutbox::Report(const proto::ChangeReport& report) {
  std::lock_guard<std::mutex> guard(impl_->mutex);
  WriteOrLog(impl_->report, report, "change report");
}

void ServeOnBus(proto::Bus& bus, Service& service, double health_period_s, const std::atomic<bool>& stop,
                ServiceMetrics* metrics) {
  proto::Reader<proto::TourChunk> chunks(bus);
  proto::Reader<proto::TourCommit> commits(bus);
  proto::Reader<proto::ObjectQuery> queries(bus);
  proto::Writer<proto::ObjectQueryReply> replies(bus);
  proto::Writer<proto::ServerHealth> health(bus);

  std::thread intake([&] {
    // Chunks first, until none is waiting, so that a commit does not overtake the chunks sent before it.
    while (!stop) {
      milliseconds wait(20);
      for (std::vector<proto::TourChunk> batch; !(batch = chunks.Take(wait, 16)).empty(); wait = milliseconds(0)) {
        for (const proto::TourChunk& chunk : batch) {
          const auto start = std::chrono::steady_clock::now();
          service.OnChunk(chunk);
          if (metrics != nullptr) {
            metrics->ObserveChunk(chunk.payload.size(),
                                  std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
          }
        }
      }
      for (const proto::TourCommit& commit : commits.Take(milliseconds(0))) service.OnCommit(commit);
    }
  });
  std::thread answers([&] {
    while (!stop) {
      for (const proto::ObjectQuery& query : queries.Take(milliseconds(100))) {
        WriteOrLog(replies, service.OnQuery(query), "query reply");
      }
    }
  });

  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(health_period_s));
  auto next_health = std::chrono::steady_clock::now();
  while (!stop) {
    service.Tick();
    if (std::chrono::steady_clock::now() >= next_health) {
      WriteOrLog(health, service.Health(), "health sample");
      next_health += period;
    }
    std::this_thread::sleep_for(milliseconds(100));
  }
  intake.join();
  answers.join();
}

}  // namespace smnet::service
