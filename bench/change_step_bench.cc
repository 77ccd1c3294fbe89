// The change step over two paper-size tours (about 2M points each: a 3 x 3 grid of synthetic rooms, 24 x 18
// m, tour B turned by 37 degrees and shifted): each tour's geometry, the verified registration, and the
// whole step (registration, evidence per object, re-identification) with 40 objects per tour and H-L2,
// with and without 1,400 camera poses per tour for the sight lines.
// The grid repeats its room, so the registration rightly finds it ambiguous; the work is the same.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "server/match/change_states.h"
#include "server/match/hungarian_matchers.h"
#include "tests/testing/synthetic.h"

namespace smnet::match {
namespace {

const Yaw3d kBFromA(37.0 * M_PI / 180.0, Eigen::Vector3d(3.1, -1.7, 0.0));

const PointCloud& TourA() {
  static const PointCloud cloud = testing::MakeGridTourCloud(222222, 5);
  return cloud;
}
const PointCloud& TourB() {
  static const PointCloud cloud = kBFromA.Apply(testing::MakeGridTourCloud(222222, 6));
  return cloud;
}

// 40 boxes over the tour, with random descriptors; B's are A's carried by kBFromA.
std::vector<Detection> Objects(bool in_b) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> x(0.5, 23.5), y(0.5, 17.5), unit(-1.0, 1.0);
  std::vector<Detection> objects(40);
  for (Detection& d : objects) {
    d.box.center = Eigen::Vector3d(x(rng), y(rng), 0.4);
    d.box.size = Eigen::Vector3d(0.6, 0.6, 0.8);
    d.descriptor.resize(256);
    for (float& v : d.descriptor) v = static_cast<float>(unit(rng));
    if (in_b) d.box = kBFromA.Apply(d.box);
  }
  return objects;
}

// 1,400 camera poses at 1.5 m on a serpentine over the grid, every 10 cm, turning 0.1 rad per pose (OpenCV
// axes, looking level), carried into B's frame for B.
TourViews Views(bool in_b) {
  TourViews views;
  views.camera = PinholeCamera{320, 240, 160.0, 160.0, 159.5, 119.5};
  for (int i = 0; i < 1400; ++i) {
    const int lane = i / 200;
    const double along = 0.1 * (i % 200) + 2.0;
    const Eigen::Vector3d center(lane % 2 ? 24.0 - along : along, 1.5 + 2.5 * lane, 1.5);
    const double heading = 0.1 * i;
    Eigen::Matrix3d rotation;
    rotation.col(0) = Eigen::Vector3d(std::sin(heading), -std::cos(heading), 0.0);
    rotation.col(1) = Eigen::Vector3d(0.0, 0.0, -1.0);
    rotation.col(2) = Eigen::Vector3d(std::cos(heading), std::sin(heading), 0.0);
    const Rigid3d pose(Eigen::Quaterniond(rotation), center);
    views.world_from_camera.push_back(in_b ? kBFromA.ToRigid() * pose : pose);
  }
  return views;
}

void BM_TourGeometry(benchmark::State& state) {
  for (auto _ : state) {
    const TourGeometry geometry(TourA(), TourGeometryOptions());
    benchmark::DoNotOptimize(geometry.structure().data());
  }
  state.counters["points"] = static_cast<double>(TourA().size());
}
BENCHMARK(BM_TourGeometry)->Unit(benchmark::kMillisecond)->UseRealTime();

// One tour's geometry with its 1,400 poses, and whether it saw each of the 40 places: the sight lines' cost
// over BM_TourGeometry's.
void BM_SightLines(benchmark::State& state) {
  const TourViews views = Views(false);
  const std::vector<Detection> places = Objects(false);
  int seen = 0;
  for (auto _ : state) {
    const TourGeometry geometry(TourA(), TourGeometryOptions(), views);
    seen = 0;
    for (const Detection& d : places) seen += geometry.SawPlace(d.box) ? 1 : 0;
    benchmark::DoNotOptimize(seen);
  }
  state.counters["seen"] = seen;
}
BENCHMARK(BM_SightLines)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Registration(benchmark::State& state) {
  const TourGeometry a(TourA(), TourGeometryOptions()), b(TourB(), TourGeometryOptions());
  TourRegistrationResult result;
  for (auto _ : state) {
    result = TourRegistration(a, b, TourRegistrationOptions()).Align(std::nullopt);
    benchmark::DoNotOptimize(result.hypotheses);
  }
  state.counters["hypotheses"] = result.hypotheses;
  state.counters["support"] = result.inlier_fraction;
  state.SetLabel(result.BriefReport());
  state.counters["structure_points"] = static_cast<double>(a.structure().size() + b.structure().size());
}
BENCHMARK(BM_Registration)->Unit(benchmark::kMillisecond)->UseRealTime();

// What the step adds to a commit: both geometries, registration, evidence and matching; argument 1 with views.
void BM_ChangeStep(benchmark::State& state) {
  const std::vector<Detection> a = Objects(false), b = Objects(true);
  const HungarianL2Matcher matcher;
  const Reidentifier reidentify = [&](const std::vector<Detection>& x, const std::vector<Detection>& y) {
    return matcher.Match(x, y);
  };
  const ChangeStepOptions options;
  const bool with_views = state.range(0) != 0;
  const TourViews views_a = with_views ? Views(false) : TourViews(), views_b = with_views ? Views(true) : TourViews();
  for (auto _ : state) {
    const TourGeometry geometry_a(TourA(), options.geometry, views_a), geometry_b(TourB(), options.geometry, views_b);
    const TourChanges changes = DetectChanges(a, b, reidentify, &geometry_a, &geometry_b, options);
    benchmark::DoNotOptimize(changes.changes.data());
  }
}
BENCHMARK(BM_ChangeStep)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace smnet::match

BENCHMARK_MAIN();
