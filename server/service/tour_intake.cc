#include "server/service/tour_intake.h"

#include <spdlog/spdlog.h>
#include <zlib.h>

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <utility>
#include <vector>

#include "common/draco_codec.h"
#include "common/error.h"
#include "common/ids.h"
#include "server/service/recovery.h"

namespace smnet::service {
namespace {

using proto::TourState;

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
std::string Refusal(uint64_t upload, const std::string& why) {
  return proto::RefusalPrefix(upload) + why;
}

}  // namespace

TourIntake::TourIntake(const ServiceOptions& options, TourStore* store, Environments* environments, Hooks hooks)
    : options_(options), store_(*store), environments_(*environments), hooks_(std::move(hooks)) {}

bool TourIntake::Open(const proto::TourChunk& chunk, std::shared_ptr<TourStream>* stream, Pending& pending) {
  const std::string& env_name = chunk.environment;
  const std::string& name = chunk.tour;
  Tour* tour = FindOrAdmit(env_name, name, chunk.upload, pending);
  if (tour == nullptr || !TakesChunk(env_name, name, chunk, *tour, pending)) return false;
  // A tour streams from its first chunk on: a stream started later would miss the chunks before.
  if (options_.stream_detection && hooks_.start_stream && !tour->stream && tour->chunks.empty() &&
      tour->state == TourState::kReceiving) {
    tour->stream = hooks_.start_stream();
  }
  *stream = tour->stream;
  return true;
}

TourIntake::Decoded TourIntake::Decode(const proto::TourChunk& chunk, std::shared_ptr<TourStream> stream) const {
  const std::string what = chunk.environment + "/" + chunk.tour + " chunk " + std::to_string(chunk.index);
  Decoded decoded;
  decoded.crc32 = Crc32(chunk.payload.data(), chunk.payload.size());
  if (chunk.index >= static_cast<uint32_t>(options_.limits.max_chunks_per_tour)) {
    decoded.failure = what + ": index over the limit of " + std::to_string(options_.limits.max_chunks_per_tour) +
                      " chunks per tour (limits.max_chunks_per_tour)";
    return decoded;
  }
  if (static_cast<int64_t>(chunk.payload.size()) > options_.limits.max_chunk_bytes) {
    decoded.failure = what + ": " + std::to_string(chunk.payload.size()) + " bytes, over the limit of " +
                      std::to_string(options_.limits.max_chunk_bytes) + " (limits.max_chunk_bytes)";
    return decoded;
  }
  if (decoded.crc32 != chunk.crc32) return decoded;  // File drops it
  PointCloud points;
  try {
    points = DecodePointCloud(chunk.payload.data(), chunk.payload.size(), options_.decode, what);
    const int64_t bad = points.FirstNonFinite();
    if (bad >= 0) decoded.failure = what + ": point " + std::to_string(bad) + " is not finite";
  } catch (const Error& e) {
    decoded.failure = e.what();
  }
  decoded.points = points.size();
  if (!decoded.failure.empty()) return decoded;
  decoded.held = Hold(std::move(points));
  // Given to the tour's stream before the chunk can complete the tour, so that the stream holds every
  // chunk of a tour that starts processing.
  if (decoded.held && stream) {
    try {
      stream->Add(chunk.index, decoded.held);
      decoded.stream = std::move(stream);
    } catch (const Error& e) {
      spdlog::warn("{}: not streamed ({}); the tour is detected whole at its commit", what, e.what());
    }
  }
  return decoded;
}

void TourIntake::File(const proto::TourChunk& chunk, Decoded decoded, Pending& pending) {
  const std::string& env_name = chunk.environment;
  const std::string& name = chunk.tour;
  const std::string what = env_name + "/" + name + " chunk " + std::to_string(chunk.index);
  Environment& env = environments_[env_name];
  Tour& tour = env.tours[name];
  std::string failure = std::move(decoded.failure);
  if (failure.empty() && decoded.crc32 != chunk.crc32) {
    // Corrupted on the way: the client can send it again, so the tour goes on without it.
    tour.reason = what + " dropped: CRC mismatch (sent " + Crc32Text(chunk.crc32) + ", computed " +
                  Crc32Text(decoded.crc32) + "); send it again";
    tour.dropped.insert(chunk.index);
    spdlog::warn("{}", tour.reason);
    Announce(env_name, name, tour, pending, false);
    return;
  }
  if (failure.empty()) {
    uint64_t points_before = 0;
    for (const auto& [index, record] : tour.chunks) {
      if (index != chunk.index) points_before += record.points;
    }
    if (static_cast<int64_t>(points_before + decoded.points) > options_.limits.max_tour_points) {
      failure = env_name + "/" + name + ": more than " + std::to_string(options_.limits.max_tour_points) +
                " points (limits.max_tour_points)";
    }
  }
  const auto held = tour.chunks.find(chunk.index);
  const int64_t added = static_cast<int64_t>(chunk.payload.size()) -
                        (held != tour.chunks.end() ? static_cast<int64_t>(held->second.bytes) : 0);
  if (failure.empty()) {
    if (const std::string no_room = NoRoom(env_name, env, added); !no_room.empty()) {
      failure = "cannot store " + what + ": " + no_room;
    }
  }
  if (failure.empty()) failure = Bind(env_name, name, tour, chunk.upload);
  if (failure.empty()) {
    try {
      store_.WriteChunk(EnvId(env_name), TourId(name), chunk.index, chunk.payload);
    } catch (const Error& e) {
      failure = std::string("cannot store ") + what + ": " + e.what();
    }
  }
  if (!failure.empty()) {
    if (!tour.upload) tour.upload = chunk.upload;  // its failed status is this upload's
    Fail(env_name, name, tour, failure, pending);
    return;
  }
  env.stored_bytes += added;
  tour.chunks[chunk.index] = {chunk.crc32, chunk.payload.size(), decoded.points};
  if (decoded.held) {
    tour.decoded[chunk.index] = std::move(decoded.held);
  } else {
    tour.decoded.erase(chunk.index);
  }
  // A stream that missed this chunk (not held, or the tour restarted meanwhile) cannot finish the tour.
  if (!decoded.stream || tour.stream != decoded.stream) {
    tour.stream.reset();
  } else {
    tour.stream_ready = true;
    if (hooks_.work_added) hooks_.work_added();
  }
  tour.dropped.erase(chunk.index);
  tour.reason.clear();
  bool complete = tour.pending_commit.has_value();
  for (uint32_t i = 0; complete && i < tour.pending_commit->chunk_count; ++i) complete = tour.chunks.count(i) > 0;
  if (complete) {
    const proto::TourCommit commit = *tour.pending_commit;
    Accept(env_name, name, env, tour, commit, pending);
  } else {
    Announce(env_name, name, tour, pending, true);
  }
}

void TourIntake::OnCommit(const proto::TourCommit& commit, Pending& pending) {
  if (Tour* tour = FindOrAdmit(commit.environment, commit.tour, commit.upload, pending)) {
    Commit(commit.environment, commit.tour, environments_.at(commit.environment), *tour, commit, pending);
  }
}

void TourIntake::Tick(Pending& pending) {
  const Clock::time_point now = Clock::now();
  for (auto& [env_name, env] : environments_) {
    for (auto& [name, tour] : env.tours) {
      if (tour.pending_commit && now >= tour.deadline) {
        std::vector<uint32_t> missing;
        for (uint32_t i = 0; i < tour.pending_commit->chunk_count; ++i) {
          if (!tour.chunks.count(i)) missing.push_back(i);
        }
        std::ostringstream reason;
        reason << "chunks " << JoinIndices(missing, 16) << " still missing " << options_.limits.commit_timeout_s
               << " s after the commit (limits.commit_timeout_s)";
        Fail(env_name, name, tour, reason.str(), pending);
      } else if (tour.status_held) {
        Announce(env_name, name, tour, pending, true);
      }
    }
  }
  ForgetAbandoned(pending);
}

proto::TourStatus TourIntake::MakeStatus(const std::string& env, const std::string& name, Tour& tour) const {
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
    for (uint32_t i = 0;
         i < tour.pending_commit->chunk_count && status.missing_chunks.size() < proto::kMaxListedMissing; ++i) {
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
void TourIntake::Announce(const std::string& env, const std::string& name, Tour& tour, Pending& pending,
                          bool throttle) {
  const auto period = std::chrono::duration<double>(options_.status_period_s);
  if (throttle && Clock::now() - tour.last_status < period) {
    tour.status_held = true;
    return;
  }
  pending.statuses.push_back(MakeStatus(env, name, tour));
}

// Queues the tour's status with `reason` in place of its own, leaving the tour as it is.
void TourIntake::Refuse(const std::string& env, const std::string& name, Tour& tour, const std::string& reason,
                        Pending& pending) {
  spdlog::warn("{}/{}: {}", env, name, reason);
  proto::TourStatus status = MakeStatus(env, name, tour);
  status.reason = reason;
  pending.statuses.push_back(std::move(status));
}

// Whether a chunk or commit of `upload` may go on with a tour that is not committed. The tour belongs to
// one upload; one silent for limits.upload_idle_s gives the name up, and its chunks are deleted. Any other
// upload is refused with a status that names both.
bool TourIntake::MayUpload(const std::string& env, const std::string& name, Tour& tour, uint64_t upload,
                           Pending& pending) {
  if (!tour.upload || *tour.upload == upload) return true;
  const double silent = SecondsSince(tour.last_heard);
  if (silent < options_.limits.upload_idle_s) {
    std::ostringstream why;
    why << env << "/" << name << " is being uploaded by another client (upload " << proto::UploadIdText(*tour.upload)
        << ", last heard " << static_cast<int64_t>(silent) << " s ago); use another tour name, or upload again once "
        << "that upload has been silent for " << options_.limits.upload_idle_s << " s (limits.upload_idle_s)";
    Refuse(env, name, tour, Refusal(upload, why.str()), pending);
    return false;
  }
  spdlog::warn("{}/{}: upload {} silent for {:.0f} s gives the name to upload {}; its {} chunks are deleted", env, name,
               proto::UploadIdText(*tour.upload), silent, proto::UploadIdText(upload), tour.chunks.size());
  try {
    store_.RemoveTour(EnvId(env), TourId(name));
  } catch (const Error& e) {
    Refuse(env, name, tour, Refusal(upload, e.what()), pending);
    return false;
  }
  Uncount(env, tour);
  tour = Tour{};
  return true;
}

// Forgets the bytes of the chunks of `tour` (of environment `env`), whose files are being deleted.
void TourIntake::Uncount(const std::string& env, const Tour& tour) {
  const auto found = environments_.find(env);
  if (found == environments_.end()) return;
  int64_t& bytes = found->second.stored_bytes;
  for (const auto& [index, chunk] : tour.chunks) bytes -= static_cast<int64_t>(chunk.bytes);
  bytes = std::max<int64_t>(bytes, 0);
}

// Why `bytes` more of environment `env_name` may not be stored (limits.max_environment_bytes,
// max_stored_bytes, min_free_bytes), or empty when they may.
std::string TourIntake::NoRoom(const std::string& env_name, const Environment& env, int64_t bytes) const {
  const UploadLimits& limits = options_.limits;
  if (limits.max_environment_bytes > 0 && env.stored_bytes + bytes > limits.max_environment_bytes) {
    return "environment " + env_name + " keeps " + std::to_string(env.stored_bytes) + " bytes; " +
           std::to_string(bytes) + " more would pass its budget of " + std::to_string(limits.max_environment_bytes) +
           " (limits.max_environment_bytes)";
  }
  if (limits.max_stored_bytes > 0) {
    int64_t total = 0;
    for (const auto& [name, other] : environments_) total += other.stored_bytes;
    if (total + bytes > limits.max_stored_bytes) {
      return "the data directory keeps " + std::to_string(total) + " bytes; " + std::to_string(bytes) +
             " more would pass its budget of " + std::to_string(limits.max_stored_bytes) + " (limits.max_stored_bytes)";
    }
  }
  if (limits.min_free_bytes > 0) {
    std::error_code error;
    const std::filesystem::space_info space = std::filesystem::space(store_.data_dir(), error);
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
void TourIntake::ForgetAbandoned(Pending& pending) {
  for (auto env_it = environments_.begin(); env_it != environments_.end();) {
    Environment& env = env_it->second;
    const std::string& env_name = env_it->first;
    for (auto it = env.tours.begin(); it != env.tours.end();) {
      const Tour& tour = it->second;
      if (tour.accepted || SecondsSince(tour.last_heard) < options_.limits.abandoned_upload_s) {
        ++it;
        continue;
      }
      try {
        store_.RemoveTour(EnvId(env_name), TourId(it->first));
      } catch (const Error& e) {
        spdlog::error("{}", e.what());
        ++it;
        continue;
      }
      spdlog::warn(
          "{}/{}: forgotten, {} chunks deleted: never committed and silent for {} s (limits.abandoned_upload_s)",
          env_name, it->first, tour.chunks.size(), options_.limits.abandoned_upload_s);
      Uncount(env_name, tour);
      it = env.tours.erase(it);
    }
    if (env.tours.empty() && env.last_order == 0 && env.uid_floor == 0 && env.queue.empty() && !env.running) {
      try {
        store_.RemoveEnvironment(EnvId(env_name));
        spdlog::warn("{}: forgotten, it holds no tour", env_name);
        pending.forgotten.push_back(env_name);
        env_it = environments_.erase(env_it);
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
std::string TourIntake::Bind(const std::string& env, const std::string& name, Tour& tour, uint64_t upload) {
  if (!tour.upload) {
    tour.upload = upload;
    try {
      store_.WriteUpload(EnvId(env), TourId(name), upload);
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
bool TourIntake::Supersede(const std::string& env_name, const std::string& name, Environment& env, Tour& tour,
                           uint64_t upload, Pending& pending) {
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
      store_.SupersedeTour(EnvId(env_name), TourId(name), tour.commit->order);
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
  ReplayEnvironment(store_, env_name, &env);
  env.uid_floor = max_uid;
  return true;
}

void TourIntake::Fail(const std::string& env, const std::string& name, Tour& tour, const std::string& reason,
                      Pending& pending) {
  spdlog::warn("{}/{}: failed: {}", env, name, reason);
  try {
    store_.MarkFailed(EnvId(env), TourId(name), reason);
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
Tour* TourIntake::FindOrAdmit(const std::string& env, const std::string& name, uint64_t upload, Pending& pending) {
  const auto found = environments_.find(env);
  std::string refusal;
  if (found == environments_.end()) {
    if (environments_.size() >= static_cast<size_t>(options_.limits.max_environments)) {
      refusal = "the server holds " + std::to_string(environments_.size()) +
                " environments, its limit (limits.max_environments)";
    }
  } else if (!found->second.tours.count(name) &&
             found->second.tours.size() >= static_cast<size_t>(options_.limits.max_tours_per_environment)) {
    refusal = "environment " + env + " holds " + std::to_string(found->second.tours.size()) +
              " tours, its limit (limits.max_tours_per_environment)";
  }
  if (refusal.empty()) {
    // An environment whose tours were all replaced before a restart still keeps its uids unique.
    if (found == environments_.end()) environments_[env].uid_floor = store_.SupersededMaxUid(EnvId(env));
    return &environments_[env].tours[name];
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
void TourIntake::Commit(const std::string& env_name, const std::string& name, Environment& env, Tour& tour,
                        const proto::TourCommit& commit, Pending& pending) {
  if (AsksToReplace(tour, commit.replace, commit.upload) &&
      !Supersede(env_name, name, env, tour, commit.upload, pending)) {
    return;
  }
  if (tour.state != TourState::kReceiving && tour.state != TourState::kBusy) {
    const proto::TourCommit* held = tour.commit ? &tour.commit->commit : nullptr;
    if (held != nullptr && (held->point_count != commit.point_count || held->checksum != commit.checksum ||
                            held->chunk_count != commit.chunk_count)) {
      Refuse(env_name, name, tour,
             Refusal(commit.upload,
                     env_name + "/" + name + " already exists with other content (it holds " +
                         std::to_string(held->point_count) + " points in " + std::to_string(held->chunk_count) +
                         " chunks, checksum " + Crc32Text(held->checksum) + "; this commit declares " +
                         std::to_string(commit.point_count) + " in " + std::to_string(commit.chunk_count) +
                         ", checksum " + Crc32Text(commit.checksum) + "); use a new tour name"),
             pending);
    } else {
      Announce(env_name, name, tour, pending, false);  // a repeated commit: say where the tour stands
    }
  } else if (!MayUpload(env_name, name, tour, commit.upload, pending)) {
    return;
  } else if (const std::string failure = Bind(env_name, name, tour, commit.upload); !failure.empty()) {
    Fail(env_name, name, tour, failure, pending);
  } else if (commit.chunk_count == 0 ||
             commit.chunk_count > static_cast<uint32_t>(options_.limits.max_chunks_per_tour)) {
    Fail(env_name, name, tour,
         "the commit declares " + std::to_string(commit.chunk_count) + " chunks; a tour has 1 to " +
             std::to_string(options_.limits.max_chunks_per_tour) + " (limits.max_chunks_per_tour)",
         pending);
  } else if (commit.point_count > static_cast<uint64_t>(options_.limits.max_tour_points)) {
    Fail(env_name, name, tour,
         "the commit declares " + std::to_string(commit.point_count) + " points, over the limit of " +
             std::to_string(options_.limits.max_tour_points) + " (limits.max_tour_points)",
         pending);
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
                                           std::chrono::duration<double>(options_.limits.commit_timeout_s));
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
bool TourIntake::TakesChunk(const std::string& env_name, const std::string& name, const proto::TourChunk& chunk,
                            Tour& tour, Pending& pending) {
  const uint32_t index = chunk.index;
  if (AsksToReplace(tour, chunk.replace, chunk.upload)) {
    return Supersede(env_name, name, environments_.at(env_name), tour, chunk.upload, pending);
  }
  if (tour.commit && tour.state != TourState::kFailed) {
    if (index == 0 && chunk.upload != tour.commit->commit.upload) {
      uint32_t held = 0;
      try {
        const std::vector<uint8_t> payload = store_.ReadChunk(EnvId(env_name), TourId(name), 0);
        held = Crc32(payload.data(), payload.size());
      } catch (const Error& e) {
        spdlog::error("{}", e.what());
      }
      if (held != chunk.crc32) {
        Refuse(env_name, name, tour,
               Refusal(chunk.upload, env_name + "/" + name +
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
      store_.RemoveTour(EnvId(env_name), TourId(name));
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
void TourIntake::Accept(const std::string& env_name, const std::string& name, Environment& env, Tour& tour,
                        const proto::TourCommit& commit, Pending& pending) {
  tour.pending_commit.reset();
  for (const auto& [index, chunk] : tour.chunks) {
    if (index >= commit.chunk_count) {
      Fail(env_name, name, tour,
           "chunk " + std::to_string(index) + " was received but the commit declares only " +
               std::to_string(commit.chunk_count) + " chunks",
           pending);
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
    Fail(env_name, name, tour,
         "the commit declares " + std::to_string(commit.point_count) + " points but the chunks hold " +
             std::to_string(points),
         pending);
    return;
  }
  if (static_cast<uint32_t>(checksum) != commit.checksum) {
    Fail(env_name, name, tour,
         "checksum mismatch: the commit declares " + Crc32Text(commit.checksum) + ", the chunks give " +
             Crc32Text(static_cast<uint32_t>(checksum)),
         pending);
    return;
  }
  try {
    commit.views.Check();
  } catch (const InputError& e) {
    Fail(env_name, name, tour, std::string("the commit's ") + e.what(), pending);
    return;
  }
  if (stopping_) {
    tour.reason = "the server is shutting down; commit again later";
    tour.state = TourState::kBusy;
    Announce(env_name, name, tour, pending, false);
    return;
  }
  const int active = ActiveTours(environments_);
  if (active >= options_.queue_capacity) {
    tour.state = TourState::kBusy;
    tour.reason = std::to_string(active) + " tours are queued or in progress (queue_capacity " +
                  std::to_string(options_.queue_capacity) + "); commit again later";
    Announce(env_name, name, tour, pending, false);
    return;
  }
  StoredCommit stored{commit, env.last_order + 1, proto::NowNs()};
  try {
    store_.WriteCommit(EnvId(env_name), TourId(name), stored);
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
  if (hooks_.work_added) hooks_.work_added();
}

// Keeps a chunk's decoded points for its tour's detection, or returns null when held_decoded_points would
// be passed.
std::shared_ptr<const PointCloud> TourIntake::Hold(PointCloud&& points) const {
  const int64_t count = static_cast<int64_t>(points.size());
  if (held_points_->fetch_add(count) + count > options_.held_decoded_points) {
    held_points_->fetch_sub(count);
    return nullptr;
  }
  std::shared_ptr<std::atomic<int64_t>> counter = held_points_;
  return std::shared_ptr<const PointCloud>(new PointCloud(std::move(points)), [counter, count](const PointCloud* p) {
    counter->fetch_sub(count);
    delete p;
  });
}

}  // namespace smnet::service
