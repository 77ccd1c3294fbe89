// The SOURCE argument of `smnet upload` and `smnet report --points`: where a tour's points come from.
//
//   file.ply                a point cloud, world frame (common/ply_io.h)
//   file.drc                a framed Draco point cloud, world frame (common/draco_codec.h)
//   EPISODE_DIR/a, .../b    a tour of an smnet-sim episode: its RGB-D frames (frames_a/ with the camera and
//                           world_from_camera of episode.json) when they exist, else its cloud (a.drc)
//   DIR or DIR/frames.json  RGB-D frames with poses described by frames.json (docs/formats.md)
#pragma once

#include <string>
#include <vector>

#include "client/rgbd_frame.h"
#include "common/point_cloud.h"
#include "common/point_cloud_ops.h"
#include "common/rigid_transform.h"

namespace smnet::client {

// One RGB-D frame on disk: a 16-bit depth PNG in millimetres, an 8-bit RGB PNG, and the camera pose.
struct FrameFiles {
  std::string depth_png;
  std::string color_png;
  Rigid3d world_from_camera;
};

struct TourSource {
  enum class Kind { kPly, kDrc, kEpisodeFrames, kEpisodeCloud, kFrames };
  Kind kind = Kind::kPly;
  // What it is, for logs: "episode data/demo/test-00000 tour a: 812 RGB-D frames".
  std::string description;
  // The cloud file of kPly, kDrc and kEpisodeCloud.
  std::string cloud_path;
  // The camera and frames of kEpisodeFrames and kFrames.
  PinholeCamera camera;
  std::vector<FrameFiles> frames;

  bool HasFrames() const { return kind == Kind::kEpisodeFrames || kind == Kind::kFrames; }
};

// Works out which form `source` is and checks that its files exist (every frame's PNGs included), without
// reading clouds or images. Throws InputError naming the path: a missing file, a malformed episode.json or
// frames.json, or a path that is none of the forms.
TourSource ResolveTourSource(const std::string& source);

// The camera and frames that a frames.json describes; relative PNG paths are relative to its folder.
// Throws InputError naming the file and the JSON path for anything malformed or a PNG that does not exist.
TourSource ReadFramesJson(const std::string& path);

// The cloud of a source without frames; throws InputError naming the file.
PointCloud ReadSourceCloud(const TourSource& source);

// Reads one frame's PNGs; throws InputError naming a PNG that cannot be read or does not fit `camera`.
RgbdFrame ReadFrame(const FrameFiles& files, const PinholeCamera& camera);

// The points of any source as an upload would send them: a cloud as it is, frames unprojected, dropped
// above max_height_above_camera and thinned by a FirstPointVoxelFilter.
PointCloud LoadSourcePoints(const TourSource& source, const VoxelGridOptions& voxel_grid,
                            double max_height_above_camera);

}  // namespace smnet::client
