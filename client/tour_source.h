// The SOURCE argument of `smnet upload` and `smnet report --points`: where a tour's points come from.
//
//   file.ply                a point cloud or mesh's vertices, world frame (common/ply_io.h)
//   file.pcd                a PCL point cloud, world frame (common/pcd_io.h)
//   file.drc                a framed Draco point cloud, world frame (common/draco_codec.h)
//   EPISODE_DIR/a, .../b    a tour of an smnet-sim episode: its RGB-D frames (frames_a/ with the camera and
//                           world_from_camera of episode.json) when they exist, else its cloud (a.drc)
//   DIR or DIR/frames.json  RGB-D frames with poses described by frames.json (docs/formats.md)
//   TUM_DIR                 a TUM RGB-D sequence: rgb.txt, depth.txt and groundtruth.txt (timestamp tx ty
//                           tz qx qy qz qw, world_from_camera), 16-bit depth PNGs at 5000 units per metre;
//                           each depth image takes the colour image and the pose nearest in time (within
//                           0.02 s, as TUM's associate.py), the camera of its Freiburg sensor (freiburg1,
//                           2 or 3 in the folder's name; TUM's ROS defaults otherwise)
//   SCANNET_DIR             a ScanNet-style export (SensReader): color/N.jpg, depth/N.png (16-bit, mm),
//                           pose/N.txt (4 x 4 world_from_camera; frames with a non-finite pose are
//                           skipped, as ScanNet marks lost tracking), intrinsic/intrinsic_depth.txt and
//                           intrinsic_color.txt (4 x 4), and the colour images' size from the first one
//
// Every world frame is the source's own: smnet needs z up (gravity along -z) in metres, so a sequence whose
// world is not must be turned before it is uploaded.
#pragma once

#include <string>
#include <vector>

#include "client/rgbd_frame.h"
#include "common/point_cloud.h"
#include "common/point_cloud_ops.h"
#include "common/rigid_transform.h"
#include "common/tour_views.h"

namespace smnet::client {

// One RGB-D frame on disk: a 16-bit depth PNG, an 8-bit colour PNG or JPEG, and the camera pose.
struct FrameFiles {
  std::string depth_png;
  std::string color_image;
  Rigid3d world_from_camera;
};

struct TourSource {
  enum class Kind { kPly, kPcd, kDrc, kEpisodeFrames, kEpisodeCloud, kFrames, kTum, kScanNet };
  Kind kind = Kind::kPly;
  // What it is, for logs: "episode data/demo/test-00000 tour a: 812 RGB-D frames".
  std::string description;
  // The cloud file of kPly, kPcd, kDrc and kEpisodeCloud.
  std::string cloud_path;
  // The depth camera and the frames of the kinds with frames.
  PinholeCamera camera;
  std::vector<FrameFiles> frames;
  // Depth PNG values per metre: 1000 (millimetres), 5000 for TUM RGB-D.
  double depth_units_per_m = 1000.0;
  // Set when the colour images have a camera of their own (ScanNet: 1296 x 968 colour, 640 x 480 depth):
  // each depth pixel takes the colour pixel its ray meets, the two cameras sharing centre and axes.
  bool has_color_camera = false;
  PinholeCamera color_camera;

  // kEpisodeCloud: the camera poses its cloud was fused from (the episode's device_world_from_camera).
  std::vector<Rigid3d> cloud_world_from_camera;

  bool HasFrames() const {
    return kind == Kind::kEpisodeFrames || kind == Kind::kFrames || kind == Kind::kTum || kind == Kind::kScanNet;
  }
  // The camera and poses an upload sends with the tour (common/tour_views.h): the frames' poses, an
  // episode cloud's, none for a plain cloud file.
  TourViews Views() const;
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

// Reads one frame of `source` as depth in millimetres and colour at each depth pixel; throws InputError
// naming an image that cannot be read or does not fit the source's camera.
RgbdFrame ReadFrame(const TourSource& source, const FrameFiles& files);

// The points of any source as an upload would send them: a cloud as it is, frames unprojected, dropped
// above max_height_above_camera and thinned by a FirstPointVoxelFilter.
PointCloud LoadSourcePoints(const TourSource& source, const VoxelGridOptions& voxel_grid,
                            double max_height_above_camera);

}  // namespace smnet::client
