// Episodes and datasets on disk, documented in docs/episode_format.md:
//   DATASET/manifest.json                  every episode with its split and seed
//   DATASET/<id>/episode.json              ground truth, trajectories, camera, transform
//   DATASET/<id>/a.drc, b.drc              the two tours' clouds (framed Draco, 14-bit positions)
//   DATASET/<id>/frames_a/, frames_b/      optional: 000000_depth.png (uint16 mm), 000000_color.png
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/episode.h"

namespace smnet::sim {

// Writes `episode` into directory `dir` (created if needed); every file is written atomically.
void WriteEpisode(const Episode& episode, const std::string& dir);

// Reads an episode directory; clouds and frames only when asked. Throws InputError naming the
// file and the field for anything malformed.
Episode ReadEpisode(const std::string& dir, bool load_clouds = true, bool load_frames = false);

struct ManifestEntry {
  std::string id;
  Split split = Split::kTrain;
  uint64_t seed = 0;
};

struct DatasetManifest {
  std::string preset;
  uint64_t seed = 0;
  std::vector<ManifestEntry> episodes;
  // The entries of one split, in manifest order.
  std::vector<ManifestEntry> OfSplit(Split split) const;
};

void WriteManifest(const DatasetManifest& manifest, const std::string& dataset_dir);
DatasetManifest ReadManifest(const std::string& dataset_dir);

// The reader the detector, the matcher and the evaluation use: a dataset directory and its manifest.
class Dataset {
 public:
  explicit Dataset(std::string dir);
  const DatasetManifest& manifest() const { return manifest_; }
  const std::string& dir() const { return dir_; }
  std::vector<ManifestEntry> Episodes(Split split) const { return manifest_.OfSplit(split); }
  Episode Load(const std::string& id, bool load_clouds = true, bool load_frames = false) const;

 private:
  std::string dir_;
  DatasetManifest manifest_;
};

}  // namespace smnet::sim
