// Options of the smnet server (configs/server.yaml): where it keeps its data, which models it runs, how
// much work it takes on, and the limits it holds every upload to.
#pragma once

#include <cstdint>
#include <string>

#include "common/draco_codec.h"
#include "common/options.h"
#include "server/match/change_states.h"

namespace smnet::service {

// What one upload may be; anything beyond is refused with a status naming the limit.
struct UploadLimits {
  // Largest chunk payload, bytes (the protocol's chunks are at most a few MiB).
  int64_t max_chunk_bytes = int64_t{8} << 20;
  // Most chunks of one tour.
  int max_chunks_per_tour = 4096;
  // Most points of one tour (a paper-size tour has about 2M).
  int64_t max_tour_points = 20'000'000;
  // Most environments, and most tours of one environment, the server takes on; uploads that would start
  // more fail with a status naming the limit, so that a client cannot fill the server's memory and disk.
  int max_environments = 1024;
  int max_tours_per_environment = 100'000;
  // Most time one tour may spend in detection, seconds: a tour still detecting then fails with a reason,
  // so that no content occupies a worker for longer (a 2M-point tour takes 3.6 s on 2 cores with the lean engine, 10 s with LibTorch).
  double max_detection_s = 60.0;
  // A commit whose chunks have not all arrived after this fails, seconds.
  double commit_timeout_s = 60.0;
  // A tour that is still receiving belongs to the upload of its first chunk; another upload of that name is
  // refused until the owner has sent nothing for this long, seconds (then the owner's chunks are deleted and
  // the name is the newcomer's). Long enough for a device that uploads while it walks.
  double upload_idle_s = 300.0;
  // A tour whose commit the server never accepted (still receiving, or failed before it), silent for this
  // long, is forgotten with its files, and its environment with it when that holds nothing else, seconds:
  // an abandoned upload keeps neither disk space nor a place under max_environments.
  double abandoned_upload_s = 3600.0;
  // Most bytes all environments, and one environment, may keep in the data directory (0: no budget); a chunk
  // that would pass either fails its tour with a reason naming the limit. Counted from the files at start,
  // then as chunks are stored and deleted.
  int64_t max_stored_bytes = 0;
  int64_t max_environment_bytes = 0;
  // Least free space the data directory's file system keeps, bytes (0: none); a chunk that would leave less
  // fails its tour, so that the server never fills the disk it shares.
  int64_t min_free_bytes = int64_t{1} << 30;

  void Check() const;
};
void ReadOptions(const OptionsNode& node, UploadLimits* options);

struct ServiceOptions {
  // Root of the server's persistent state; created when missing.
  std::string data_dir = "var/smnet";
  // Names this server in its health samples.
  std::string server_id = "smnet-server";
  // Detector model file, and the options file and section of its inference options.
  std::string detector_model = "models/detector-homes-2026.pt";
  std::string detector_config = "configs/detector.yaml";
  std::string detector_section = "detector";
  // "h-l2" or a learned matcher model file (models/matcher-*.pt).
  std::string matcher = "models/matcher-smnet.pt";
  // Tours processed at once (each of another environment), each with its own detector.
  int tour_workers = 1;
  // Threads that run a tour's detection windows in parallel: LibTorch's, OpenBLAS's and the lean engine's TBB
  // arena, sized together (0: every core).
  int detector_threads = 0;
  // Points of received chunks kept decoded in memory until their tour is processed, over all tours, so that
  // detection does not decode them again (15 bytes a point: 4M points hold 57 MiB; 0 keeps none). Chunks
  // beyond it, and every chunk after a restart, are decoded again from disk.
  int64_t held_decoded_points = 4'000'000;
  // Detect a tour while its chunks arrive (detect::DetectionStream): windows whose points are complete run
  // before the commit, and at the commit only the rest run. A tour with a chunk not held decoded (see
  // held_decoded_points) is detected whole at its commit. The stream's points are binned once more (about
  // 25 bytes a point while the tour is received).
  bool stream_detection = true;
  // Committed tours waiting or in progress, over all environments, beyond which a commit is refused as busy.
  int queue_capacity = 16;
  // Period of the health sample, seconds.
  double health_period_s = 2.0;
  // Least time between two progress statuses of one tour, seconds.
  double status_period_s = 0.25;
  UploadLimits limits;
  DecodeLimits decode;
  // The change step: the tours' geometry, the objects' alignment, its verification on the structure, and
  // the change of every object.
  match::ChangeStepOptions change_step;

  void Check() const;
};
// Reads the `service` section: the scalar fields above and the nested mappings limits, decode, and the
// change step's geometry, alignment, registration and change.
void ReadOptions(const OptionsNode& node, ServiceOptions* options);

}  // namespace smnet::service
