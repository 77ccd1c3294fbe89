// The server's persistent state under its data directory, one folder per tour, every file written
// atomically (temporary file, fsync, rename), so that after a kill -9 each file is either absent or whole:
//
//   envs/<env>/tours/<tour>/upload.json            the upload the tour belongs to (its first stored chunk's)
//   envs/<env>/tours/<tour>/chunks/<index>.chunk   an accepted chunk payload (framed Draco, as received)
//   envs/<env>/tours/<tour>/commit.json            the accepted commit and the tour's place in its environment
//   envs/<env>/tours/<tour>/detections.json        the detector's object map (checkpoint of the slow stage)
//   envs/<env>/tours/<tour>/map.json               the object map with identities (uids)
//   envs/<env>/tours/<tour>/report.json            the change report; its presence marks the tour done
//   envs/<env>/tours/<tour>/failed.json            why the tour failed (its chunks are deleted)
//   envs/<env>/superseded/<order>-<tour>/          a done tour that an upload replaced, moved whole
//
// map.json is written before report.json, so a done tour always has both.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/ids.h"
#include "common/object_map.h"
#include "proto/messages.h"

namespace smnet::service {

// A commit the server accepted: what the client declared and where the tour stands in its environment.
struct StoredCommit {
  proto::TourCommit commit;
  // 1 for the environment's first committed tour, then increasing: the order tours are processed in.
  int64_t order = 0;
  uint64_t committed_ns = 0;
};

// What the data directory holds about one tour.
struct StoredTour {
  EnvId env;
  TourId tour;
  // The upload id of upload.json, when the tour has one.
  std::optional<uint64_t> upload;
  // Indices of the chunks on disk, ascending.
  std::vector<uint32_t> chunks;
  std::optional<StoredCommit> commit;
  bool has_detections = false;
  bool done = false;
  // Set when failed.json exists, or when one of the tour's files could not be read (then it says which).
  std::optional<std::string> failure;
};

class TourStore {
 public:
  // Opens (creating when missing) the data directory; throws InputError naming it when that fails.
  explicit TourStore(std::string data_dir);

  const std::string& data_dir() const { return data_dir_; }
  std::string TourDir(const EnvId& env, const TourId& tour) const;

  void WriteUpload(const EnvId& env, const TourId& tour, uint64_t upload);
  void WriteChunk(const EnvId& env, const TourId& tour, uint32_t index, const std::vector<uint8_t>& payload);
  std::vector<uint8_t> ReadChunk(const EnvId& env, const TourId& tour, uint32_t index) const;
  void WriteCommit(const EnvId& env, const TourId& tour, const StoredCommit& commit);
  void WriteDetections(const EnvId& env, const TourId& tour, const ObjectMap& map);
  ObjectMap ReadDetections(const EnvId& env, const TourId& tour) const;
  // Writes map.json, then report.json: from then on the tour is done.
  void WriteResult(const EnvId& env, const TourId& tour, const ObjectMap& map, const proto::ChangeReport& report);
  ObjectMap ReadMap(const EnvId& env, const TourId& tour) const;
  proto::ChangeReport ReadReport(const EnvId& env, const TourId& tour) const;
  // Writes failed.json, then deletes the tour's chunks and intermediate files.
  void MarkFailed(const EnvId& env, const TourId& tour, const std::string& reason);
  // Deletes everything of the tour (a failed tour that is uploaded again starts clean).
  void RemoveTour(const EnvId& env, const TourId& tour);
  // Moves a done tour whole to envs/<env>/superseded/<order>-<tour>/ in one durable rename, so that after a
  // kill -9 the tour is either still in place or gone from tours/; its report stays there for the record.
  void SupersedeTour(const EnvId& env, const TourId& tour, int64_t order);
  // The largest object uid in the reports of the environment's superseded tours (0 when none), so that uids
  // they gave out are never given to other objects.
  uint64_t SupersededMaxUid(const EnvId& env) const;
  // Deletes envs/<env>/ whole (an environment left with nothing that matters).
  void RemoveEnvironment(const EnvId& env);
  // Bytes of every file under envs/<env>/ (0 when it does not exist).
  int64_t EnvironmentBytes(const EnvId& env) const;

  // Every tour on disk, by environment then tour name, read only (the viewer scans while the service
  // writes); folders whose names are not valid ids are skipped with a warning.
  std::vector<StoredTour> Scan() const;
  // Deletes the leftover temporary files of interrupted writes; only while nothing writes (at start).
  void DeleteInterruptedWrites();
  // The commit of one tour, when commit.json exists; throws Error when it cannot be read.
  std::optional<StoredCommit> ReadCommit(const EnvId& env, const TourId& tour) const;

 private:
  std::string data_dir_;
};

}  // namespace smnet::service
