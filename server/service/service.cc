#include "server/service/service.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include <spdlog/spdlog.h>
#include <zlib.h>

#include "common/draco_codec.h"
#include "common/error.h"
#include "common/ids.h"
#include "server/service/object_history.h"
#include "server/service/tour_store.h"

namespace smnet::service {
namespace {

using Clock = std::chrono::steady_clock;
using proto::TourState;

// Thrown from the detection progress callback to abandon a tour when the service stops.
struct Cancelled {};

struct ChunkRecord {
  uint32_t crc32 = 0;
  uint64_t bytes = 0;
  uint64_t points = 0;
};

struct Tour {
  TourState state = TourState::kReceiving;
  float progress = 0.0f;
  std::string reason;
  std::map<uint32_t, ChunkRecord> chunks;
  // The points of chunks[i] as intake decoded them, kept (within held_decoded_points) until the tour is
  // processed so that detection does not decode them again; a chunk missing here is decoded from disk.
  std::map<uint32_t, std::shared_ptr<const PointCloud>> decoded;
  // Detects the tour while its chunks arrive (ServiceOptions::stream_detection): started with its first
  // chunk, dropped when a chunk is not held decoded; `stream_ready` while RunReady may have work.
  std::shared_ptr<TourStream> stream;
  bool stream_ready = false;
  // Chunks dropped for a CRC mismatch and not received intact since.
  std::set<uint32_t> dropped;
  // A commit received but not accepted yet: it waits for missing chunks until `deadline`.
  std::optional<proto::TourCommit> pending_commit;
  Clock::time_point deadline;
  std::optional<StoredCommit> commit;
  // The upload the tour belongs to: its first stored chunk's (or its commit's, when that came first), and
  // when that upload last sent a chunk or a commit, or the tour failed.
  std::optional<uint64_t> upload;
  Clock::time_point last_heard;
  // Whether the server ever accepted a commit of the tour (also when it failed since): only a tour that was
  // never accepted is forgotten once abandoned (limits.abandoned_upload_s).
  bool accepted = false;
  bool has_detections = false;
  // Status throttling: when the last one went out, and whether a newer one is held back.
  Clock::time_point last_status;
  bool status_held = false;
};

struct Environment {
  std::map<std::string, Tour> tours;
  // Committed tours not yet done or failed, in order; while `running`, the head is being processed.
  std::deque<std::string> queue;
  bool running = false;
  int64_t last_order = 0;
  // Bytes the environment keeps in the data directory: its files at start, then its chunks as they come and go.
  int64_t stored_bytes = 0;
  // The reference: the latest done tour that aligned with the one before it (Complete says when an
  // unaligned tour takes its place), its map with uids and the transform from its frame to the environment
  // frame (the first done tour's). The next tour is matched against it and queries answer in its frame.
  std::optional<ObjectMap> latest_map;
  Yaw3d env_from_latest;
  std::optional<proto::ChangeReport> latest_report;
  // Done tours in order; the report of done_tours[k] is report k + 1 of `history`.
  std::vector<std::string> done_tours;
  ObjectHistory history;
  // The largest uid of the environment's superseded tours: new objects get uids above it.
  uint64_t uid_floor = 0;

  // The largest uid given out so far, superseded tours included.
  uint64_t max_uid() const { return std::max(history.max_uid(), uid_floor); }
};

// Whether a chunk or commit of `upload` asks to replace `tour`, a committed tour of another upload.
bool AsksToReplace(const Tour& tour, bool replace, uint64_t upload) {
  return replace && tour.commit && tour.state != TourState::kFailed && upload != tour.commit->commit.upload;
}

std::string JoinIndices(const std::vector<uint32_t>& indices, size_t max_listed) {
  std::ostringstream out;
  for (size_t i = 0; i < indices.size() && i < max_listed; ++i) out << (i ? ", " : "") << indices[i];
  if (indices.size() > max_listed) out << ", ... (" << indices.size() << " in all)";
  return out.str();
}

// The reason of a status that refuses a message of `upload` (docs/protocol.md, "One name, one content").
std::string Refusal(uint64_t upload, const std::string& why) { return proto::RefusalPrefix(upload) + why; }

double SecondsSince(Clock::time_point then) { return std::chrono::duration<double>(Clock::now() - then).count(); }

}  // namespace

struct Service::Impl {
  ServiceOptions options;
  Outbox* outbox;
  TourStore store;
  std::vector<std::unique_ptr<TourStages>> stages;
  std::vector<std::string> class_names;
  std::vector<std::string> model_versions;
  uint64_t started_ns = proto::NowNs();

  // Points held in Tour::decoded over all tours; each held chunk gives its count back when it is released.
  std::shared_ptr<std::atomic<int64_t>> held_points = std::make_shared<std::atomic<int64_t>>(0);

  mutable std::mutex mutex;
  mutable std::condition_variable work_changed;
  std::map<std::string, Environment> environments;
  // The environment whose tour a worker took last: the next job goes to the environments after it in turn.
  std::string last_served;
  bool stopping = false;
  std::vector<std::thread> workers;

  // Messages gathered under the lock and sent after it is released.
  struct Pending {
    std::vector<proto::TourStatus> statuses;
    std::vector<proto::ChangeReport> reports;
    // Environments forgotten since (ForgetAbandoned), whose samples the outbox may drop.
    std::vector<std::string> forgotten;
  };

  Impl(const ServiceOptions& o, Outbox* box) : options(o), outbox(box), store(o.data_dir) {}

  // Committed tours not yet done or failed: every environment's queue holds them until they end.
  int ActiveTours() const {
    size_t active = 0;
    for (const auto& [name, env] : environments) active += env.queue.size();
    return static_cast<int>(active);
  }

  void Send(Pending& pending) {
    for (const proto::TourStatus& s : pending.statuses) outbox->Status(s);
    for (const proto::ChangeReport& r : pending.reports) outbox->Report(r);
    for (const std::string& environment : pending.forgotten) outbox->Forget(environment);
    pending = {};
  }

  proto::TourStatus MakeStatus(const std::string& env, const std::string& name, Tour& tour) const {
    proto::TourStatus status;
    status.environment = env;
    status.tour = name;
    status.state = tour.state;
    status.progress = tour.progress;
    status.chunks_received = tour.commit ? tour.commit->commit.chunk_count : static_cast<uint32_t>(tour.chunks.size());
    status.reason = tour.reason;
    if (tour.commit) {
      status.upload = tour.commit->commit.upload;
      status.committed_points = tour.commit->commit.point_count;
      status.committed_checksum = tour.commit->commit.checksum;
    } else {
      status.upload = tour.upload.value_or(0);
    }
    if (tour.pending_commit) {
      for (uint32_t i = 0; i < tour.pending_commit->chunk_count && status.missing_chunks.size() < proto::kMaxListedMissing; ++i) {
        if (!tour.chunks.count(i)) status.missing_chunks.push_back(i);
      }
    } else if (tour.state == TourState::kReceiving) {
      for (uint32_t i : tour.dropped) {
        if (status.missing_chunks.size() < proto::kMaxListedMissing) status.missing_chunks.push_back(i);
      }
    }
    status.stamp_ns = proto::NowNs();
    tour.last_status = Clock::now();
    tour.status_held = false;
    return status;
  }

  // Queues the tour's status, or holds it back when one went out less than status_period_s ago.
  void Announce(const std::string& env, const std::string& name, Tour& tour, Pending& pending, bool throttle) {
    const auto period = std::chrono::duration<double>(options.status_period_s);
    if (throttle && Clock::now() - tour.last_status < period) {
      tour.status_held = true;
      return;
    }
    pending.statuses.push_back(MakeStatus(env, name, tour));
  }

  // Queues the tour's status with `reason` in place of its own, leaving the tour as it is.
  void Refuse(const std::string& env, const std::string& name, Tour& tour, const std::string& reason, Pending& pending) {
    spdlog::warn("{}/{}: {}", env, name, reason);
    proto::TourStatus status = MakeStatus(env, name, tour);
    status.reason = reason;
    pending.statuses.push_back(std::move(status));
  }

  // Whether a chunk or commit of `upload` may go on with a tour that is not committed. The tour belongs to
  // one upload; one silent for limits.upload_idle_s gives the name up, and its chunks are deleted. Any other
  // upload is refused with a status that names both.
  bool MayUpload(const std::string& env, const std::string& name, Tour& tour, uint64_t upload, Pending& pending) {
    if (!tour.upload || *tour.upload == upload) return true;
    const double silent = SecondsSince(tour.last_heard);
    if (silent < options.limits.upload_idle_s) {
      std::ostringstream why;
      why << env << "/" << name << " is being uploaded by another client (upload " << proto::UploadIdText(*tour.upload)
          << ", last heard " << static_cast<int64_t>(silent) << " s ago); use another tour name, or upload again once "
          << "that upload has been silent for " << options.limits.upload_idle_s << " s (limits.upload_idle_s)";
      Refuse(env, name, tour, Refusal(upload, why.str()), pending);
      return false;
    }
    spdlog::warn("{}/{}: upload {} silent for {:.0f} s gives the name to upload {}; its {} chunks are deleted", env,
                 name, proto::UploadIdText(*tour.upload), silent, proto::UploadIdText(upload), tour.chunks.size());
    try {
      store.RemoveTour(EnvId(env), TourId(name));
    } catch (const Error& e) {
      Refuse(env, name, tour, Refusal(upload, e.what()), pending);
      return false;
    }
    Uncount(env, tour);
    tour = Tour{};
    return true;
  }

  // Forgets the bytes of the chunks of `tour` (of environment `env`), whose files are being deleted.
  void Uncount(const std::string& env, const Tour& tour) {
    const auto found = environments.find(env);
    if (found == environments.end()) return;
    int64_t& bytes = found->second.stored_bytes;
    for (const auto& [index, chunk] : tour.chunks) bytes -= static_cast<int64_t>(chunk.bytes);
    bytes = std::max<int64_t>(bytes, 0);
  }

  // Why `bytes` more of environment `env_name` may not be stored (limits.max_environment_bytes,
  // max_stored_bytes, min_free_bytes), or empty when they may.
  std::string NoRoom(const std::string& env_name, const Environment& env, int64_t bytes) const {
    const UploadLimits& limits = options.limits;
    if (limits.max_environment_bytes > 0 && env.stored_bytes + bytes > limits.max_environment_bytes) {
      return "environment " + env_name + " keeps " + std::to_string(env.stored_bytes) + " bytes; " +
             std::to_string(bytes) + " more would pass its budget of " + std::to_string(limits.max_environment_bytes) +
             " (limits.max_environment_bytes)";
    }
    if (limits.max_stored_bytes > 0) {
      int64_t total = 0;
      for (const auto& [name, other] : environments) total += other.stored_bytes;
      if (total + bytes > limits.max_stored_bytes) {
        return "the data directory keeps " + std::to_string(total) + " bytes; " + std::to_string(bytes) +
               " more would pass its budget of " + std::to_string(limits.max_stored_bytes) + " (limits.max_stored_bytes)";
      }
    }
    if (limits.min_free_bytes > 0) {
      std::error_code error;
      const std::filesystem::space_info space = std::filesystem::space(store.data_dir(), error);
      if (!error && static_cast<int64_t>(space.available) - bytes < limits.min_free_bytes) {
        return "the data directory's file system has " + std::to_string(space.available) + " bytes free; " +
               std::to_string(bytes) + " more would leave less than " + std::to_string(limits.min_free_bytes) +
               " (limits.min_free_bytes)";
      }
    }
    return {};
  }

  // Forgets the tours that were never accepted and have been silent for limits.abandoned_upload_s, with their
  // files, and then each environment left with nothing: an abandoned upload keeps no disk and no place.
  void ForgetAbandoned(Pending& pending) {
    for (auto env_it = environments.begin(); env_it != environments.end();) {
      Environment& env = env_it->second;
      const std::string& env_name = env_it->first;
      for (auto it = env.tours.begin(); it != env.tours.end();) {
        const Tour& tour = it->second;
        if (tour.accepted || SecondsSince(tour.last_heard) < options.limits.abandoned_upload_s) {
          ++it;
          continue;
        }
        try {
          store.RemoveTour(EnvId(env_name), TourId(it->first));
        } catch (const Error& e) {
          spdlog::error("{}", e.what());
          ++it;
          continue;
        }
        spdlog::warn("{}/{}: forgotten, {} chunks deleted: never committed and silent for {} s (limits.abandoned_upload_s)",
                     env_name, it->first, tour.chunks.size(), options.limits.abandoned_upload_s);
        Uncount(env_name, tour);
        it = env.tours.erase(it);
      }
      if (env.tours.empty() && env.last_order == 0 && env.uid_floor == 0 && env.queue.empty() && !env.running) {
        try {
          store.RemoveEnvironment(EnvId(env_name));
          spdlog::warn("{}: forgotten, it holds no tour", env_name);
          pending.forgotten.push_back(env_name);
          env_it = environments.erase(env_it);
          continue;
        } catch (const Error& e) {
          spdlog::error("{}", e.what());
        }
      }
      ++env_it;
    }
  }

  // Makes `upload` the owner of a tour that has none yet and notes that it was heard; the failure when
  // upload.json cannot be written, else empty. The tour is the upload's even then, so that the failed status
  // that follows reaches its client.
  std::string Bind(const std::string& env, const std::string& name, Tour& tour, uint64_t upload) {
    if (!tour.upload) {
      tour.upload = upload;
      try {
        store.WriteUpload(EnvId(env), TourId(name), upload);
      } catch (const Error& e) {
        return std::string("cannot store the upload id: ") + e.what();
      }
    }
    tour.last_heard = Clock::now();
    return {};
  }

  // Replaces done tour `name` of `env` for `upload` (docs/protocol.md, "Replacing a tour"): the tour must be
  // the environment's latest committed one (failed tours aside) with nothing queued after it. Its folder
  // moves to superseded/, the identities and the reference are rebuilt from the tours before it, and `tour`
  // starts empty; false, with a refusal of `upload`, when it cannot.
  bool Supersede(const std::string& env_name, const std::string& name, Environment& env, Tour& tour, uint64_t upload,
                 Pending& pending) {
    std::string why;
    if (tour.state != TourState::kDone) {
      why = env_name + "/" + name + " is " + TourStateName(tour.state) + "; replace it once it is done";
    } else if (!env.queue.empty()) {
      why = env_name + "/" + env.queue.front() + " is queued after " + name + "; only the latest tour can be replaced";
    } else {
      for (const auto& [other, later] : env.tours) {
        if (later.commit && later.state != TourState::kFailed && later.commit->order > tour.commit->order) {
          why = env_name + "/" + other + " came after " + name +
                "; only the latest tour can be replaced, so upload under a new tour name";
          break;
        }
      }
    }
    if (why.empty()) {
      try {
        store.SupersedeTour(EnvId(env_name), TourId(name), tour.commit->order);
      } catch (const Error& e) {
        why = std::string("cannot replace the tour: ") + e.what();
      }
    }
    if (!why.empty()) {
      Refuse(env_name, name, tour, Refusal(upload, why), pending);
      return false;
    }
    spdlog::warn("{}/{}: replaced by upload {}; tour {} of the environment moved to superseded/", env_name, name,
                 proto::UploadIdText(upload), tour.commit->order);
    const uint64_t max_uid = env.max_uid();
    tour = Tour{};
    Replay(env_name, env);
    env.uid_floor = max_uid;
    return true;
  }

  void Fail(const std::string& env, const std::string& name, Tour& tour, const std::string& reason, Pending& pending) {
    spdlog::warn("{}/{}: failed: {}", env, name, reason);
    try {
      store.MarkFailed(EnvId(env), TourId(name), reason);
    } catch (const Error& e) {
      spdlog::error("{}/{}: cannot record the failure: {}", env, name, e.what());
    }
    tour.state = TourState::kFailed;
    tour.reason = reason;
    tour.progress = 0.0f;
    tour.last_heard = Clock::now();
    Uncount(env, tour);
    tour.chunks.clear();
    tour.decoded.clear();
    tour.stream.reset();
    tour.pending_commit.reset();
    Announce(env, name, tour, pending, false);
  }

  // Tour `name` of environment `env`, created when new unless that would pass limits.max_environments or
  // limits.max_tours_per_environment: then null, with a failed status of `upload` that names the limit.
  Tour* FindOrAdmit(const std::string& env, const std::string& name, uint64_t upload, Pending& pending) {
    const auto found = environments.find(env);
    std::string refusal;
    if (found == environments.end()) {
      if (environments.size() >= static_cast<size_t>(options.limits.max_environments)) {
        refusal = "the server holds " + std::to_string(environments.size()) +
                  " environments, its limit (limits.max_environments)";
      }
    } else if (!found->second.tours.count(name) &&
               found->second.tours.size() >= static_cast<size_t>(options.limits.max_tours_per_environment)) {
      refusal = "environment " + env + " holds " + std::to_string(found->second.tours.size()) +
                " tours, its limit (limits.max_tours_per_environment)";
    }
    if (refusal.empty()) {
      // An environment whose tours were all replaced before a restart still keeps its uids unique.
      if (found == environments.end()) environments[env].uid_floor = store.SupersededMaxUid(EnvId(env));
      return &environments[env].tours[name];
    }
    spdlog::warn("{}/{}: refused: {}", env, name, refusal);
    Tour refused;
    refused.upload = upload;
    refused.state = TourState::kFailed;
    refused.reason = refusal;
    pending.statuses.push_back(MakeStatus(env, name, refused));
    return nullptr;
  }

  // A commit of a tour that exists: refused for its limits, accepted when its chunks are all here, or held
  // until the missing ones arrive.
  void Commit(const std::string& env_name, const std::string& name, Environment& env, Tour& tour,
              const proto::TourCommit& commit, Pending& pending) {
    if (AsksToReplace(tour, commit.replace, commit.upload) && !Supersede(env_name, name, env, tour, commit.upload, pending)) {
      return;
    }
    if (tour.state != TourState::kReceiving && tour.state != TourState::kBusy) {
      const proto::TourCommit* held = tour.commit ? &tour.commit->commit : nullptr;
      if (held != nullptr && (held->point_count != commit.point_count || held->checksum != commit.checksum ||
                              held->chunk_count != commit.chunk_count)) {
        Refuse(env_name, name, tour, Refusal(commit.upload, env_name + "/" + name + " already exists with other content (it holds " +
                                                 std::to_string(held->point_count) + " points in " +
                                                 std::to_string(held->chunk_count) + " chunks, checksum " + Crc32Text(held->checksum) +
                                                 "; this commit declares " + std::to_string(commit.point_count) + " in " +
                                                 std::to_string(commit.chunk_count) + ", checksum " + Crc32Text(commit.checksum) +
                                                 "); use a new tour name"),
               pending);
      } else {
        Announce(env_name, name, tour, pending, false);  // a repeated commit: say where the tour stands
      }
    } else if (!MayUpload(env_name, name, tour, commit.upload, pending)) {
      return;
    } else if (const std::string failure = Bind(env_name, name, tour, commit.upload); !failure.empty()) {
      Fail(env_name, name, tour, failure, pending);
    } else if (commit.chunk_count == 0 ||
               commit.chunk_count > static_cast<uint32_t>(options.limits.max_chunks_per_tour)) {
      Fail(env_name, name, tour, "the commit declares " + std::to_string(commit.chunk_count) +
                                 " chunks; a tour has 1 to " + std::to_string(options.limits.max_chunks_per_tour) +
                                 " (limits.max_chunks_per_tour)", pending);
    } else if (commit.point_count > static_cast<uint64_t>(options.limits.max_tour_points)) {
      Fail(env_name, name, tour, "the commit declares " + std::to_string(commit.point_count) +
                                 " points, over the limit of " + std::to_string(options.limits.max_tour_points) +
                                 " (limits.max_tour_points)", pending);
    } else {
      std::vector<uint32_t> missing;
      for (uint32_t i = 0; i < commit.chunk_count; ++i) {
        if (!tour.chunks.count(i)) missing.push_back(i);
      }
      if (missing.empty()) {
        Accept(env_name, name, env, tour, commit, pending);
      } else {
        const bool first = !tour.pending_commit.has_value();
        tour.pending_commit = commit;
        if (first) {
          tour.deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(options.limits.commit_timeout_s));
        }
        tour.state = TourState::kReceiving;
        tour.reason = "waiting for " + std::to_string(missing.size()) + " missing chunks";
        Announce(env_name, name, tour, pending, false);
      }
    }
  }

  // Whether `chunk` of a tour that exists is taken: not the rest of an upload that failed, nor one of
  // another upload while the tour is receiving (MayUpload), nor a chunk of a committed tour (a duplicate is
  // idempotent; a chunk 0 of other content is refused at once, so that its client learns it early), unless
  // it asks to replace the tour (Supersede). Chunk 0 of a failed tour restarts it clean.
  bool TakesChunk(const std::string& env_name, const std::string& name, const proto::TourChunk& chunk, Tour& tour,
                  Pending& pending) {
    const uint32_t index = chunk.index;
    if (AsksToReplace(tour, chunk.replace, chunk.upload)) {
      return Supersede(env_name, name, environments.at(env_name), tour, chunk.upload, pending);
    }
    if (tour.commit && tour.state != TourState::kFailed) {
      if (index == 0 && chunk.upload != tour.commit->commit.upload) {
        uint32_t held = 0;
        try {
          const std::vector<uint8_t> payload = store.ReadChunk(EnvId(env_name), TourId(name), 0);
          held = Crc32(payload.data(), payload.size());
        } catch (const Error& e) {
          spdlog::error("{}", e.what());
        }
        if (held != chunk.crc32) {
          Refuse(env_name, name, tour, Refusal(chunk.upload, env_name + "/" + name +
                                                   " already exists with other content (its chunk 0 differs from this "
                                                   "upload's); use a new tour name"),
                 pending);
        }
      }
      return false;
    }
    if (tour.state == TourState::kFailed && index != 0) return false;  // its status says why
    if (tour.state == TourState::kFailed) {
      try {
        store.RemoveTour(EnvId(env_name), TourId(name));
      } catch (const Error& e) {
        spdlog::error("{}", e.what());
        return false;
      }
      tour = Tour{};
      return true;
    }
    return MayUpload(env_name, name, tour, chunk.upload, pending);
  }

  // Accepts a commit whose chunks are all here: checks it against them, persists it and queues the tour.
  void Accept(const std::string& env_name, const std::string& name, Environment& env, Tour& tour,
              const proto::TourCommit& commit, Pending& pending) {
    tour.pending_commit.reset();
    for (const auto& [index, chunk] : tour.chunks) {
      if (index >= commit.chunk_count) {
        Fail(env_name, name, tour, "chunk " + std::to_string(index) + " was received but the commit declares only " +
                                       std::to_string(commit.chunk_count) + " chunks", pending);
        return;
      }
    }
    uint64_t points = 0;
    uLong checksum = crc32(0L, Z_NULL, 0);
    for (const auto& [index, chunk] : tour.chunks) {
      points += chunk.points;
      checksum = crc32_combine(checksum, chunk.crc32, static_cast<z_off_t>(chunk.bytes));
    }
    if (points != commit.point_count) {
      Fail(env_name, name, tour, "the commit declares " + std::to_string(commit.point_count) +
                                     " points but the chunks hold " + std::to_string(points), pending);
      return;
    }
    if (static_cast<uint32_t>(checksum) != commit.checksum) {
      Fail(env_name, name, tour, "checksum mismatch: the commit declares " + Crc32Text(commit.checksum) +
                                     ", the chunks give " + Crc32Text(static_cast<uint32_t>(checksum)), pending);
      return;
    }
    if (stopping) {
      tour.reason = "the server is shutting down; commit again later";
      tour.state = TourState::kBusy;
      Announce(env_name, name, tour, pending, false);
      return;
    }
    const int active = ActiveTours();
    if (active >= options.queue_capacity) {
      tour.state = TourState::kBusy;
      tour.reason = std::to_string(active) + " tours are queued or in progress (queue_capacity " +
                    std::to_string(options.queue_capacity) + "); commit again later";
      Announce(env_name, name, tour, pending, false);
      return;
    }
    StoredCommit stored{commit, env.last_order + 1, proto::NowNs()};
    try {
      store.WriteCommit(EnvId(env_name), TourId(name), stored);
    } catch (const Error& e) {
      Fail(env_name, name, tour, std::string("cannot store the commit: ") + e.what(), pending);
      return;
    }
    env.last_order = stored.order;
    tour.commit = stored;
    tour.accepted = true;
    tour.state = TourState::kQueued;
    tour.reason.clear();
    env.queue.push_back(name);
    spdlog::info("{}/{}: committed ({} chunks, {} points), queued as tour {} of the environment", env_name, name,
                 commit.chunk_count, commit.point_count, stored.order);
    Announce(env_name, name, tour, pending, false);
    work_changed.notify_all();
  }

  void Load() {
    store.DeleteInterruptedWrites();
    for (const StoredTour& stored : store.Scan()) {
      Environment& env = environments[stored.env.str()];
      Tour& tour = env.tours[stored.tour.str()];
      if (stored.commit) env.last_order = std::max(env.last_order, stored.commit->order);
      // A commit.json that cannot be read still says the tour was accepted: such a tour is never forgotten.
      std::error_code ignored;
      tour.accepted = stored.commit.has_value() ||
                      std::filesystem::exists(std::filesystem::path(store.TourDir(stored.env, stored.tour)) / "commit.json", ignored);
      // The owner of an upload in progress gets upload_idle_s to come back, and abandoned_upload_s starts again.
      tour.last_heard = Clock::now();
      if (stored.failure) {
        tour.state = TourState::kFailed;
        tour.reason = *stored.failure;
        continue;
      }
      tour.commit = stored.commit;
      tour.upload = stored.commit ? std::optional<uint64_t>(stored.commit->commit.upload) : stored.upload;
      tour.has_detections = stored.has_detections;
      if (stored.done) {
        tour.state = TourState::kDone;  // applied by Replay, in order
        continue;
      }
      // Chunk records of tours not done: their checksums and sizes, re-checked from the files.
      for (uint32_t index : stored.chunks) {
        try {
          const std::vector<uint8_t> payload = store.ReadChunk(stored.env, stored.tour, index);
          const FrameInfo info = PeekFrame(payload.data(), payload.size(), options.decode,
                                           stored.env.str() + "/" + stored.tour.str() + " chunk " + std::to_string(index));
          tour.chunks[index] = {Crc32(payload.data(), payload.size()), payload.size(), info.num_points};
        } catch (const Error& e) {
          spdlog::warn("{}", e.what());
        }
      }
      tour.state = stored.commit ? TourState::kQueued : TourState::kReceiving;
      // Detection keeps no partial results, so its progress starts again from 0: the status says why.
      if (stored.commit) {
        tour.reason = stored.has_detections ? "queued again after a server restart; its detections were kept"
                                            : "queued again after a server restart; detection starts over";
      }
    }
    for (auto& [env_name, env] : environments) {
      env.uid_floor = store.SupersededMaxUid(EnvId(env_name));
      env.stored_bytes = store.EnvironmentBytes(EnvId(env_name));
      Replay(env_name, env);
      spdlog::info("{}: {} done tours, {} queued, {} known objects", env_name, env.done_tours.size(), env.queue.size(),
                   env.history.max_uid());
    }
  }

  // Rebuilds the environment's identities and reference from its done tours' stored results, in order,
  // and queues its committed tours that are not done.
  void Replay(const std::string& env_name, Environment& env) {
    env.history = ObjectHistory();
    env.done_tours.clear();
    env.latest_map.reset();
    env.env_from_latest = Yaw3d();
    env.latest_report.reset();
    env.queue.clear();
    std::vector<std::pair<int64_t, std::string>> ordered;
    for (const auto& [name, tour] : env.tours) {
      if (tour.commit && tour.state != TourState::kFailed) ordered.emplace_back(tour.commit->order, name);
    }
    std::sort(ordered.begin(), ordered.end());
    const EnvId env_id(env_name);
    for (const auto& [order, name] : ordered) {
      Tour& tour = env.tours[name];
      if (tour.state == TourState::kQueued) {
        env.queue.push_back(name);
        continue;
      }
      try {
        ObjectMap map = store.ReadMap(env_id, TourId(name));
        proto::ChangeReport report = store.ReadReport(env_id, TourId(name));
        const Yaw3d b_from_a(report.b_from_a_yaw, report.b_from_a_translation);
        Complete(env, name, std::move(map), std::move(report), b_from_a);
      } catch (const Error& e) {
        tour.state = TourState::kFailed;
        tour.reason = std::string("stored result unreadable: ") + e.what();
        spdlog::error("{}/{}: {}", env_name, name, tour.reason);
      }
    }
  }

  // Makes `name` the environment's latest done tour. A tour that did not align with the reference (it saw
  // nothing, or nothing the reference saw) reports every known object unobserved but does not become the
  // reference, so that those objects keep their uids and places for the next tour; it does when the
  // reference holds no object, since then nothing is lost, and its frame is taken as the reference's.
  void Complete(Environment& env, const std::string& name, ObjectMap map, proto::ChangeReport report,
                const Yaw3d& b_from_a) {
    const bool first = !env.latest_map;
    if (first || report.aligned || env.latest_map->objects.empty()) {
      const Yaw3d env_from_b = first ? Yaw3d() : report.aligned ? env.env_from_latest * b_from_a.Inverse()
                                                                 : env.env_from_latest;
      env.history.Apply(report, env_from_b);
      env.env_from_latest = env_from_b;
      env.latest_map = std::move(map);
    } else {
      env.history.Apply(report, std::nullopt);
      spdlog::warn("{}/{}: not aligned with tour {}, which stays the environment's reference", map.env.str(), name,
                   env.latest_map->tour.str());
    }
    env.latest_report = std::move(report);
    env.done_tours.push_back(name);
    Tour& tour = env.tours[name];
    tour.state = TourState::kDone;
    tour.progress = 1.0f;
    tour.reason.clear();
    tour.chunks.clear();
    tour.decoded.clear();
    tour.stream.reset();
  }

  // The next tour a worker may take: the head of the queue of an environment no worker is busy with, the
  // environments taken in turn after the one served last, so that one environment's tours cannot starve
  // another's.
  std::optional<std::pair<std::string, std::string>> NextJob() {
    auto it = environments.upper_bound(last_served);
    for (size_t k = 0; k < environments.size(); ++k, ++it) {
      if (it == environments.end()) it = environments.begin();
      auto& [env_name, env] = *it;
      if (!env.running && !env.queue.empty()) {
        env.running = true;
        last_served = env_name;
        return std::make_pair(env_name, env.queue.front());
      }
    }
    return std::nullopt;
  }

  // A tour whose detection stream may have windows ready, of an environment no worker is busy with: the
  // work of a worker with no committed tour to take.
  std::optional<std::pair<std::string, std::string>> NextStreamJob() {
    for (auto& [env_name, env] : environments) {
      if (env.running) continue;
      for (const auto& [name, tour] : env.tours) {
        if (tour.stream && tour.stream_ready) {
          env.running = true;
          return std::make_pair(env_name, name);
        }
      }
    }
    return std::nullopt;
  }

  // Runs some of the ready windows of the stream of tour `name` (its environment marked running).
  void AdvanceStream(const std::string& env_name, const std::string& name, std::unique_lock<std::mutex>& lock) {
    const std::shared_ptr<TourStream> stream = environments[env_name].tours[name].stream;
    lock.unlock();
    bool more = false;
    std::string failure;
    try {
      more = stream->RunReady();
    } catch (const std::exception& e) {
      failure = e.what();
    }
    lock.lock();
    Environment& env = environments[env_name];
    const auto it = env.tours.find(name);
    if (it != env.tours.end() && it->second.stream == stream) {
      if (!failure.empty()) {
        spdlog::warn("{}/{}: detection while receiving stopped ({}); the tour is detected whole at its commit",
                     env_name, name, failure);
        it->second.stream.reset();
      }
      it->second.stream_ready = more;
    }
  }

  void WorkerLoop(TourStages* worker_stages) {
    std::unique_lock<std::mutex> lock(mutex);
    while (true) {
      std::optional<std::pair<std::string, std::string>> job, stream_job;
      work_changed.wait(lock, [&] {
        return stopping || (job = NextJob()).has_value() || (stream_job = NextStreamJob()).has_value();
      });
      if (stopping) {
        if (job || stream_job) environments[job ? job->first : stream_job->first].running = false;
        return;
      }
      if (job) {
        const auto [env_name, name] = *job;
        lock.unlock();
        Process(env_name, name, *worker_stages);
        lock.lock();
        environments[env_name].running = false;
      } else {
        AdvanceStream(stream_job->first, stream_job->second, lock);
        environments[stream_job->first].running = false;
      }
      work_changed.notify_all();
    }
  }

  // Keeps a chunk's decoded points for its tour's detection, or returns null when held_decoded_points would
  // be passed.
  std::shared_ptr<const PointCloud> Hold(PointCloud&& points) const {
    const int64_t count = static_cast<int64_t>(points.size());
    if (held_points->fetch_add(count) + count > options.held_decoded_points) {
      held_points->fetch_sub(count);
      return nullptr;
    }
    std::shared_ptr<std::atomic<int64_t>> counter = held_points;
    return std::shared_ptr<const PointCloud>(new PointCloud(std::move(points)), [counter, count](const PointCloud* p) {
      counter->fetch_sub(count);
      delete p;
    });
  }

  // A tour's cloud: its chunks in order, each from `held` when there, else read from disk and decoded.
  PointCloud LoadCloud(const EnvId& env, const TourId& tour, uint32_t chunk_count,
                       const std::map<uint32_t, std::shared_ptr<const PointCloud>>& held = {}) const {
    PointCloud cloud;
    for (uint32_t index = 0; index < chunk_count; ++index) {
      if (const auto it = held.find(index); it != held.end()) {
        cloud.Append(*it->second);
        continue;
      }
      const std::vector<uint8_t> payload = store.ReadChunk(env, tour, index);
      cloud.Append(DecodePointCloud(payload.data(), payload.size(), options.decode,
                                    env.str() + "/" + tour.str() + " chunk " + std::to_string(index)));
    }
    return cloud;
  }

  void SetState(const std::string& env_name, const std::string& name, TourState state, float progress, bool throttle) {
    Pending pending;
    {
      std::lock_guard<std::mutex> guard(mutex);
      Tour& tour = environments[env_name].tours[name];
      tour.state = state;
      tour.progress = progress;
      Announce(env_name, name, tour, pending, throttle);
    }
    Send(pending);
  }

  void Process(const std::string& env_name, const std::string& name, TourStages& worker_stages) {
    const EnvId env_id(env_name);
    const TourId tour_id(name);
    Pending pending;
    try {
      bool has_detections;
      uint32_t chunk_count, checksum;
      std::map<uint32_t, std::shared_ptr<const PointCloud>> held;
      std::shared_ptr<TourStream> stream;
      int64_t tour_points = 0;
      {
        std::lock_guard<std::mutex> guard(mutex);
        Tour& tour = environments[env_name].tours[name];
        has_detections = tour.has_detections;
        chunk_count = tour.commit->commit.chunk_count;
        checksum = tour.commit->commit.checksum;
        held.swap(tour.decoded);  // released once the cloud is built
        stream = std::move(tour.stream);
        tour.stream_ready = false;
        for (const auto& [index, record] : tour.chunks) tour_points += static_cast<int64_t>(record.points);
      }
      // The stream saw every chunk when each was held decoded and it holds their points.
      if (stream && (held.size() != chunk_count || stream->points() != tour_points)) stream.reset();
      ObjectMap detections;
      std::optional<PointCloud> cloud;
      if (has_detections) {
        detections = store.ReadDetections(env_id, tour_id);
      } else {
        SetState(env_name, name, TourState::kDetecting, 0.0f, false);
        if (!stream) {
          cloud = LoadCloud(env_id, tour_id, chunk_count, held);
          held.clear();
        }
        const auto start = Clock::now();
        const std::function<void(double)> progress = [&](double fraction) {
          {
            std::lock_guard<std::mutex> guard(mutex);
            if (stopping) throw Cancelled{};
          }
          const double spent = SecondsSince(start);
          if (spent > options.limits.max_detection_s) {
            std::ostringstream why;
            why << "detection ran past limits.max_detection_s (" << options.limits.max_detection_s << " s) with "
                << static_cast<int>(100.0 * fraction) << "% of the windows of " << tour_points
                << " points done; split the tour into smaller ones";
            throw InputError(why.str());
          }
          SetState(env_name, name, TourState::kDetecting, static_cast<float>(fraction), true);
        };
        const std::vector<detect::Detection> found =
            stream ? stream->Finish(progress) : worker_stages.Detect(*cloud, progress);
        stream.reset();
        detections = DetectionsToMap(env_id, tour_id, found, worker_stages.class_names());
        store.WriteDetections(env_id, tour_id, detections);
        spdlog::info("{}/{}: {} objects detected in {} points ({:.1f} s after the commit)", env_name, name,
                     detections.objects.size(), tour_points, std::chrono::duration<double>(Clock::now() - start).count());
      }
      SetState(env_name, name, TourState::kMatching, 0.0f, false);
      std::optional<ObjectMap> previous;
      uint64_t max_uid;
      uint32_t previous_chunks = 0;
      {
        std::lock_guard<std::mutex> guard(mutex);
        Environment& env = environments[env_name];
        previous = env.latest_map;
        max_uid = env.max_uid();
        if (previous) previous_chunks = env.tours[previous->tour.str()].commit->commit.chunk_count;
      }
      // Both tours' clouds, read from their chunks, for the change step's alignment and evidence.
      const auto start = Clock::now();
      std::optional<match::TourGeometry> geometry_a, geometry_b;
      if (previous) {
        const match::TourGeometryOptions& geometry = options.change_step.geometry;
        geometry_a.emplace(LoadCloud(env_id, previous->tour, previous_chunks), geometry);
        geometry_b.emplace(cloud ? std::move(*cloud) : LoadCloud(env_id, tour_id, chunk_count, held), geometry);
      }
      cloud.reset();
      held.clear();
      const match::Reidentifier reidentify = [&](const std::vector<detect::Detection>& a,
                                                 const std::vector<detect::Detection>& b) {
        return worker_stages.Match(a, b);
      };
      MatchedTour matched = MatchTour(previous ? &*previous : nullptr, detections, worker_stages.class_names(),
                                      reidentify, options.change_step,
                                      geometry_a ? &*geometry_a : nullptr, geometry_b ? &*geometry_b : nullptr,
                                      max_uid, proto::NowNs());
      spdlog::info("{}/{}: change step in {:.2f} s", env_name, name,
                   std::chrono::duration<double>(Clock::now() - start).count());
      matched.report.checksum_b = checksum;
      store.WriteResult(env_id, tour_id, matched.map, matched.report);
      std::lock_guard<std::mutex> guard(mutex);
      Environment& env = environments[env_name];
      pending.reports.push_back(matched.report);
      Complete(env, name, std::move(matched.map), std::move(matched.report), matched.b_from_a);
      env.queue.pop_front();
      spdlog::info("{}/{}: done, {}", env_name, name, pending.reports.back().tour_a.empty()
                                                          ? "first tour of the environment"
                                                          : "matched against " + pending.reports.back().tour_a);
      Announce(env_name, name, env.tours[name], pending, false);
    } catch (const Cancelled&) {
      spdlog::info("{}/{}: detection abandoned for shutdown; the tour stays queued", env_name, name);
      std::lock_guard<std::mutex> guard(mutex);
      environments[env_name].tours[name].state = TourState::kQueued;
      return;
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> guard(mutex);
      Environment& env = environments[env_name];
      env.queue.pop_front();
      Fail(env_name, name, env.tours[name], e.what(), pending);
    }
    Send(pending);
  }
};

Service::Service(const ServiceOptions& options, const StagesFactory& make_stages, Outbox* outbox) {
  options.Check();
  impl_ = std::make_unique<Impl>(options, outbox);
  for (int i = 0; i < options.tour_workers; ++i) impl_->stages.push_back(make_stages());
  impl_->class_names = impl_->stages.front()->class_names();
  impl_->model_versions = ModelVersions(options);
  impl_->Load();
  for (const proto::ChangeReport& report : LatestReports()) outbox->Report(report);
  for (const proto::TourStatus& status : Statuses()) outbox->Status(status);
  for (int i = 0; i < options.tour_workers; ++i) {
    TourStages* stages = impl_->stages[static_cast<size_t>(i)].get();
    impl_->workers.emplace_back([this, stages] { impl_->WorkerLoop(stages); });
  }
}

Service::~Service() { Stop(); }

void Service::Stop() {
  {
    std::lock_guard<std::mutex> guard(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->work_changed.notify_all();
  for (std::thread& worker : impl_->workers) {
    if (worker.joinable()) worker.join();
  }
}

void Service::OnChunk(const proto::TourChunk& chunk) {
  Impl& s = *impl_;
  Impl::Pending pending;
  if (!IsValidName(chunk.environment) || !IsValidName(chunk.tour)) {
    spdlog::warn("chunk {} of '{}'/'{}' dropped: environment and tour ids are 1-64 characters of [A-Za-z0-9_.-]",
                 chunk.index, chunk.environment, chunk.tour);
    return;
  }
  const std::string& env_name = chunk.environment;
  const std::string& name = chunk.tour;
  const std::string what = env_name + "/" + name + " chunk " + std::to_string(chunk.index);
  bool taken = false;
  std::shared_ptr<TourStream> stream;
  {
    std::lock_guard<std::mutex> guard(s.mutex);
    Tour* tour = s.FindOrAdmit(env_name, name, chunk.upload, pending);
    taken = tour != nullptr && s.TakesChunk(env_name, name, chunk, *tour, pending);
    // A tour streams from its first chunk on: a stream started later would miss the chunks before.
    if (taken && s.options.stream_detection && !tour->stream && tour->chunks.empty() &&
        tour->state == TourState::kReceiving) {
      tour->stream = s.stages.front()->StartStream();
    }
    if (taken) stream = tour->stream;
  }
  if (!taken) {  // refused (a limit, another upload, other content) or not needed; the statuses say why
    s.Send(pending);
    return;
  }
  // Checks that need no lock: limits, checksum, and the points themselves.
  std::string failure;
  PointCloud points;
  std::shared_ptr<const PointCloud> kept;
  uint64_t point_count = 0;
  const uint32_t crc = Crc32(chunk.payload.data(), chunk.payload.size());
  if (chunk.index >= static_cast<uint32_t>(s.options.limits.max_chunks_per_tour)) {
    failure = what + ": index over the limit of " + std::to_string(s.options.limits.max_chunks_per_tour) +
              " chunks per tour (limits.max_chunks_per_tour)";
  } else if (static_cast<int64_t>(chunk.payload.size()) > s.options.limits.max_chunk_bytes) {
    failure = what + ": " + std::to_string(chunk.payload.size()) + " bytes, over the limit of " +
              std::to_string(s.options.limits.max_chunk_bytes) + " (limits.max_chunk_bytes)";
  } else if (crc == chunk.crc32) {
    try {
      points = DecodePointCloud(chunk.payload.data(), chunk.payload.size(), s.options.decode, what);
      const int64_t bad = points.FirstNonFinite();
      if (bad >= 0) failure = what + ": point " + std::to_string(bad) + " is not finite";
    } catch (const Error& e) {
      failure = e.what();
    }
    point_count = points.size();
    // Held for detection, and given to the tour's stream before the chunk can complete the tour, so that
    // the stream holds every chunk of a tour that starts processing.
    if (failure.empty()) kept = s.Hold(std::move(points));
    if (kept && stream) {
      try {
        stream->Add(chunk.index, kept);
      } catch (const Error& e) {
        spdlog::warn("{}: not streamed ({}); the tour is detected whole at its commit", what, e.what());
        stream.reset();
      }
    }
  }
  {
    std::lock_guard<std::mutex> guard(s.mutex);
    Environment& env = s.environments[env_name];
    Tour& tour = env.tours[name];
    if (failure.empty() && crc != chunk.crc32) {
      // Corrupted on the way: the client can send it again, so the tour goes on without it.
      tour.reason = what + " dropped: CRC mismatch (sent " + Crc32Text(chunk.crc32) + ", computed " + Crc32Text(crc) +
                    "); send it again";
      tour.dropped.insert(chunk.index);
      spdlog::warn("{}", tour.reason);
      s.Announce(env_name, name, tour, pending, false);
    } else {
      if (failure.empty()) {
        uint64_t points_before = 0;
        for (const auto& [index, record] : tour.chunks) {
          if (index != chunk.index) points_before += record.points;
        }
        if (static_cast<int64_t>(points_before + point_count) > s.options.limits.max_tour_points) {
          failure = env_name + "/" + name + ": more than " + std::to_string(s.options.limits.max_tour_points) +
                    " points (limits.max_tour_points)";
        }
      }
      const auto held = tour.chunks.find(chunk.index);
      const int64_t added = static_cast<int64_t>(chunk.payload.size()) -
                            (held != tour.chunks.end() ? static_cast<int64_t>(held->second.bytes) : 0);
      if (failure.empty()) {
        if (const std::string no_room = s.NoRoom(env_name, env, added); !no_room.empty()) {
          failure = "cannot store " + what + ": " + no_room;
        }
      }
      if (failure.empty()) failure = s.Bind(env_name, name, tour, chunk.upload);
      if (failure.empty()) {
        try {
          s.store.WriteChunk(EnvId(env_name), TourId(name), chunk.index, chunk.payload);
        } catch (const Error& e) {
          failure = std::string("cannot store ") + what + ": " + e.what();
        }
      }
      if (!failure.empty()) {
        if (!tour.upload) tour.upload = chunk.upload;  // its failed status is this upload's
        s.Fail(env_name, name, tour, failure, pending);
      } else {
        env.stored_bytes += added;
        tour.chunks[chunk.index] = {chunk.crc32, chunk.payload.size(), point_count};
        if (kept) {
          tour.decoded[chunk.index] = std::move(kept);
        } else {
          tour.decoded.erase(chunk.index);
        }
        // A stream that missed this chunk (not held, or the tour restarted meanwhile) cannot finish the tour.
        if (!stream || tour.stream != stream) {
          tour.stream.reset();
        } else {
          tour.stream_ready = true;
          s.work_changed.notify_all();
        }
        tour.dropped.erase(chunk.index);
        tour.reason.clear();
        bool complete = tour.pending_commit.has_value();
        for (uint32_t i = 0; complete && i < tour.pending_commit->chunk_count; ++i) complete = tour.chunks.count(i) > 0;
        if (complete) {
          const proto::TourCommit commit = *tour.pending_commit;
          s.Accept(env_name, name, env, tour, commit, pending);
        } else {
          s.Announce(env_name, name, tour, pending, true);
        }
      }
    }
  }
  s.Send(pending);
}

void Service::OnCommit(const proto::TourCommit& commit) {
  Impl& s = *impl_;
  Impl::Pending pending;
  if (!IsValidName(commit.environment) || !IsValidName(commit.tour)) {
    spdlog::warn("commit of '{}'/'{}' dropped: environment and tour ids are 1-64 characters of [A-Za-z0-9_.-]",
                 commit.environment, commit.tour);
    return;
  }
  const std::string& env_name = commit.environment;
  const std::string& name = commit.tour;
  {
    std::lock_guard<std::mutex> guard(s.mutex);
    if (Tour* tour = s.FindOrAdmit(env_name, name, commit.upload, pending)) {
      s.Commit(env_name, name, s.environments.at(env_name), *tour, commit, pending);
    }
  }
  s.Send(pending);
}

void Service::Tick() {
  Impl& s = *impl_;
  Impl::Pending pending;
  {
    std::lock_guard<std::mutex> guard(s.mutex);
    const Clock::time_point now = Clock::now();
    for (auto& [env_name, env] : s.environments) {
      for (auto& [name, tour] : env.tours) {
        if (tour.pending_commit && now >= tour.deadline) {
          std::vector<uint32_t> missing;
          for (uint32_t i = 0; i < tour.pending_commit->chunk_count; ++i) {
            if (!tour.chunks.count(i)) missing.push_back(i);
          }
          std::ostringstream reason;
          reason << "chunks " << JoinIndices(missing, 16) << " still missing " << s.options.limits.commit_timeout_s
                 << " s after the commit (limits.commit_timeout_s)";
          s.Fail(env_name, name, tour, reason.str(), pending);
        } else if (tour.status_held) {
          s.Announce(env_name, name, tour, pending, true);
        }
      }
    }
    s.ForgetAbandoned(pending);
  }
  s.Send(pending);
}

proto::ObjectQueryReply Service::OnQuery(const proto::ObjectQuery& query) const {
  const Impl& s = *impl_;
  proto::ObjectQueryReply reply;
  reply.client = query.client;
  reply.correlation_id = query.correlation_id;
  std::lock_guard<std::mutex> guard(s.mutex);
  const auto env_it = s.environments.find(query.environment);
  if (env_it == s.environments.end() || env_it->second.done_tours.empty()) {
    reply.error = env_it == s.environments.end()
                      ? "unknown environment '" + query.environment + "'"
                      : "environment '" + query.environment + "' has no processed tour yet";
    return reply;
  }
  const Environment& env = env_it->second;
  const Yaw3d latest_from_env = env.env_from_latest.Inverse();
  switch (query.kind) {
    case proto::QueryKind::kLabel: {
      if (std::find(s.class_names.begin(), s.class_names.end(), query.label) == s.class_names.end()) {
        std::string known;
        for (const std::string& name : s.class_names) known += (known.empty() ? "" : ", ") + name;
        reply.error = "unknown label '" + query.label + "' (the detector's classes: " + known + ")";
        return reply;
      }
      reply.objects = env.history.ByLabel(query.label, latest_from_env);
      break;
    }
    case proto::QueryKind::kUid:
      if (!env.history.Has(query.uid)) {
        reply.error = "environment '" + query.environment + "' has no object with uid " + std::to_string(query.uid);
        return reply;
      }
      reply.objects.push_back(env.history.Locate(query.uid, latest_from_env));
      break;
    case proto::QueryKind::kChangesSince: {
      const auto it = std::find(env.done_tours.begin(), env.done_tours.end(), query.since_tour);
      if (it == env.done_tours.end()) {
        reply.error = "environment '" + query.environment + "' has no processed tour '" + query.since_tour + "'";
        return reply;
      }
      reply.objects = env.history.ChangedSince(it - env.done_tours.begin() + 1, latest_from_env);
      break;
    }
  }
  reply.ok = true;
  return reply;
}

proto::ServerHealth Service::Health() const {
  const Impl& s = *impl_;
  proto::ServerHealth health;
  health.server_id = s.options.server_id;
  health.version = SMNET_VERSION;
  health.models = s.model_versions;
  health.queue_capacity = static_cast<uint32_t>(s.options.queue_capacity);
  health.started_ns = s.started_ns;
  health.stamp_ns = proto::NowNs();
  std::lock_guard<std::mutex> guard(s.mutex);
  health.queue_depth = static_cast<uint32_t>(s.ActiveTours());
  for (const auto& [name, env] : s.environments) health.environments.push_back(name);
  return health;
}

std::vector<proto::ChangeReport> Service::LatestReports() const {
  std::lock_guard<std::mutex> guard(impl_->mutex);
  std::vector<proto::ChangeReport> reports;
  for (const auto& [name, env] : impl_->environments) {
    if (env.latest_report) reports.push_back(*env.latest_report);
  }
  return reports;
}

std::vector<proto::TourStatus> Service::Statuses() const {
  std::lock_guard<std::mutex> guard(impl_->mutex);
  std::vector<proto::TourStatus> statuses;
  for (auto& [env_name, env] : impl_->environments) {
    for (auto& [name, tour] : env.tours) statuses.push_back(impl_->MakeStatus(env_name, name, tour));
  }
  return statuses;
}

bool Service::WaitIdle(std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(impl_->mutex);
  return impl_->work_changed.wait_for(lock, timeout, [&] {
    if (impl_->ActiveTours() > 0) return false;
    for (const auto& [name, env] : impl_->environments) {
      if (env.running) return false;
    }
    return true;
  });
}

}  // namespace smnet::service
