#include "server/service/dds_front_end.h"

#include <chrono>
#include <list>
#include <map>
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

// Logs a refused sample: the first of each second in full, the rest of that second as a count, so that a
// flood of refused samples cannot flood the log.
class RefusalLog {
 public:
  void Refuse(const std::string& what) {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_logged_ < std::chrono::seconds(1)) {
      ++suppressed_;
      return;
    }
    if (suppressed_ > 0) spdlog::warn("refused {} more sample(s) in the last second", suppressed_);
    spdlog::warn("refused {}", what);
    suppressed_ = 0;
    last_logged_ = now;
  }

 private:
  std::chrono::steady_clock::time_point last_logged_{};
  int64_t suppressed_ = 0;
};

// True when the message's writer is in the partition of the environment it names; otherwise logs why not.
template <typename M>
bool FromItsEnvironment(const proto::Received<M>& received, const char* what, const std::string& tour,
                        RefusalLog& log) {
  const std::string& environment = received.message.environment;
  if (proto::HasPartition(received.writer_partitions, proto::EnvironmentPartition(environment))) return true;
  log.Refuse(std::string(what) + " of environment '" + environment + "'" + tour + " from a writer in " +
             proto::DescribePartitions(received.writer_partitions) + ": only a writer in partition " +
             proto::EnvironmentPartition(environment) + " may send it");
  return false;
}

// The reply writers of the clients that asked most recently, each in its client's partition: a reply
// reaches only the client that asked.
class ReplyWriters {
 public:
  explicit ReplyWriters(proto::Bus& bus) : bus_(bus) {}

  // Sends `reply` to its client, creating the client's writer (and waiting up to kMatchWait for the
  // client's reader, since a reply is not kept for readers that match later) on its first query.
  void Send(const proto::ObjectQueryReply& reply) {
    auto found = index_.find(reply.client);
    if (found == index_.end()) {
      if (writers_.size() >= kMaxClients) {
        index_.erase(writers_.back().first);
        writers_.pop_back();
      }
      try {
        writers_.emplace_front(reply.client, std::make_unique<proto::Writer<proto::ObjectQueryReply>>(
                                                 bus_, proto::Partitions{proto::ClientPartition(reply.client)}));
      } catch (const std::exception& e) {
        spdlog::error("cannot answer client '{}': {}", reply.client, e.what());
        return;
      }
      writers_.front().second->WaitForReaders(1, kMatchWait);
      found = index_.emplace(reply.client, writers_.begin()).first;
    } else if (found->second != writers_.begin()) {
      writers_.splice(writers_.begin(), writers_, found->second);
    }
    WriteOrLog(*writers_.front().second, reply, "query reply");
  }

 private:
  static constexpr size_t kMaxClients = 256;
  static constexpr std::chrono::milliseconds kMatchWait{2000};
  using Entry = std::pair<std::string, std::unique_ptr<proto::Writer<proto::ObjectQueryReply>>>;
  proto::Bus& bus_;
  std::list<Entry> writers_;  // Most recently used first.
  std::map<std::string, std::list<Entry>::iterator> index_;
};

}  // namespace

// One status writer and one report writer per environment, in its partition, made at its first message
// and kept: they are TRANSIENT_LOCAL, so each holds its environment's latest samples for late readers.
struct DdsOutbox::Impl {
  struct Writers {
    explicit Writers(proto::Bus& bus, const proto::Partitions& partitions) : status(bus, partitions), report(bus, partitions) {}
    proto::Writer<proto::TourStatus> status;
    proto::Writer<proto::ChangeReport> report;
  };
  explicit Impl(proto::Bus& b) : bus(b) {}

  // The environment's writers; null (logged) when DDS refuses them.
  Writers* Of(const std::string& environment) {
    auto found = writers.find(environment);
    if (found != writers.end()) return found->second.get();
    try {
      auto made = std::make_unique<Writers>(bus, proto::Partitions{proto::EnvironmentPartition(environment)});
      return writers.emplace(environment, std::move(made)).first->second.get();
    } catch (const std::exception& e) {
      spdlog::error("cannot publish to environment '{}': {}", environment, e.what());
      return nullptr;
    }
  }

  proto::Bus& bus;
  mutable std::mutex mutex;
  std::map<std::string, std::unique_ptr<Writers>> writers;
};

DdsOutbox::DdsOutbox(proto::Bus& bus) : impl_(std::make_unique<Impl>(bus)) {}
DdsOutbox::~DdsOutbox() = default;

void DdsOutbox::Status(const proto::TourStatus& status) {
  std::lock_guard<std::mutex> guard(impl_->mutex);
  if (Impl::Writers* writers = impl_->Of(status.environment)) WriteOrLog(writers->status, status, "tour status");
}

void DdsOutbox::Report(const proto::ChangeReport& report) {
  std::lock_guard<std::mutex> guard(impl_->mutex);
  if (Impl::Writers* writers = impl_->Of(report.environment)) WriteOrLog(writers->report, report, "change report");
}

void DdsOutbox::Forget(const std::string& environment) {
  std::lock_guard<std::mutex> guard(impl_->mutex);
  impl_->writers.erase(environment);
}

size_t DdsOutbox::EnvironmentsWithWriters() const {
  std::lock_guard<std::mutex> guard(impl_->mutex);
  return impl_->writers.size();
}

void ServeOnBus(proto::Bus& bus, Service& service, double health_period_s, const std::atomic<bool>& stop,
                ServiceMetrics* metrics) {
  const proto::Partitions every_environment{proto::kEveryEnvironment};
  proto::Reader<proto::TourChunk> chunks(bus, every_environment);
  proto::Reader<proto::TourCommit> commits(bus, every_environment);
  proto::Reader<proto::ObjectQuery> queries(bus, every_environment);
  proto::Writer<proto::ServerHealth> health(bus);

  std::thread intake([&] {
    RefusalLog refusals;
    // Chunks first, until none is waiting, so that a commit does not overtake the chunks sent before it.
    while (!stop) {
      milliseconds wait(20);
      for (std::vector<proto::Received<proto::TourChunk>> batch; !(batch = chunks.TakeReceived(wait, 16)).empty();
           wait = milliseconds(0)) {
        for (const proto::Received<proto::TourChunk>& received : batch) {
          const proto::TourChunk& chunk = received.message;
          if (!FromItsEnvironment(received, "a TourChunk", " tour '" + chunk.tour + "'", refusals)) continue;
          const auto start = std::chrono::steady_clock::now();
          service.OnChunk(chunk);
          if (metrics != nullptr) {
            metrics->ObserveChunk(chunk.payload.size(),
                                  std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
          }
        }
      }
      for (const proto::Received<proto::TourCommit>& received : commits.TakeReceived(milliseconds(0))) {
        if (FromItsEnvironment(received, "a TourCommit", " tour '" + received.message.tour + "'", refusals)) {
          service.OnCommit(received.message);
        }
      }
    }
  });
  std::thread answers([&] {
    RefusalLog refusals;
    ReplyWriters replies(bus);
    while (!stop) {
      for (const proto::Received<proto::ObjectQuery>& received : queries.TakeReceived(milliseconds(100))) {
        const proto::ObjectQuery& query = received.message;
        if (!FromItsEnvironment(received, "an ObjectQuery", " of client '" + query.client + "'", refusals)) continue;
        if (!proto::HasPartition(received.writer_partitions, proto::ClientPartition(query.client))) {
          refusals.Refuse("an ObjectQuery of client '" + query.client + "' from a writer in " +
                          proto::DescribePartitions(received.writer_partitions) + ": its writer must be in partition " +
                          proto::ClientPartition(query.client) + ", where the reply goes");
          continue;
        }
        replies.Send(service.OnQuery(query));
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
