// A stand-in for smnet-server in the client tests: a thread with the server's readers and writers that
// takes chunks and commits as docs/protocol.md describes, answers with statuses and a change report, and
// can lose chunks, report CRC mismatches, answer busy, fail tours or stay silent on purpose.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "proto/bus.h"
#include "proto/messages.h"

namespace smnet::client::testing {

struct FakeServerBehaviour {
  // Chunk index -> how many of its first arrivals are lost (taken and ignored, no status).
  std::map<uint32_t, int> lose;
  // Chunk index -> how many of its next arrivals (after the lost ones) are answered with a CRC-mismatch
  // status, as the server does for a corrupted chunk, and dropped.
  std::map<uint32_t, int> corrupt;
  // The first this many commits with every chunk present are answered `busy`.
  int busy_commits = 0;
  // False: commits get no answer at all.
  bool answer_commits = true;
  // Non-empty: a tour whose chunks are all present fails with this reason.
  std::string fail_reason;
  // Publish the change report after the `done` status instead of before it (as the server does).
  bool report_after_done = false;
  // The report of a done tour: tour_a and its objects (environment and tour_b are the tour's).
  std::string tour_a;
  std::vector<proto::ObjectChange> objects;
};

class FakeServer {
 public:
  using QueryHandler = std::function<void(FakeServer&, const proto::ObjectQuery&)>;

  FakeServer(proto::Bus& bus, FakeServerBehaviour behaviour, QueryHandler on_query = {});
  ~FakeServer();

  // Publish on the server's writers; Reply may be called from the query handler only, the others from
  // the handler or (Health, Report before any upload) from the test's thread.
  void Status(const proto::TourStatus& status);
  void Report(const proto::ChangeReport& report);
  void Reply(const proto::ObjectQueryReply& reply);
  void Health(const proto::ServerHealth& health);

  // Every chunk index that arrived, in arrival order (lost and corrupted arrivals included).
  std::vector<uint32_t> Arrivals() const;
  // The chunks kept, by index.
  std::map<uint32_t, proto::TourChunk> Kept() const;
  // Every commit received, in order.
  std::vector<proto::TourCommit> Commits() const;
  // The report published for a done tour (environment empty until one is).
  proto::ChangeReport PublishedReport() const;

 private:
  void Run();
  void OnChunk(const proto::TourChunk& chunk);
  void OnCommit(const proto::TourCommit& commit);
  // Answers the pending commit: missing chunks, or (all present) busy, failed or done.
  void Answer();
  proto::TourStatus MakeStatus(proto::TourState state) const;

  // One environment's status and report writers, in its partition.
  struct EnvironmentWriters {
    EnvironmentWriters(proto::Bus& bus, const proto::Partitions& partitions) : status(bus, partitions), report(bus, partitions) {}
    proto::Writer<proto::TourStatus> status;
    proto::Writer<proto::ChangeReport> report;
  };
  // The writers of `environment`, made at its first message; call with writers_mutex_ held.
  EnvironmentWriters& WritersOf(const std::string& environment);

  FakeServerBehaviour behaviour_;
  QueryHandler on_query_;
  proto::Bus& bus_;
  proto::Reader<proto::TourChunk> chunks_;
  proto::Reader<proto::TourCommit> commits_;
  proto::Reader<proto::ObjectQuery> queries_;
  std::mutex writers_mutex_;
  std::map<std::string, std::unique_ptr<EnvironmentWriters>> environment_writers_;
  proto::Writer<proto::ObjectQueryReply> reply_writer_;
  proto::Writer<proto::ServerHealth> health_writer_;

  mutable std::mutex mutex_;
  std::string environment_;
  std::string tour_;
  // The upload of the latest chunk or commit, and whether its commit was accepted (statuses carry both).
  uint64_t upload_ = 0;
  bool accepted_ = false;
  std::vector<uint32_t> arrivals_;
  std::map<uint32_t, proto::TourChunk> kept_;
  std::vector<proto::TourCommit> commits_received_;
  bool commit_pending_ = false;
  proto::TourCommit pending_;
  int busy_answered_ = 0;
  bool finished_ = false;
  proto::ChangeReport report_;

  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace smnet::client::testing
