// Uploading one tour to the smnet server while it is walked (docs/protocol.md, "Tour upload"): points from
// RGB-D frames or ready clouds go through a streaming 3 cm voxel grid, each full batch is published as a
// TourChunk at once, and Finish() commits the tour, answers the server's statuses (re-sends missing chunks,
// commits again when the server is busy) and returns the tour's change report.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "client/rgbd_frame.h"
#include "common/options.h"
#include "common/point_cloud.h"
#include "common/point_cloud_ops.h"
#include "common/rigid_transform.h"
#include "proto/bus.h"
#include "proto/messages.h"
#include "proto/tour_chunks.h"

namespace smnet::client {

struct TourUploaderOptions {
  // The environment and the tour of it being uploaded: names of 1-64 characters of [A-Za-z0-9_.-].
  std::string environment;
  std::string tour;
  // The streaming voxel grid (FirstPointVoxelFilter): one point per 3 cm voxel of the world frame.
  VoxelGridOptions voxel_grid;
  // Whether AddPoints sends its points through the voxel grid (frames always go through it). False sends a
  // cloud that is already on a voxel grid (a generator's tour, a saved map) as it is: the grid would thin
  // it by a quarter where compression moved its points across voxel edges, and the detector's descriptors
  // change with the density.
  bool voxelize_points = true;
  // Frame points more than this far above their camera (world z, metres) are dropped (ceilings).
  double max_height_above_camera = 0.5;
  // Points per chunk (a chunk is published as soon as it is full) and their Draco encoding.
  proto::ChunkingOptions chunking;
  // How long the constructor waits for the server's chunk and commit readers and its status writer, s.
  double server_timeout_s = 10.0;
  // How long Finish() waits for the server's first answer to a commit, and then for the change report
  // of a done tour, seconds.
  double commit_answer_timeout_s = 30.0;
  // Most time from the first commit to a final state (queue, detection and matching), seconds.
  double processing_timeout_s = 3600.0;
  // Before committing, Finish() waits until the server's status counts every chunk sent, or until no
  // status has come for this long, seconds: a commit that overtakes chunks still queued at the server
  // only makes it list them as missing, and they would be sent twice.
  double chunk_settle_s = 1.0;
  // Wait after a `busy` answer before committing again, seconds.
  double busy_retry_s = 5.0;
  // A chunk that the server still lists as missing this long after it was re-sent is sent again, seconds.
  double resend_interval_s = 5.0;
  // Most rounds of re-sending listed chunks before Finish() gives up.
  int max_resend_rounds = 3;
  // Finish() gives up when the server's health samples stop (ServerHealth lease) for this long, seconds.
  double server_lost_timeout_s = 30.0;
  // The upload's id, carried by its chunks and commit (docs/protocol.md, "One name, one content"); 0 draws
  // a random one. Give the same id to the same content (smnet upload hashes its cloud) so that running an
  // interrupted upload again continues it, where a new id would be refused while the first one is fresh.
  uint64_t upload_id = 0;
  // Replace the done tour of this name, which must be its environment's latest (docs/protocol.md,
  // "Replacing a tour"); without it, a name that holds other content is refused.
  bool replace = false;

  // Throws OptionsError naming the field that is out of range or not a valid name.
  void Check() const;
};
// Reads the keys of TourUploaderOptions under their field names; `voxel_grid` and `chunking` are nested
// mappings (common/point_cloud_ops.h, proto/tour_chunks.h).
void ReadOptions(const OptionsNode& node, TourUploaderOptions* options);

// Where an upload stands, for progress displays.
struct UploadProgress {
  enum class Phase {
    // Chunks are being published; `status` is not set.
    kUploading,
    // The tour is committed; `status` is the server's latest status of it.
    kProcessing,
  };
  Phase phase = Phase::kUploading;
  uint32_t chunks_sent = 0;
  uint64_t points_sent = 0;
  uint64_t bytes_sent = 0;
  // Chunks sent again because the server listed them as missing.
  uint32_t chunks_resent = 0;
  proto::TourStatus status;
  // Set for one call when the uploader acts on its own (commits again after a server restart), saying so.
  std::string event;
};

// How an upload ended.
struct UploadResult {
  // kDone or kFailed.
  proto::TourState state = proto::TourState::kFailed;
  // The server's reason when failed; when done without a report, why there is none.
  std::string reason;
  // The environment's change report with tour_b == this tour, when done and it arrived.
  std::optional<proto::ChangeReport> report;
  uint32_t chunk_count = 0;
  uint64_t point_count = 0;
  uint32_t chunks_resent = 0;
  // Commits answered with `busy` and repeated.
  int busy_commits = 0;
};

// One tour's upload on `bus`. Use it from one thread: AddFrame / AddPoints while the tour is walked, then
// Finish() once. The bus must outlive it.
class TourUploader {
 public:
  using ProgressCallback = std::function<void(const UploadProgress&)>;

  // Checks the options, makes the writers and readers and waits up to server_timeout_s for the server;
  // throws OptionsError for bad options and Error "no smnet server on DDS domain N (...) answered within
  // T s" when none answers, so no chunk is written before the server reads them. `progress`, when set,
  // is called after every chunk published and every status received.
  TourUploader(proto::Bus& bus, const TourUploaderOptions& options, ProgressCallback progress = {});
  ~TourUploader();
  TourUploader(const TourUploader&) = delete;
  TourUploader& operator=(const TourUploader&) = delete;

  // Unprojects `frame` (rgbd_frame.h), drops points more than max_height_above_camera above the camera and
  // adds the rest as AddPoints does. Errors as UnprojectFrame and AddPoints.
  void AddFrame(const RgbdFrame& frame, const PinholeCamera& camera, const Rigid3d& world_from_camera);
  // Adds world-frame points (metres): each one whose voxel was not emitted yet is kept (every one without
  // voxelize_points), and every
  // max_points_per_chunk kept points are published as the next chunk. Throws InputError for non-finite
  // points or a colour mode (with or without colours) other than earlier input's, Error when DDS refuses
  // a chunk.
  void AddPoints(const PointCloud& points);
  // Adds the camera poses of points given to AddPoints (an episode's or a reconstruction's trajectory), sent
  // with the commit so that the server knows which space the tour saw (AddFrame adds its own). Throws
  // InputError for bad views (TourViews::Check), a camera other than earlier views', or more than
  // kMaxTourViews poses in all.
  void AddViews(const TourViews& views);

  // Publishes the last partial chunk (an empty tour is one empty chunk), commits, and follows the server's
  // status of the tour until it is final: re-sends the chunks it lists as missing (again after
  // resend_interval_s, and at once when a chunk was dropped for a CRC mismatch, up to max_resend_rounds
  // rounds), commits again busy_retry_s after `busy`, commits again when the server restarted (its health
  // sample's start time changed) or holds fewer chunks than sent without a commit, and on `done` waits for
  // the change report. Returns done, or failed with the server's reason (a refusal of this upload included:
  // docs/protocol.md, "One name, one content"); throws Error naming the bus and the wait when the server does not answer the commit,
  // the tour is not final within processing_timeout_s, chunks stay missing after max_resend_rounds rounds
  // or the server goes away.
  UploadResult Finish();

  uint64_t points_kept() const;
  uint32_t chunks_sent() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace smnet::client
