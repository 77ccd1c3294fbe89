#include "tests/client/fake_server.h"

#include <chrono>

#include "common/draco_codec.h"
#include "proto/tour_chunks.h"

namespace smnet::client::testing {

using std::chrono::milliseconds;

FakeServer::FakeServer(proto::Bus& bus, FakeServerBehaviour behaviour, QueryHandler on_query)
    : behaviour_(std::move(behaviour)),
      on_query_(std::move(on_query)),
      bus_(bus),
      chunks_(bus, {proto::kEveryEnvironment}),
      commits_(bus, {proto::kEveryEnvironment}),
      queries_(bus, {proto::kEveryEnvironment}),
      // A pattern writer reaches every client's reader of its own partition; statuses and reports need a
      // writer per environment, as the server makes them, since a pattern does not match the pattern
      // reader ("env.*") of `smnet status`.
      reply_writer_(bus, {"client.*"}),
      health_writer_(bus) {
  thread_ = std::thread([this] { Run(); });
}

FakeServer::~FakeServer() {
  stop_ = true;
  thread_.join();
}

FakeServer::EnvironmentWriters& FakeServer::WritersOf(const std::string& environment) {
  std::unique_ptr<EnvironmentWriters>& writers = environment_writers_[environment];
  if (writers == nullptr) {
    writers = std::make_unique<EnvironmentWriters>(bus_, proto::Partitions{proto::EnvironmentPartition(environment)});
  }
  return *writers;
}

void FakeServer::Status(const proto::TourStatus& status) {
  std::lock_guard<std::mutex> guard(writers_mutex_);
  WritersOf(status.environment).status.Write(status);
}

void FakeServer::Report(const proto::ChangeReport& report) {
  std::lock_guard<std::mutex> guard(writers_mutex_);
  WritersOf(report.environment).report.Write(report);
}
void FakeServer::Reply(const proto::ObjectQueryReply& reply) { reply_writer_.Write(reply); }
void FakeServer::Health(const proto::ServerHealth& health) { health_writer_.Write(health); }

std::vector<uint32_t> FakeServer::Arrivals() const {
  std::lock_guard<std::mutex> guard(mutex_);
  return arrivals_;
}

std::map<uint32_t, proto::TourChunk> FakeServer::Kept() const {
  std::lock_guard<std::mutex> guard(mutex_);
  return kept_;
}

std::vector<proto::TourCommit> FakeServer::Commits() const {
  std::lock_guard<std::mutex> guard(mutex_);
  return commits_received_;
}

proto::ChangeReport FakeServer::PublishedReport() const {
  std::lock_guard<std::mutex> guard(mutex_);
  return report_;
}

void FakeServer::Run() {
  while (!stop_) {
    for (const proto::TourChunk& chunk : chunks_.Take(milliseconds(20), 64)) OnChunk(chunk);
    for (const proto::TourCommit& commit : commits_.Take(milliseconds(0))) OnCommit(commit);
    for (const proto::ObjectQuery& query : queries_.Take(milliseconds(0))) {
      if (on_query_) on_query_(*this, query);
    }
  }
}

proto::TourStatus FakeServer::MakeStatus(proto::TourState state) const {
  proto::TourStatus status;
  status.environment = environment_;
  status.tour = tour_;
  status.state = state;
  status.chunks_received = static_cast<uint32_t>(kept_.size());
  status.stamp_ns = proto::NowNs();
  status.upload = upload_;
  if (accepted_) {
    status.committed_points = pending_.point_count;
    status.committed_checksum = pending_.checksum;
  }
  return status;
}

void FakeServer::OnChunk(const proto::TourChunk& chunk) {
  std::unique_lock<std::mutex> lock(mutex_);
  environment_ = chunk.environment;
  tour_ = chunk.tour;
  upload_ = chunk.upload;
  arrivals_.push_back(chunk.index);
  if (finished_) return;
  if (behaviour_.lose[chunk.index] > 0) {
    --behaviour_.lose[chunk.index];
    return;
  }
  if (behaviour_.corrupt[chunk.index] > 0) {
    --behaviour_.corrupt[chunk.index];
    proto::TourStatus status = MakeStatus(proto::TourState::kReceiving);
    status.reason = environment_ + "/" + tour_ + " chunk " + std::to_string(chunk.index) +
                    " dropped: CRC mismatch (sent 0x1, computed 0x2); send it again";
    if (commit_pending_) {
      for (uint32_t i = 0; i < pending_.chunk_count; ++i) {
        if (!kept_.count(i)) status.missing_chunks.push_back(i);
      }
    }
    lock.unlock();
    Status(status);
    return;
  }
  kept_[chunk.index] = chunk;
  if (commit_pending_) {
    Answer();
    return;
  }
  const proto::TourStatus status = MakeStatus(proto::TourState::kReceiving);
  lock.unlock();
  Status(status);
}

void FakeServer::OnCommit(const proto::TourCommit& commit) {
  std::lock_guard<std::mutex> guard(mutex_);
  environment_ = commit.environment;
  tour_ = commit.tour;
  upload_ = commit.upload;
  commits_received_.push_back(commit);
  if (!behaviour_.answer_commits) return;
  commit_pending_ = true;
  pending_ = commit;
  Answer();
}

// Called with mutex_ held; the writers are only used from this thread, so writing under the lock is fine.
void FakeServer::Answer() {
  proto::TourStatus status = MakeStatus(proto::TourState::kReceiving);
  for (uint32_t i = 0; i < pending_.chunk_count; ++i) {
    if (!kept_.count(i)) status.missing_chunks.push_back(i);
  }
  if (!status.missing_chunks.empty()) {
    status.reason = "waiting for " + std::to_string(status.missing_chunks.size()) + " missing chunks";
    Status(status);
    return;
  }
  commit_pending_ = false;
  if (busy_answered_ < behaviour_.busy_commits) {
    ++busy_answered_;
    status.state = proto::TourState::kBusy;
    status.reason = "1 tours are queued or in progress (queue_capacity 1); commit again later";
    Status(status);
    return;
  }
  std::vector<proto::TourChunk> in_order;
  uint64_t points = 0;
  for (const auto& [index, chunk] : kept_) {
    in_order.push_back(chunk);
    points += PeekFrame(chunk.payload.data(), chunk.payload.size(), DecodeLimits(), "chunk").num_points;
  }
  finished_ = true;
  if (!behaviour_.fail_reason.empty() || points != pending_.point_count ||
      proto::ChunksChecksum(in_order) != pending_.checksum) {
    status.state = proto::TourState::kFailed;
    status.reason = !behaviour_.fail_reason.empty() ? behaviour_.fail_reason : "point count or checksum mismatch";
    Status(status);
    return;
  }
  accepted_ = true;
  Status(MakeStatus(proto::TourState::kQueued));
  proto::TourStatus detecting = MakeStatus(proto::TourState::kDetecting);
  detecting.progress = 0.5f;
  Status(detecting);
  report_.environment = environment_;
  report_.tour_a = behaviour_.tour_a;
  report_.tour_b = tour_;
  report_.aligned = !behaviour_.tour_a.empty();
  report_.objects = behaviour_.objects;
  report_.stamp_ns = proto::NowNs();
  if (!behaviour_.report_after_done) Report(report_);
  Status(MakeStatus(proto::TourState::kDone));
  if (behaviour_.report_after_done) {
    std::this_thread::sleep_for(milliseconds(200));
    Report(report_);
  }
}

}  // namespace smnet::client::testing
