// The intake state machine of the tours (docs/protocol.md): chunks and commits of every upload, checked
// against the limits, persisted (TourStore) and turned into queued tours, or refused or failed with a
// status that says why; which upload owns a tour name, replacing a done tour, abandoned uploads. It
// neither detects nor matches: it queues, and the workers take the queue (tour_scheduler.h).
//
// A chunk goes through three steps so that decoding needs no lock: Open (locked), Decode (not locked),
// File (locked). Every other method is called with the service's lock held.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "common/point_cloud.h"
#include "proto/messages.h"
#include "server/service/environment_state.h"
#include "server/service/service_options.h"
#include "server/service/tour_pipeline.h"
#include "server/service/tour_store.h"

namespace smnet::service {

class TourIntake {
 public:
  struct Hooks {
    // A detection stream for a tour that starts receiving (ServiceOptions::stream_detection), or null.
    std::function<std::unique_ptr<TourStream>()> start_stream;
    // Called, under the lock, when a tour was queued or a stream got points: a worker may have work.
    std::function<void()> work_added;
  };

  // `store` and `environments` outlive the intake.
  TourIntake(const ServiceOptions& options, TourStore* store, Environments* environments, Hooks hooks);

  // A chunk after Decode: its checksum, its points, and the decoded cloud when it is held for detection.
  struct Decoded {
    uint32_t crc32 = 0;
    uint64_t points = 0;
    std::shared_ptr<const PointCloud> held;
    // The tour's stream when it got the points (Open's stream, or null when it refused them).
    std::shared_ptr<TourStream> stream;
    // Why the chunk fails its tour (a limit, a bad payload, a point that is not finite); empty when it does not.
    std::string failure;
  };

  // Whether tour `chunk.tour` takes the chunk (admitting the tour and starting its stream when new); when
  // it does not, `pending` says why. `stream` gets the tour's stream. Locked.
  bool Open(const proto::TourChunk& chunk, std::shared_ptr<TourStream>* stream, Pending& pending);
  // The checks that need no lock: limits, checksum and the points themselves; a chunk whose checksum
  // matches is decoded, held within held_decoded_points and added to `stream`. Not locked.
  Decoded Decode(const proto::TourChunk& chunk, std::shared_ptr<TourStream> stream) const;
  // Stores an opened and decoded chunk, or fails its tour; a CRC mismatch only drops the chunk. Accepts
  // the tour's waiting commit when the chunk completes it. Locked.
  void File(const proto::TourChunk& chunk, Decoded decoded, Pending& pending);

  // A commit: refused for its limits, accepted when its tour's chunks are all here, or held until the
  // missing ones arrive (limits.commit_timeout_s). Locked.
  void OnCommit(const proto::TourCommit& commit, Pending& pending);
  // Fails commits whose chunks did not arrive in time, sends statuses held back by status_period_s, and
  // forgets abandoned uploads. Locked.
  void Tick(Pending& pending);
  // From now on a complete commit is answered busy; the service's workers stop too. Locked.
  void Stop() { stopping_ = true; }
  bool stopping() const { return stopping_; }

  // The tour's status now; notes that it went out.
  proto::TourStatus MakeStatus(const std::string& env, const std::string& name, Tour& tour) const;
  // Queues the tour's status, or holds it back when one went out less than status_period_s ago.
  void Announce(const std::string& env, const std::string& name, Tour& tour, Pending& pending, bool throttle);
  // Records the failure on disk, drops the tour's chunks and queues its failed status.
  void Fail(const std::string& env, const std::string& name, Tour& tour, const std::string& reason, Pending& pending);

 private:
  void Refuse(const std::string& env, const std::string& name, Tour& tour, const std::string& reason, Pending& pending);
  bool MayUpload(const std::string& env, const std::string& name, Tour& tour, uint64_t upload, Pending& pending);
  void Uncount(const std::string& env, const Tour& tour);
  std::string NoRoom(const std::string& env_name, const Environment& env, int64_t bytes) const;
  void ForgetAbandoned(Pending& pending);
  std::string Bind(const std::string& env, const std::string& name, Tour& tour, uint64_t upload);
  bool Supersede(const std::string& env_name, const std::string& name, Environment& env, Tour& tour, uint64_t upload,
                 Pending& pending);
  Tour* FindOrAdmit(const std::string& env, const std::string& name, uint64_t upload, Pending& pending);
  void Commit(const std::string& env_name, const std::string& name, Environment& env, Tour& tour,
              const proto::TourCommit& commit, Pending& pending);
  bool TakesChunk(const std::string& env_name, const std::string& name, const proto::TourChunk& chunk, Tour& tour,
                  Pending& pending);
  void Accept(const std::string& env_name, const std::string& name, Environment& env, Tour& tour,
              const proto::TourCommit& commit, Pending& pending);
  std::shared_ptr<const PointCloud> Hold(PointCloud&& points) const;

  const ServiceOptions options_;
  TourStore& store_;
  Environments& environments_;
  Hooks hooks_;
  bool stopping_ = false;
  // Points held decoded over all tours; each held chunk gives its count back when it is released.
  std::shared_ptr<std::atomic<int64_t>> held_points_ = std::make_shared<std::atomic<int64_t>>(0);
};

}  // namespace smnet::service
