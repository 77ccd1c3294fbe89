// The messages of the smnet protocol as plain C++ values, one per DDS type of proto/smnet.idl, so the
// server and the client library speak it without seeing a DDS header. Units and frames as in the IDL:
// metres and radians, z up, times in nanoseconds since the Unix epoch.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/box3.h"
#include "common/object_state.h"
#include "common/tour_views.h"

namespace smnet::proto {

// Nanoseconds since the Unix epoch, now.
uint64_t NowNs();

// One piece of a tour upload: a framed Draco point cloud (common/draco_codec.h) of some of its points.
struct TourChunk {
  std::string environment;
  std::string tour;
  uint32_t index = 0;
  // CRC-32 (common Crc32) of payload.
  uint32_t crc32 = 0;
  // Id of the upload this chunk is part of (docs/protocol.md, "One name, one content").
  uint64_t upload = 0;
  // The upload replaces the done tour of this name, which must be its environment's latest.
  bool replace = false;
  std::vector<uint8_t> payload;
};

// The end of an upload: the server processes the tour once it holds chunks 0 .. chunk_count - 1.
struct TourCommit {
  std::string environment;
  std::string tour;
  uint32_t chunk_count = 0;
  uint64_t point_count = 0;
  // CRC-32 over the chunk payloads concatenated in index order (ChunksChecksum).
  uint32_t checksum = 0;
  // Id of the upload, and whether it replaces the tour, as its chunks'.
  uint64_t upload = 0;
  bool replace = false;
  // The camera and its poses over the tour; empty for a plain cloud.
  TourViews views;
};

enum class TourState : uint8_t { kReceiving, kQueued, kDetecting, kMatching, kDone, kFailed, kBusy };
// "receiving", "queued", "detecting", "matching", "done", "failed", "busy".
const char* TourStateName(TourState state);
// True for the states after which the server sends nothing more about the tour unless it is sent again.
inline bool IsFinal(TourState state) {
  return state == TourState::kDone || state == TourState::kFailed || state == TourState::kBusy;
}

struct TourStatus {
  std::string environment;
  std::string tour;
  TourState state = TourState::kReceiving;
  // Fraction of the current state done, 0 to 1.
  float progress = 0.0f;
  uint32_t chunks_received = 0;
  // Chunks a commit declared that have not arrived, ascending (at most kMaxListedMissing).
  std::vector<uint32_t> missing_chunks;
  std::string reason;
  uint64_t stamp_ns = 0;
  // The upload the tour belongs to (its first chunk's, then its commit's) and, once committed, the point
  // count and checksum the server holds for it (0 before): an upload whose own differ was refused.
  uint64_t upload = 0;
  uint64_t committed_points = 0;
  uint32_t committed_checksum = 0;
};
constexpr size_t kMaxListedMissing = 1024;

// "00000000deadbeef": an upload id as messages print it (16 hex digits).
std::string UploadIdText(uint64_t upload);
// "refused upload 00000000deadbeef: ", how the reason of a status that refuses a chunk or commit of
// `upload` starts (16 hex digits): its client, and only it, takes such a status as its answer.
std::string RefusalPrefix(uint64_t upload);

// One object of a change report; boxes in the frame of the report's tour_b. An unobserved object has the
// box of the tour that saw it: `before` when only tour_a did, `after` when only tour_b did.
struct ObjectChange {
  uint64_t uid = 0;
  std::string label;
  ObjectState state = ObjectState::kUnchanged;
  // Its box in tour_a mapped into tour_b's frame; absent for added objects.
  bool has_before = false;
  Box3 before;
  // Its box in tour_b; absent for removed objects.
  bool has_after = false;
  Box3 after;
  // after.center - before.center for matched objects, metres; zero otherwise.
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();
  // Detection score, 0 to 1.
  double confidence = 0.0;
};

// What changed in an environment between its two latest tours; tour_a is empty for a first tour.
struct ChangeReport {
  std::string environment;
  std::string tour_a;
  std::string tour_b;
  // The checksum of tour_b's committed content (TourCommit.checksum): a replaced tour's reports differ in it.
  uint32_t checksum_b = 0;
  // Whether the transform from tour_a's frame to tour_b's could be estimated (identity when not).
  bool aligned = false;
  double b_from_a_yaw = 0.0;
  Eigen::Vector3d b_from_a_translation = Eigen::Vector3d::Zero();
  std::vector<ObjectChange> objects;
  uint64_t stamp_ns = 0;
};

enum class QueryKind : uint8_t { kLabel, kUid, kChangesSince };

// A question about an environment's objects; the reply carries the same (client, correlation_id).
struct ObjectQuery {
  std::string client;
  uint64_t correlation_id = 0;
  std::string environment;
  QueryKind kind = QueryKind::kLabel;
  std::string label;
  uint64_t uid = 0;
  std::string since_tour;
};

// Where an object is and was, in the frame of the environment's latest tour.
struct ObjectLocation {
  uint64_t uid = 0;
  std::string label;
  // Its state in the last tour that changed it (a first sighting is "added"); unobserved while the latest
  // tours did not see its place, and then `now` is where it was last seen.
  ObjectState state = ObjectState::kAdded;
  // False once removed: then `now` is where it was last seen. An unobserved object stays present.
  bool present = true;
  Box3 now;
  std::string now_tour;
  bool has_was = false;
  Box3 was;
  std::string was_tour;
  std::string changed_tour;
  uint64_t changed_ns = 0;
};

struct ObjectQueryReply {
  std::string client;
  uint64_t correlation_id = 0;
  bool ok = false;
  // Why the query failed, when !ok.
  std::string error;
  std::vector<ObjectLocation> objects;
};

struct ServerHealth {
  std::string server_id;
  std::string version;
  // "name version" of each loaded model.
  std::vector<std::string> models;
  uint32_t queue_depth = 0;
  uint32_t queue_capacity = 0;
  std::vector<std::string> environments;
  uint64_t started_ns = 0;
  uint64_t stamp_ns = 0;
};

}  // namespace smnet::proto
