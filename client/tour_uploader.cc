#include "client/tour_uploader.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <vector>

#include "client/bus_errors.h"
#include "client/voxel_filter.h"
#include "common/error.h"
#include "common/ids.h"

namespace smnet::client {
namespace {

using Clock = std::chrono::steady_clock;
using proto::TourState;

Clock::duration Seconds(double seconds) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

// Time left until `deadline`, rounded up to whole milliseconds and never negative.
std::chrono::milliseconds Until(Clock::time_point deadline) {
  const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now());
  return std::max(left, std::chrono::milliseconds(0));
}

void CheckOptionName(const char* field, const std::string& value) {
  if (!IsValidName(value)) {
    throw OptionsError(std::string("TourUploaderOptions.") + field + " = '" + value +
                       "': must be 1-64 characters of [A-Za-z0-9_.-], not starting with '.'");
  }
}

// "3, 8, 11" for at most `limit` indices, then "and N more".
std::string JoinIndices(const std::vector<uint32_t>& indices, size_t limit) {
  std::ostringstream text;
  for (size_t i = 0; i < indices.size() && i < limit; ++i) text << (i ? ", " : "") << indices[i];
  if (indices.size() > limit) text << " and " << indices.size() - limit << " more";
  return text.str();
}

// A random nonzero upload id: two uploads, even of one name from one host, never share one.
uint64_t DrawUploadId() {
  std::random_device device;
  uint64_t id = 0;
  while (id == 0) id = (uint64_t{device()} << 32) ^ device();
  return id;
}

bool IsCommitted(TourState state) {
  return state == TourState::kQueued || state == TourState::kDetecting || state == TourState::kMatching ||
         state == TourState::kDone;
}

}  // namespace

void TourUploaderOptions::Check() const {
  CheckOptionName("environment", environment);
  CheckOptionName("tour", tour);
  voxel_grid.Check();
  CheckOptionRange("TourUploaderOptions", "max_height_above_camera", max_height_above_camera, -10.0, 100.0);
  chunking.Check();
  CheckOptionRange("TourUploaderOptions", "server_timeout_s", server_timeout_s, 0.001, 3600.0);
  CheckOptionRange("TourUploaderOptions", "commit_answer_timeout_s", commit_answer_timeout_s, 0.001, 3600.0);
  CheckOptionRange("TourUploaderOptions", "processing_timeout_s", processing_timeout_s, 0.001, 7.0 * 86400.0);
  CheckOptionRange("TourUploaderOptions", "chunk_settle_s", chunk_settle_s, 0.0, 600.0);
  CheckOptionRange("TourUploaderOptions", "busy_retry_s", busy_retry_s, 0.001, 3600.0);
  CheckOptionRange("TourUploaderOptions", "resend_interval_s", resend_interval_s, 0.001, 3600.0);
  CheckOptionRange("TourUploaderOptions", "max_resend_rounds", max_resend_rounds, 0, 1000);
  CheckOptionRange("TourUploaderOptions", "server_lost_timeout_s", server_lost_timeout_s, 0.001, 3600.0);
}

void ReadOptions(const OptionsNode& node, TourUploaderOptions* options) {
  node.Get("environment", &options->environment);
  node.Get("tour", &options->tour);
  if (node.Has("voxel_grid")) LoadOptions(node.Child("voxel_grid"), &options->voxel_grid);
  node.Get("voxelize_points", &options->voxelize_points);
  node.Get("max_height_above_camera", &options->max_height_above_camera);
  if (node.Has("chunking")) LoadOptions(node.Child("chunking"), &options->chunking);
  node.Get("server_timeout_s", &options->server_timeout_s);
  node.Get("commit_answer_timeout_s", &options->commit_answer_timeout_s);
  node.Get("processing_timeout_s", &options->processing_timeout_s);
  node.Get("chunk_settle_s", &options->chunk_settle_s);
  node.Get("busy_retry_s", &options->busy_retry_s);
  node.Get("resend_interval_s", &options->resend_interval_s);
  node.Get("max_resend_rounds", &options->max_resend_rounds);
  node.Get("server_lost_timeout_s", &options->server_lost_timeout_s);
  int64_t upload_id = 0;
  node.Get("upload_id", &upload_id);
  if (upload_id != 0) options->upload_id = static_cast<uint64_t>(upload_id);
  node.Get("replace", &options->replace);
}

struct TourUploader::Impl {
  Impl(proto::Bus& b, const TourUploaderOptions& o, ProgressCallback callback)
      : bus(b),
        options(o),
        progress_callback(std::move(callback)),
        filter(o.voxel_grid),
        chunk_writer(b, Partition(o)),
        commit_writer(b, Partition(o)),
        status_reader(b, Partition(o)),
        report_reader(b, Partition(o)),
        health_reader(b) {}

  // Everything of the tour but the server's health goes in its environment's partition.
  static proto::Partitions Partition(const TourUploaderOptions& o) {
    return {proto::EnvironmentPartition(o.environment)};
  }

  // "lab/t1", for messages.
  std::string Name() const { return options.environment + "/" + options.tour; }
  bool IsOurs(const proto::TourStatus& status) const {
    return status.environment == options.environment && status.tour == options.tour;
  }

  // Why a status of this tour's name means the server will not process this upload, or empty: it refuses
  // this upload by its id, or (once committed) the tour holds other content, whichever upload sent it; a
  // replacing upload waits for the server to supersede that content instead.
  std::string Refused(const proto::TourStatus& status) const {
    const std::string prefix = proto::RefusalPrefix(upload);
    if (status.reason.compare(0, prefix.size(), prefix) == 0) return status.reason.substr(prefix.size());
    if (committed && !options.replace && IsCommitted(status.state) &&
        (status.committed_checksum != commit.checksum || status.committed_points != commit.point_count)) {
      return Name() + " already exists with other content (it holds " + std::to_string(status.committed_points) +
             " points, checksum " + Crc32Text(status.committed_checksum) + "; this upload has " +
             std::to_string(commit.point_count) + ", checksum " + Crc32Text(commit.checksum) +
             "); use a new tour name";
    }
    return {};
  }

  // Whether a status of this tour's name is about this upload: its own, or (once committed) the same
  // content committed by an earlier upload, which makes this one a repeat.
  bool IsAboutUs(const proto::TourStatus& status) const {
    if (!IsOurs(status)) return false;
    if (status.upload == upload) return true;
    return committed && IsCommitted(status.state) && status.committed_checksum == commit.checksum &&
           status.committed_points == commit.point_count;
  }

  void WaitForServer() {
    const Clock::time_point deadline = Clock::now() + Seconds(options.server_timeout_s);
    // The server's status writer of a new environment appears with its first status, so a live server is
    // one that reads uploads and whose health writer is alive.
    if (!chunk_writer.WaitForReaders(1, Until(deadline)) || !commit_writer.WaitForReaders(1, Until(deadline)) ||
        !health_reader.WaitForWriters(1, Until(deadline))) {
      throw NoServerError(bus.options(), options.server_timeout_s);
    }
    // The server's start time, to tell a restart later (its health sample is delivered on matching).
    TakeHealth(std::chrono::milliseconds(500));
  }

  // Reads the servers' health samples; true when one of them started again since its last sample (a
  // restarted server holds the chunks it stored but not a commit it had not accepted yet).
  bool TakeHealth(std::chrono::milliseconds timeout) {
    bool restarted = false;
    for (const proto::ServerHealth& health : health_reader.Take(timeout, 16)) {
      auto [it, first] = server_started_ns.try_emplace(health.server_id, health.started_ns);
      if (!first && it->second != health.started_ns) {
        it->second = health.started_ns;
        restarted = true;
      }
    }
    return restarted;
  }

  void Notify() {
    if (progress_callback) progress_callback(progress);
  }

  // Tells the progress callback what the uploader does on its own.
  void NotifyEvent(const std::string& event) {
    progress.event = event;
    Notify();
    progress.event.clear();
  }

  void Publish(const PointCloud& points) {
    proto::TourChunk chunk = proto::EncodeChunk(options.environment, options.tour,
                                                static_cast<uint32_t>(chunks.size()), points, options.chunking.encode);
    chunk.upload = upload;
    chunk.replace = options.replace;
    chunk_writer.Write(chunk);
    progress.phase = UploadProgress::Phase::kUploading;
    progress.chunks_sent = static_cast<uint32_t>(chunks.size() + 1);
    progress.points_sent += points.size();
    progress.bytes_sent += chunk.payload.size();
    chunks.push_back(std::move(chunk));
    Notify();
  }

  // Adds `points`, through the voxel grid when `voxelize`.
  void Add(const PointCloud& points, bool voxelize) {
    SMNET_CHECK_MSG(!finished, "TourUploader: points added after Finish()");
    points.CheckConsistent();
    const int64_t bad = points.FirstNonFinite();
    if (bad >= 0) throw InputError(Name() + ": point " + std::to_string(bad) + " of the input is not finite");
    if (points.empty()) return;
    if (!has_colors) {
      has_colors = points.HasColors();
    } else if (*has_colors != points.HasColors()) {
      throw InputError(Name() + ": points " + (points.HasColors() ? "with" : "without") +
                       " colours after points " + (*has_colors ? "with" : "without") +
                       " colours; one tour has one colour mode");
    }
    const size_t per_chunk = static_cast<size_t>(options.chunking.max_points_per_chunk);
    for (size_t i = 0; i < points.size(); ++i) {
      if (voxelize && !filter.Insert(points.positions[i])) continue;
      batch.positions.push_back(points.positions[i]);
      if (*has_colors) batch.colors.push_back(points.colors[i]);
      if (batch.size() == per_chunk) {
        Publish(batch);
        batch = PointCloud();
      }
    }
  }

  // Waits until the server's status counts every chunk, or no status came for chunk_settle_s.
  void SettleBeforeCommit() {
    const Clock::time_point give_up = Clock::now() + Seconds(options.commit_answer_timeout_s);
    Clock::time_point quiet_end = Clock::now() + Seconds(options.chunk_settle_s);
    while (Clock::now() < std::min(quiet_end, give_up)) {
      for (const proto::TourStatus& status : status_reader.Take(Until(std::min(quiet_end, give_up)), 16)) {
        if (!IsAboutUs(status)) continue;
        if (status.chunks_received >= chunks.size()) return;
        quiet_end = Clock::now() + Seconds(options.chunk_settle_s);
      }
    }
  }

  void WriteCommit() { commit_writer.Write(commit); }

  // Sends the listed chunks not yet sent again in this round; the first of a round counts a round.
  void Resend(const std::vector<uint32_t>& missing) {
    std::vector<uint32_t> to_send;
    for (uint32_t index : missing) {
      if (!resent_this_round.count(index)) to_send.push_back(index);
    }
    if (to_send.empty()) return;
    if (resent_this_round.empty() && ++resend_rounds > options.max_resend_rounds) {
      throw Error(Name() + ": the server still lists chunks " + JoinIndices(missing, 16) + " as missing after " +
                  std::to_string(options.max_resend_rounds) + " rounds of sending them again (max_resend_rounds)");
    }
    for (uint32_t index : to_send) {
      if (index >= chunks.size()) {
        throw Error(Name() + ": the server lists chunk " + std::to_string(index) + " as missing, but the tour has " +
                    std::to_string(chunks.size()) + " chunks");
      }
      chunk_writer.Write(chunks[index]);
      resent_this_round.insert(index);
      ++progress.chunks_resent;
      last_resend = Clock::now();
    }
    Notify();
  }

  // Throws once the server's health writers have been gone for server_lost_timeout_s.
  void CheckServerAlive(Clock::time_point now, const proto::TourStatus& latest) {
    if (health_reader.MatchedWriters() > 0) {
      health_seen = true;
      health_alive_at = now;
      return;
    }
    if (!health_seen || now - health_alive_at < Seconds(options.server_lost_timeout_s)) return;
    std::string message = "the smnet server on " + DescribeBus(bus.options()) + " went away while " + Name() +
                          " was " + proto::TourStateName(latest.state) + " (no health sample for " +
                          FormatSeconds(options.server_lost_timeout_s) + ")";
    if (latest.state == TourState::kQueued || latest.state == TourState::kDetecting ||
        latest.state == TourState::kMatching) {
      message += "; the committed tour is processed when the server starts again: upload it again to follow it";
    }
    throw Error(message);
  }

  void TakeReports(std::chrono::milliseconds timeout) {
    for (proto::ChangeReport& report : report_reader.Take(timeout, 16)) {
      if (report.environment != options.environment) continue;
      // A replaced tour's earlier report names other content (checksum 0: a report from before replacing).
      if (report.tour_b != options.tour) {
        latest_other_tour = report.tour_b;
      } else if (report.checksum_b == commit.checksum || report.checksum_b == 0) {
        tour_report = std::move(report);
      }
    }
  }

  UploadResult Finish() {
    SMNET_CHECK_MSG(!finished, "TourUploader::Finish called twice");
    finished = true;
    if (!batch.empty() || chunks.empty()) {
      Publish(batch);
      batch = PointCloud();
    }
    SettleBeforeCommit();
    commit.environment = options.environment;
    commit.tour = options.tour;
    commit.chunk_count = static_cast<uint32_t>(chunks.size());
    commit.point_count = progress.points_sent;
    commit.checksum = proto::ChunksChecksum(chunks);
    commit.upload = upload;
    commit.replace = options.replace;
    commit.views = views;
    committed = true;

    UploadResult result;
    result.chunk_count = commit.chunk_count;
    result.point_count = commit.point_count;
    const Clock::time_point processing_deadline = Clock::now() + Seconds(options.processing_timeout_s);
    Clock::time_point commit_time = Clock::now();
    bool answered = false;
    bool recommit_pending = false;
    Clock::time_point recommit_at;
    std::vector<uint32_t> missing;
    Clock::time_point missing_changed = commit_time;
    proto::TourStatus latest;
    latest.state = TourState::kReceiving;
    WriteCommit();
    while (true) {
      const Clock::time_point now = Clock::now();
      if (!answered && now - commit_time > Seconds(options.commit_answer_timeout_s)) {
        throw Error("the smnet server on " + DescribeBus(bus.options()) + " did not answer the commit of " + Name() +
                    " within " + FormatSeconds(options.commit_answer_timeout_s) + " (commit_answer_timeout_s)");
      }
      if (now > processing_deadline) {
        throw Error(Name() + ": still " + proto::TourStateName(latest.state) + " " +
                    FormatSeconds(options.processing_timeout_s) + " after the commit (processing_timeout_s)");
      }
      if (recommit_pending && now >= recommit_at) {
        WriteCommit();
        recommit_pending = false;
        answered = false;
        commit_time = now;
      }
      if (!missing.empty() && now - std::max(last_resend, missing_changed) >= Seconds(options.resend_interval_s)) {
        resent_this_round.clear();
        Resend(missing);
      }
      CheckServerAlive(now, latest);
      // A server that restarted, or one that counts fewer chunks than were sent and lists none missing,
      // does not hold this commit: commit again, and it lists the chunks it lacks.
      const bool restarted = TakeHealth(std::chrono::milliseconds(0));
      const bool commit_lost = IsAboutUs(latest) && latest.state == TourState::kReceiving &&
                               latest.missing_chunks.empty() && latest.chunks_received < commit.chunk_count &&
                               now - commit_time >= Seconds(options.resend_interval_s);
      if (restarted || commit_lost) {
        NotifyEvent(restarted ? "the server restarted; committing " + Name() + " again"
                              : "the server holds " + std::to_string(latest.chunks_received) + " of " +
                                    std::to_string(commit.chunk_count) + " chunks and no commit of " + Name() +
                                    "; committing again");
        WriteCommit();
        answered = false;
        commit_time = now;
        resent_this_round.clear();
        resend_rounds = 0;  // chunks lost while the server was away are not lost resends
        missing.clear();
        latest = proto::TourStatus();
      }
      TakeReports(std::chrono::milliseconds(0));
      for (const proto::TourStatus& status : status_reader.Take(std::chrono::milliseconds(100), 16)) {
        if (!IsOurs(status)) continue;
        if (const std::string refusal = Refused(status); !refusal.empty()) {
          result.state = TourState::kFailed;
          result.reason = refusal;
          result.chunks_resent = progress.chunks_resent;
          return result;
        }
        if (!IsAboutUs(status)) continue;  // another upload's, or a status from before this one
        latest = status;
        progress.phase = UploadProgress::Phase::kProcessing;
        progress.status = status;
        Notify();
        if (status.missing_chunks != missing) missing_changed = Clock::now();
        missing = status.state == TourState::kReceiving ? status.missing_chunks : std::vector<uint32_t>();
        switch (status.state) {
          case TourState::kReceiving:
            if (!missing.empty()) {
              answered = true;
              // A chunk dropped for a CRC mismatch must be sent again even when it was re-sent already.
              if (status.reason.find("CRC mismatch") != std::string::npos) resent_this_round.clear();
              Resend(missing);
            }
            break;
          case TourState::kQueued:
          case TourState::kDetecting:
          case TourState::kMatching:
            answered = true;
            break;
          case TourState::kBusy:
            answered = true;
            if (!recommit_pending) {
              recommit_pending = true;
              recommit_at = Clock::now() + Seconds(options.busy_retry_s);
              ++result.busy_commits;
            }
            break;
          case TourState::kFailed:
            result.state = TourState::kFailed;
            result.reason = status.reason;
            result.chunks_resent = progress.chunks_resent;
            return result;
          case TourState::kDone:
            result.state = TourState::kDone;
            result.chunks_resent = progress.chunks_resent;
            WaitForReport(&result);
            return result;
        }
      }
    }
  }

  void WaitForReport(UploadResult* result) {
    const Clock::time_point deadline = Clock::now() + Seconds(options.commit_answer_timeout_s);
    while (!tour_report && Clock::now() < deadline) TakeReports(std::min(Until(deadline), std::chrono::milliseconds(100)));
    if (tour_report) {
      result->report = tour_report;
      return;
    }
    result->reason = "no change report of " + Name() + " arrived within " +
                     FormatSeconds(options.commit_answer_timeout_s) +
                     (latest_other_tour.empty() ? std::string()
                                                : "; the environment's latest report is of tour " + latest_other_tour);
  }

  proto::Bus& bus;
  const TourUploaderOptions options;
  const ProgressCallback progress_callback;
  FirstPointVoxelFilter filter;
  proto::Writer<proto::TourChunk> chunk_writer;
  proto::Writer<proto::TourCommit> commit_writer;
  proto::Reader<proto::TourStatus> status_reader;
  proto::Reader<proto::ChangeReport> report_reader;
  proto::Reader<proto::ServerHealth> health_reader;

  // Set by the first non-empty input: whether this tour's points carry colours.
  std::optional<bool> has_colors;
  // Kept points not yet published, fewer than max_points_per_chunk.
  PointCloud batch;
  // Every chunk published, by index, kept for re-sending.
  std::vector<proto::TourChunk> chunks;
  UploadProgress progress;
  bool finished = false;
  // This upload's id (every chunk and the commit carry it), and whether `commit` is filled in.
  const uint64_t upload = options.upload_id != 0 ? options.upload_id : DrawUploadId();
  bool committed = false;
  proto::TourCommit commit;
  // The camera poses sent with the commit.
  TourViews views;

  // Appends `more` to the views after checking them; every pose of a tour must share one camera.
  void AddViews(const TourViews& more) {
    more.Check();
    if (more.empty()) return;
    if (!views.empty() && views.camera != more.camera) throw InputError("the views of one tour must share one camera");
    if (views.world_from_camera.size() + more.world_from_camera.size() > kMaxTourViews) {
      throw InputError("a tour has at most " + std::to_string(kMaxTourViews) + " camera poses");
    }
    views.camera = more.camera;
    views.world_from_camera.insert(views.world_from_camera.end(), more.world_from_camera.begin(),
                                   more.world_from_camera.end());
  }

  std::set<uint32_t> resent_this_round;
  int resend_rounds = 0;
  Clock::time_point last_resend;
  bool health_seen = false;
  Clock::time_point health_alive_at;
  // Each server's start time (ServerHealth.started_ns), by server id.
  std::map<std::string, uint64_t> server_started_ns;
  std::optional<proto::ChangeReport> tour_report;
  std::string latest_other_tour;
};

TourUploader::TourUploader(proto::Bus& bus, const TourUploaderOptions& options, ProgressCallback progress) {
  options.Check();
  impl_ = std::make_unique<Impl>(bus, options, std::move(progress));
  impl_->WaitForServer();
}

TourUploader::~TourUploader() = default;

void TourUploader::AddFrame(const RgbdFrame& frame, const PinholeCamera& camera, const Rigid3d& world_from_camera) {
  impl_->Add(UnprojectFrame(frame, camera, world_from_camera, impl_->options.max_height_above_camera), true);
  impl_->AddViews(TourViews{camera, {world_from_camera}});
}

void TourUploader::AddViews(const TourViews& views) { impl_->AddViews(views); }

void TourUploader::AddPoints(const PointCloud& points) { impl_->Add(points, impl_->options.voxelize_points); }

UploadResult TourUploader::Finish() { return impl_->Finish(); }

uint64_t TourUploader::points_kept() const { return impl_->progress.points_sent + impl_->batch.size(); }

uint32_t TourUploader::chunks_sent() const { return static_cast<uint32_t>(impl_->chunks.size()); }

}  // namespace smnet::client
