// Tours delivered the way reconstruction systems deliver them: the frames fused into a truncated signed
// distance volume (TSDF), then the vertices of its marching-cubes mesh with their colours, as a real
// scan's mesh PLY holds them. Open3D 0.16's ScalableTSDFVolume does the fusion, behind a pimpl.
//
// Frames and units: depth in metres along the optical axis, camera frame x right, y down, z forward
// (OpenCV), poses world_from_camera; the vertices are in the world frame, metres.
#pragma once

#include <memory>

#include "common/point_cloud.h"
#include "common/rigid_transform.h"

namespace smnet {
class OptionsNode;
struct PinholeCamera;
}  // namespace smnet

namespace smnet::sim {

struct RgbdFrame;

struct FusionOptions {
  // Edge of a TSDF voxel, metres; the mesh's vertex spacing is about half to one voxel (real scans: 2-5 cm).
  double voxel_length = 0.03;
  // Truncation distance of the signed distance, metres (commonly three voxels).
  double sdf_truncation = 0.09;
  // Depth beyond this is not fused, metres.
  double max_depth = 4.0;
  // Every n-th frame of the tour is fused: consecutive frames overlap, and each costs ~30 ms.
  int every_nth_frame = 2;
  void Check() const;
};
// Reads voxel_length, sdf_truncation, max_depth, every_nth_frame.
void ReadOptions(const OptionsNode& node, FusionOptions* options);

class TsdfFusion {
 public:
  // Throws OptionsError when `options` fails Check().
  TsdfFusion(const PinholeCamera& camera, const FusionOptions& options);
  ~TsdfFusion();
  TsdfFusion(const TsdfFusion&) = delete;
  TsdfFusion& operator=(const TsdfFusion&) = delete;

  // Fuses frame number `index` of the tour when it is one of every_nth_frame; frames must be integrated
  // in order from one thread.
  void Integrate(const RgbdFrame& frame, const Rigid3d& world_from_camera, size_t index);
  // The vertices (with colours) of the fused surface's mesh.
  PointCloud ExtractVertices() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace smnet::sim
