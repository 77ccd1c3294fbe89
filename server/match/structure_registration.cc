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
                  b_from_a.yaw * 180.0 / M_PI, b_from_a.translation.x(), b_from_a.translation.y(),
                  b_from_a.translation.z(), 100.0 * inlier_fraction, rms_m);
  }
  return text;
}

StructureRegistrationResult RegisterStructure(const PointCloud& a, const PointCloud& b,
                                              const StructureRegistrationOptions& options) {
  options.Check();
  StructureRegistrationResult result;
  const Cloud::Ptr cloud_a = Downsample(a, options.voxel_size_m, options.min_height_m, options.max_height_m);
  const Cloud::Ptr cloud_b = Downsample(b, options.voxel_size_m, options.min_height_m, options.max_height_m);
  if (cloud_a->size() < kMinPoints || cloud_b->size() < kMinPoints) return result;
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
  pcl::KdTreeFLANN<pcl::PointXYZ> tree_b;
  tree_b.setInputCloud(cloud_b);
  for (int turn = 0; turn < 8; ++turn) {
    // Turns about B's centroid and about the centroid of A as RANSAC placed it.
    const Eigen::Vector3f pivot = (turn < 4 ? centroid_b : centroid_a).head<3>();
    Eigen::Affine3f spin = Eigen::Affine3f::Identity();
    spin.translate(pivot);
    spin.rotate(Eigen::AngleAxisf(static_cast<float>((turn % 4) * M_PI / 2), Eigen::Vector3f::UnitZ()));
    spin.translate(-pivot);
    Eigen::Matrix4f candidate = spin.matrix() * found;
    // ICP from coarse to fine: correspondences up to 4, 2, then 1 times the inlier distance.
    for (const double scale : {4.0, 2.0, 1.0}) {
      if (options.icp_iterations == 0) break;
      pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
      icp.setInputSource(cloud_a);
      icp.setInputTarget(cloud_b);
      icp.setMaxCorrespondenceDistance(scale * options.inlier_distance_m);
      icp.setMaximumIterations(options.icp_iterations);
      icp.align(aligned, candidate);
      if (icp.hasConverged()) candidate = icp.getFinalTransformation();
    }
    StructureRegistrationResult tried;
    tried.b_from_a = ToYaw(candidate);
    Support(*cloud_a, tree_b, tried.b_from_a, options.inlier_distance_m, &tried);
    if (turn == 0 || tried.inlier_fraction > result.inlier_fraction) result = tried;
  }
  result.ok = result.inlier_fraction >= options.min_inlier_fraction;
  if (!result.ok) result.b_from_a = Yaw3d();
  return result;
}

}  // namespace smnet::match
