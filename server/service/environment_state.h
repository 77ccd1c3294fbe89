// What the service holds in memory of each environment and tour, shared by its parts: the intake state
// machine (tour_intake.h), recovery (recovery.h), the scheduler (tour_scheduler.h) and the pipeline that
// the workers run (service.cc, tour_pipeline.h). Plain data: the service's one lock guards all of it.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/object_map.h"
#include "common/point_cloud.h"
#include "common/rigid_transform.h"
#include "proto/messages.h"
#include "server/service/object_history.h"
#include "server/service/tour_pipeline.h"
#include "server/service/tour_store.h"

namespace smnet::service {

using Clock = std::chrono::steady_clock;

struct ChunkRecord {
  uint32_t crc32 = 0;
  uint64_t bytes = 0;
  uint64_t points = 0;
};

struct Tour {
  proto::TourState state = proto::TourState::kReceiving;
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
  // Committed tours not yet done or failed, in order; while `running`, the head is being processed (or a
  // worker runs a tour's stream).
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

  // Makes `name` the latest done tour, with its map (uids given), report and the transform from the
  // reference's frame to its own. A tour that did not align with the reference (it saw nothing, or nothing
  // the reference saw) reports every known object unobserved but does not become the reference, so that
  // those objects keep their uids and places for the next tour; it does when the reference holds no object,
  // since then nothing is lost, and its frame is taken as the reference's.
  void Complete(const std::string& name, ObjectMap map, proto::ChangeReport report, const Yaw3d& b_from_a);
};

// Environments by name.
using Environments = std::map<std::string, Environment>;

// Messages gathered under the service's lock and sent (Outbox) after it is released.
struct Pending {
  std::vector<proto::TourStatus> statuses;
  std::vector<proto::ChangeReport> reports;
  // Environments forgotten since (TourIntake::ForgetAbandoned), whose samples the outbox may drop.
  std::vector<std::string> forgotten;
};

// Committed tours not yet done or failed over all environments: every queue holds them until they end.
int ActiveTours(const Environments& environments);

double SecondsSince(Clock::time_point then);

}  // namespace smnet::service
