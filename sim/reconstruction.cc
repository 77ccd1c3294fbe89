#include "sim/reconstruction.h"

#include <cstring>

#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/pipelines/integration/ScalableTSDFVolume.h>

#include "common/error.h"
#include "common/options.h"
#include "sim/renderer.h"

namespace smnet::sim {

void FusionOptions::Check() const {
  CheckOptionRange("FusionOptions", "voxel_length", voxel_length, 0.005, 0.5);
  CheckOptionRange("FusionOptions", "sdf_truncation", sdf_truncation, voxel_length, 10.0 * voxel_length);
  CheckOptionRange("FusionOptions", "max_depth", max_depth, 0.1, 100.0);
  CheckOptionRange("FusionOptions", "every_nth_frame", every_nth_frame, 1, 1000);
}

void ReadOptions(const OptionsNode& node, FusionOptions* options) {
  node.Get("voxel_length", &options->voxel_length);
  node.Get("sdf_truncation", &options->sdf_truncation);
  node.Get("max_depth", &options->max_depth);
  node.Get("every_nth_frame", &options->every_nth_frame);
}

struct TsdfFusion::Impl {
  Impl(const PinholeCamera& camera, const FusionOptions& fusion)
      : options(fusion),
        intrinsic(camera.width, camera.height, camera.fx, camera.fy, camera.cx, camera.cy),
        volume(fusion.voxel_length, fusion.sdf_truncation, open3d::pipelines::integration::TSDFVolumeColorType::RGB8) {
    depth.Prepare(camera.width, camera.height, 1, 4);
    color.Prepare(camera.width, camera.height, 3, 1);
  }
  FusionOptions options;
  open3d::camera::PinholeCameraIntrinsic intrinsic;
  open3d::pipelines::integration::ScalableTSDFVolume volume;
  open3d::geometry::Image depth, color;
};

TsdfFusion::TsdfFusion(const PinholeCamera& camera, const FusionOptions& options) {
  camera.Check();
  options.Check();
  impl_ = std::make_unique<Impl>(camera, options);
}

TsdfFusion::~TsdfFusion() = default;

void TsdfFusion::Integrate(const RgbdFrame& frame, const Rigid3d& world_from_camera, size_t index) {
  if (index % static_cast<size_t>(impl_->options.every_nth_frame) != 0) return;
  if (frame.width != impl_->depth.width_ || frame.height != impl_->depth.height_) {
    throw Error("TsdfFusion: a " + std::to_string(frame.width) + " x " + std::to_string(frame.height) +
                " frame for a " + std::to_string(impl_->depth.width_) + " x " + std::to_string(impl_->depth.height_) +
                " camera");
  }
  std::memcpy(impl_->depth.data_.data(), frame.depth.data(), frame.depth.size() * sizeof(float));
  for (size_t i = 0; i < frame.color.size(); ++i) {
    for (int c = 0; c < 3; ++c) impl_->color.data_[3 * i + c] = frame.color[i][c];
  }
  const auto rgbd = open3d::geometry::RGBDImage::CreateFromColorAndDepth(impl_->color, impl_->depth, 1.0,
                                                                         impl_->options.max_depth, false);
  impl_->volume.Integrate(*rgbd, impl_->intrinsic, world_from_camera.Inverse().ToMatrix());
}

PointCloud TsdfFusion::ExtractVertices() const {
  const auto mesh = impl_->volume.ExtractTriangleMesh();
  PointCloud cloud;
  const bool colored = mesh->vertex_colors_.size() == mesh->vertices_.size();
  cloud.Reserve(mesh->vertices_.size(), true);
  for (size_t i = 0; i < mesh->vertices_.size(); ++i) {
    Rgb rgb(128, 128, 128);
    if (colored) {
      const Eigen::Vector3d c = (mesh->vertex_colors_[i] * 255.0).cwiseMax(0.0).cwiseMin(255.0);
      rgb = Rgb(static_cast<uint8_t>(c.x() + 0.5), static_cast<uint8_t>(c.y() + 0.5), static_cast<uint8_t>(c.z() + 0.5));
    }
    cloud.Add(mesh->vertices_[i].cast<float>(), rgb);
  }
  return cloud;
}

}  // namespace smnet::sim
