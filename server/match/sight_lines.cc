#include "server/match/sight_lines.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/error.h"

namespace smnet::match {

void SightOptions::Check() const {
  CheckOptionRange("SightOptions", "voxel_m", voxel_m, 0.005, 1.0);
  CheckOptionRange("SightOptions", "min_points", min_points, 1, 2);
  CheckOptionRange<int64_t>("SightOptions", "max_voxels", max_voxels, 1024, int64_t{1} << 32);
  CheckOptionRange("SightOptions", "pose_spacing_m", pose_spacing_m, 0.0, 10.0);
  CheckOptionRange("SightOptions", "pose_spacing_degrees", pose_spacing_degrees, 0.0, 180.0);
  CheckOptionRange("SightOptions", "max_poses", max_poses, 1, 1'000'000);
  CheckOptionRange("SightOptions", "box_margin_m", box_margin_m, 0.0, 1.0);
  CheckOptionRange("SightOptions", "max_sight_m", max_sight_m, 0.1, 100.0);
  CheckOptionRange("SightOptions", "min_samples", min_samples, 1, kNumPlaceSamples);
}

void ReadOptions(const OptionsNode& node, SightOptions* options) {
  node.Get("voxel_m", &options->voxel_m);
  node.Get("min_points", &options->min_points);
  node.Get("max_voxels", &options->max_voxels);
  node.Get("pose_spacing_m", &options->pose_spacing_m);
  node.Get("pose_spacing_degrees", &options->pose_spacing_degrees);
  node.Get("max_poses", &options->max_poses);
  node.Get("box_margin_m", &options->box_margin_m);
  node.Get("max_sight_m", &options->max_sight_m);
  node.Get("min_samples", &options->min_samples);
  node.Get("require_surface", &options->require_surface);
}

SightLines::SightLines(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& lo,
                       const Eigen::Vector3d& hi, const TourViews& views, const SightOptions& options)
    : options_(options), camera_(views.camera) {
  options.Check();
  views.Check();
  std::vector<const Rigid3d*> kept;
  const double max_angle = options.pose_spacing_degrees * M_PI / 180.0;
  for (const Rigid3d& pose : views.world_from_camera) {
    if (!kept.empty() && (pose.translation - kept.back()->translation).norm() <= options.pose_spacing_m &&
        pose.rotation.angularDistance(kept.back()->rotation) <= max_angle) {
      continue;
    }
    kept.push_back(&pose);
  }
  const size_t used = std::min(kept.size(), static_cast<size_t>(options.max_poses));
  for (size_t k = 0; k < used; ++k) {
    const Rigid3d& pose = *kept[k * kept.size() / used];
    centers_.push_back(pose.translation);
    camera_from_world_.push_back(pose.rotation.toRotationMatrix().transpose());
  }
  const Eigen::Vector3d extent = (hi - lo).cwiseMax(1e-3);
  voxel_m_ = std::max(options.voxel_m, std::cbrt(extent.prod() / static_cast<double>(options.max_voxels)) * 1.001);
  origin_ = lo;
  dims_ = (extent / voxel_m_).array().floor().cast<int>() + 1;
  const int64_t count = int64_t{dims_.x()} * dims_.y() * dims_.z();
  occupied_.assign(static_cast<size_t>((count + 63) / 64), 0);
  // A voxel blocks at its min_points-th point; `once` marks the voxels that hold one point so far.
  std::vector<uint64_t> once(options.min_points > 1 ? occupied_.size() : 0, 0);
  for (const Eigen::Vector3f& p : points) {
    const int64_t v = VoxelOf(p.cast<double>());
    if (v < 0) continue;
    const size_t word = static_cast<size_t>(v) >> 6;
    const uint64_t bit = uint64_t{1} << (v & 63);
    if (options.min_points > 1 && !(once[word] & bit)) {
      once[word] |= bit;
    } else {
      occupied_[word] |= bit;
    }
  }
}

int64_t SightLines::VoxelOf(const Eigen::Vector3d& p) const {
  const Eigen::Array3d g = (p - origin_).array() / voxel_m_;
  if (!(g >= 0.0).all()) return -1;
  const Eigen::Array3i c = g.floor().cast<int>();
  if (!(c < dims_).all()) return -1;
  return Index(c);
}

double SightLines::FirstHit(const Eigen::Vector3d& from, const Eigen::Vector3d& direction, double begin,
                            double end) const {
  // Voxel traversal (Amanatides and Woo): from voxel boundary to voxel boundary, every voxel the segment crosses.
  const Eigen::Vector3d g = (from + begin * direction - origin_) / voxel_m_;
  Eigen::Array3i cell = g.array().floor().cast<int>();
  Eigen::Array3i step;
  Eigen::Array3d next, delta;
  constexpr double kNever = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    step[k] = direction[k] > 0.0 ? 1 : -1;
    if (std::abs(direction[k]) < 1e-12) {
      next[k] = delta[k] = kNever;
      continue;
    }
    const double boundary = direction[k] > 0.0 ? cell[k] + 1.0 : static_cast<double>(cell[k]);
    next[k] = (boundary - g[k]) * voxel_m_ / direction[k];
    delta[k] = voxel_m_ / std::abs(direction[k]);
  }
  double t = 0.0;
  const double length = end - begin;
  while (t <= length) {
    if ((cell >= 0).all() && (cell < dims_).all() && Occupied(Index(cell))) return begin + t;
    int k = 0;
    if (next[1] < next[k]) k = 1;
    if (next[2] < next[k]) k = 2;
    t = next[k];
    cell[k] += step[k];
    next[k] += delta[k];
  }
  return -1.0;
}

bool SightLines::SampleSeen(const Box3& grown, const Eigen::Vector3d& point) const {
  for (size_t i = 0; i < centers_.size(); ++i) {
    if (!camera_.InImage(camera_from_world_[i] * (point - centers_[i]))) continue;
    const Eigen::Vector3d ray = point - centers_[i];
    const double distance = ray.norm();
    if (distance >= options_.max_sight_m) continue;
    const Eigen::Vector3d direction = ray / distance;
    const double entry = SegmentEntry(grown, centers_[i], point) * distance;
    if (entry > 0.0 && FirstHit(centers_[i], direction, 0.0, entry) >= 0.0) continue;
    if (!options_.require_surface || FirstHit(centers_[i], direction, entry, options_.max_sight_m) >= 0.0) {
      return true;
    }
  }
  return false;
}

bool SightLines::PlaceSeen(const Box3& place) const {
  const std::array<Eigen::Vector3d, kNumPlaceSamples> points = PlaceSamplePoints(place);
  Box3 grown = place;
  grown.size.array() += 2.0 * options_.box_margin_m;
  int seen = 0;
  for (int k = 0; k < kNumPlaceSamples; ++k) {
    if (SampleSeen(grown, points[k])) ++seen;
    if (seen >= options_.min_samples) return true;
    if (seen + (kNumPlaceSamples - 1 - k) < options_.min_samples) return false;
  }
  return false;
}

}  // namespace smnet::match
