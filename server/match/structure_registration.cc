#include "server/match/structure_registration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <pcl/common/centroid.h>
#include <pcl/features/fpfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <pcl/search/kdtree.h>

#include "common/angles.h"
#include "common/error.h"

namespace smnet::match {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;

// Fewer downsampled points than this give no usable features.
constexpr size_t kMinPoints = 50;

// The points between min_height_m and max_height_m above the lowest point (the floor, which fits any yaw
// and any horizontal shift, and the ceiling are left out), one per voxel.
Cloud::Ptr Downsample(const PointCloud& points, double voxel_size, double min_height, double max_height) {
  Cloud::Ptr full(new Cloud);
  if (points.empty()) return full;
  float floor_z = points.positions[0].z();
  for (const Eigen::Vector3f& p : points.positions) floor_z = std::min(floor_z, p.z());
  full->reserve(points.size());
  for (const Eigen::Vector3f& p : points.positions) {
    const double height = p.z() - floor_z;
    if (height >= min_height && height <= max_height) full->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  }
  Cloud::Ptr reduced(new Cloud);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(full);
  const float leaf = static_cast<float>(voxel_size);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.filter(*reduced);
  return reduced;
}

Features::Ptr DescribeStructure(const Cloud::Ptr& cloud, const StructureRegistrationOptions& options) {
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> estimate_normals;
  estimate_normals.setInputCloud(cloud);
  estimate_normals.setSearchMethod(tree);
  estimate_normals.setRadiusSearch(options.normal_radius_m);
  estimate_normals.compute(*normals);
  Features::Ptr features(new Features);
  pcl::FPFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> estimate_features;
  estimate_features.setInputCloud(cloud);
  estimate_features.setInputNormals(normals);
  estimate_features.setSearchMethod(tree);
  estimate_features.setRadiusSearch(options.feature_radius_m);
  estimate_features.compute(*features);
  return features;
}

// The gravity-aligned part of a 4 x 4 rigid transform: its yaw and its translation.
Yaw3d ToYaw(const Eigen::Matrix4f& m) {
  return Yaw3d(std::atan2(static_cast<double>(m(1, 0)), static_cast<double>(m(0, 0))), m.block<3, 1>(0, 3).cast<double>());
}

// The fraction of `a`'s points within `distance` of `b`'s after `b_from_a`, and their rms distance.
void Support(const Cloud& a, const pcl::KdTreeFLANN<pcl::PointXYZ>& b_tree, const Yaw3d& b_from_a, double distance,
             StructureRegistrationResult* result) {
  std::vector<int> index(1);
  std::vector<float> squared(1);
  size_t inliers = 0;
  double sum = 0.0;
  for (const pcl::PointXYZ& p : a.points) {
    const Eigen::Vector3d q = b_from_a * Eigen::Vector3d(p.x, p.y, p.z);
    const pcl::PointXYZ moved(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()));
    if (b_tree.nearestKSearch(moved, 1, index, squared) == 1 && squared[0] <= distance * distance) {
      ++inliers;
      sum += squared[0];
    }
  }
  result->inlier_fraction = a.empty() ? 0.0 : static_cast<double>(inliers) / static_cast<double>(a.size());
  result->rms_m = inliers > 0 ? std::sqrt(sum / static_cast<double>(inliers)) : 0.0;
}

// `candidate` (a 4 x 4 b_from_a) refined by ICP from coarse to fine: correspondences up to 4, 2, then 1
// times the inlier distance.
Eigen::Matrix4f RefineByIcp(const Cloud::Ptr& a, const Cloud::Ptr& b, Eigen::Matrix4f candidate,
                            const StructureRegistrationOptions& options) {
  if (options.icp_iterations == 0) return candidate;
  Cloud aligned;
  for (const double scale : {4.0, 2.0, 1.0}) {
    pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
    icp.setInputSource(a);
    icp.setInputTarget(b);
    icp.setMaxCorrespondenceDistance(scale * options.inlier_distance_m);
    icp.setMaximumIterations(options.icp_iterations);
    icp.align(aligned, candidate);
    if (icp.hasConverged()) candidate = icp.getFinalTransformation();
  }
  return candidate;
}

// The 4 x 4 matrix of a gravity-aligned transform.
Eigen::Matrix4f ToMatrix(const Yaw3d& b_from_a) {
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  const float c = static_cast<float>(std::cos(b_from_a.yaw)), s = static_cast<float>(std::sin(b_from_a.yaw));
  m(0, 0) = c;
  m(0, 1) = -s;
  m(1, 0) = s;
  m(1, 1) = c;
  m.block<3, 1>(0, 3) = b_from_a.translation.cast<float>();
  return m;
}

}  // namespace

void StructureRegistrationOptions::Check() const {
  CheckOptionRange("StructureRegistrationOptions", "min_height_m", min_height_m, 0.0, max_height_m);
  CheckOptionPositive("StructureRegistrationOptions", "max_height_m", max_height_m);
  CheckOptionPositive("StructureRegistrationOptions", "voxel_size_m", voxel_size_m);
  CheckOptionPositive("StructureRegistrationOptions", "normal_radius_m", normal_radius_m);
  CheckOptionPositive("StructureRegistrationOptions", "feature_radius_m", feature_radius_m);
  CheckOptionRange("StructureRegistrationOptions", "ransac_iterations", ransac_iterations, 1, 10'000'000);
  CheckOptionPositive("StructureRegistrationOptions", "inlier_distance_m", inlier_distance_m);
  CheckOptionRange("StructureRegistrationOptions", "min_inlier_fraction", min_inlier_fraction, 0.0, 1.0);
  CheckOptionRange("StructureRegistrationOptions", "icp_iterations", icp_iterations, 0, 10'000);
  CheckOptionRange("StructureRegistrationOptions", "confident_inlier_fraction", confident_inlier_fraction,
                   min_inlier_fraction, 1.0);
}

void ReadOptions(const OptionsNode& node, StructureRegistrationOptions* options) {
  node.Get("min_height_m", &options->min_height_m);
  node.Get("max_height_m", &options->max_height_m);
  node.Get("voxel_size_m", &options->voxel_size_m);
  node.Get("normal_radius_m", &options->normal_radius_m);
  node.Get("feature_radius_m", &options->feature_radius_m);
  node.Get("ransac_iterations", &options->ransac_iterations);
  node.Get("inlier_distance_m", &options->inlier_distance_m);
  node.Get("min_inlier_fraction", &options->min_inlier_fraction);
  node.Get("icp_iterations", &options->icp_iterations);
  node.Get("refine_object_alignment", &options->refine_object_alignment);
  node.Get("confident_inlier_fraction", &options->confident_inlier_fraction);
  int seed = static_cast<int>(options->seed);
  node.Get("seed", &seed);
  if (seed < 0) throw OptionsError(node.Where("seed") + "must be >= 0");
  options->seed = static_cast<unsigned>(seed);
}

std::string StructureRegistrationResult::BriefReport() const {
  char text[192];
  if (!ok) {
    std::snprintf(text, sizeof(text), "structure registration failed (%.0f%% of A's points on B's structure)",
                  100.0 * inlier_fraction);
  } else {
    std::snprintf(text, sizeof(text),
                  "structure b_from_a: yaw %.3f deg, translation (%.3f, %.3f, %.3f) m; %.0f%% of A's points on B's "
                  "structure, rms %.3f m",
                  b_from_a.yaw * kRadiansToDegrees, b_from_a.translation.x(), b_from_a.translation.y(),
                  b_from_a.translation.z(), 100.0 * inlier_fraction, rms_m);
  }
  return text;
}

struct StructureRegistration::Impl {
  StructureRegistrationOptions options;
  Cloud::Ptr a, b;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree_b;
  // Register()'s result once computed: it depends on the clouds alone.
  mutable std::optional<StructureRegistrationResult> registered;

  bool Usable() const { return a->size() >= kMinPoints && b->size() >= kMinPoints; }

  // The support of `candidate`, ok when enough of A lies on B.
  StructureRegistrationResult Score(const Eigen::Matrix4f& candidate) const {
    StructureRegistrationResult result;
    result.b_from_a = ToYaw(candidate);
    Support(*a, tree_b, result.b_from_a, options.inlier_distance_m, &result);
    result.ok = result.inlier_fraction >= options.min_inlier_fraction;
    return result;
  }
};

StructureRegistration::StructureRegistration(const PointCloud& a, const PointCloud& b,
                                             const StructureRegistrationOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->options = options;
  impl_->a = Downsample(a, options.voxel_size_m, options.min_height_m, options.max_height_m);
  impl_->b = Downsample(b, options.voxel_size_m, options.min_height_m, options.max_height_m);
  if (!impl_->b->empty()) impl_->tree_b.setInputCloud(impl_->b);
}

StructureRegistration::~StructureRegistration() = default;
StructureRegistration::StructureRegistration(StructureRegistration&&) noexcept = default;
StructureRegistration& StructureRegistration::operator=(StructureRegistration&&) noexcept = default;

StructureRegistrationResult StructureRegistration::Register() const {
  if (!impl_->registered) impl_->registered = RegisterFromScratch();
  return *impl_->registered;
}

StructureRegistrationResult StructureRegistration::RegisterFromScratch() const {
  const StructureRegistrationOptions& options = impl_->options;
  StructureRegistrationResult result;
  if (!impl_->Usable()) return result;
  const Cloud::Ptr& cloud_a = impl_->a;
  const Cloud::Ptr& cloud_b = impl_->b;
  const Features::Ptr features_a = DescribeStructure(cloud_a, options);
  const Features::Ptr features_b = DescribeStructure(cloud_b, options);

  std::srand(options.seed);  // PCL's sample consensus draws with std::rand
  pcl::SampleConsensusPrerejective<pcl::PointXYZ, pcl::PointXYZ, pcl::FPFHSignature33> ransac;
  ransac.setInputSource(cloud_a);
  ransac.setSourceFeatures(features_a);
  ransac.setInputTarget(cloud_b);
  ransac.setTargetFeatures(features_b);
  ransac.setMaximumIterations(options.ransac_iterations);
  ransac.setNumberOfSamples(3);
  ransac.setCorrespondenceRandomness(5);
  ransac.setSimilarityThreshold(0.8f);
  ransac.setMaxCorrespondenceDistance(options.inlier_distance_m);
  ransac.setInlierFraction(static_cast<float>(options.min_inlier_fraction));
  Cloud aligned;
  ransac.align(aligned);
  if (!ransac.hasConverged()) return result;
  // Rooms are nearly symmetric under quarter turns, and RANSAC may settle on a turned copy of the true
  // transform: each quarter turn of its result about B's centroid is refined by ICP, the best supported kept.
  const Eigen::Matrix4f found = ransac.getFinalTransformation();
  Eigen::Vector4f centroid_b, centroid_a;
  pcl::compute3DCentroid(*cloud_b, centroid_b);
  pcl::compute3DCentroid(aligned, centroid_a);
  for (int turn = 0; turn < 8; ++turn) {
    // Turns about B's centroid and about the centroid of A as RANSAC placed it.
    const Eigen::Vector3f pivot = (turn < 4 ? centroid_b : centroid_a).head<3>();
    Eigen::Affine3f spin = Eigen::Affine3f::Identity();
    spin.translate(pivot);
    spin.rotate(Eigen::AngleAxisf(static_cast<float>((turn % 4) * M_PI / 2), Eigen::Vector3f::UnitZ()));
    spin.translate(-pivot);
    const StructureRegistrationResult tried = impl_->Score(RefineByIcp(cloud_a, cloud_b, spin.matrix() * found, options));
    if (turn == 0 || tried.inlier_fraction > result.inlier_fraction) result = tried;
  }
  if (!result.ok) result.b_from_a = Yaw3d();
  return result;
}

StructureRegistrationResult StructureRegistration::Refine(const Yaw3d& initial) const {
  if (!impl_->Usable()) return StructureRegistrationResult();
  StructureRegistrationResult result = impl_->Score(RefineByIcp(impl_->a, impl_->b, ToMatrix(initial), impl_->options));
  if (!result.ok) result.b_from_a = Yaw3d();
  return result;
}

StructureRegistrationResult StructureRegistration::Align(const std::optional<Yaw3d>& initial) const {
  if (!initial) return Register();
  const StructureRegistrationResult refined = Refine(*initial);
  if (refined.inlier_fraction >= impl_->options.confident_inlier_fraction) return refined;
  const StructureRegistrationResult registered = Register();
  return registered.ok && registered.inlier_fraction > refined.inlier_fraction ? registered : refined;
}

}  // namespace smnet::match
