// The change step over two paper-size tours (about 2M points each: a 3 x 3 grid of synthetic rooms, 24 x 18
// m, tour B turned by 37 degrees and shifted): each tour's geometry, the verified registration, and the
// whole step (registration, evidence per object, re-identification) with 40 objects per tour and H-L2.
// The grid repeats its room, so the registration rightly finds it ambiguous; the work is the same.
#include <benchmark/benchmark.h>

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

void BM_TourGeometry(benchmark::State& state) {
  for (auto _ : state) {
    const TourGeometry geometry(TourA(), TourGeometryOptions());
    benchmark::DoNotOptimize(geometry.structure().data());
  }
  state.counters["points"] = static_cast<double>(TourA().size());
}
BENCHMARK(BM_TourGeometry)->Unit(benchmark::kMillisecond)->UseRealTime();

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

// What the step adds to a commit: both geometries, registration, evidence and matching.
void BM_ChangeStep(benchmark::State& state) {
  const std::vector<Detection> a = Objects(false), b = Objects(true);
  const HungarianL2Matcher matcher;
  const Reidentifier reidentify = [&](const std::vector<Detection>& x, const std::vector<Detection>& y) {
    return matcher.Match(x, y);
  };
  const ChangeStepOptions options;
  for (auto _ : state) {
    const TourGeometry geometry_a(TourA(), options.geometry), geometry_b(TourB(), options.geometry);
    const TourChanges changes = DetectChanges(a, b, reidentify, &geometry_a, &geometry_b, options);
    benchmark::DoNotOptimize(changes.changes.data());
  }
}
BENCHMARK(BM_ChangeStep)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace smnet::match

BENCHMARK_MAIN();
