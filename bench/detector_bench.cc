// Detector speed on CPU: one VoteNet forward over 20k-point windows for the CPU and reference presets
// (latency per window at batch 1 and 4, random weights: speed does not depend on them) on LibTorch and on
// the lean engine, the lean engine on a window's mirrored views (which share their sampling), and the
// shipped model's sliding-window detection with the product's options over a whole ~2M-point tour of
// 24 x 18 m (a 3 x 3 grid of the seeded synthetic room) with its peak memory, on each engine. Compare the
// engines' windows per second within one run. Also the scan preparation of that tour, at its own spacing and
// at 10 cm, with and without filling.
// Run from the repository root: ./build/bin/detector_bench --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <torch/torch.h>

#include "bench/process_memory.h"
#include "common/options.h"
#include "common/point_cloud_ops.h"
#include "common/rigid_transform.h"
#include "server/detect/cpu_allocator.h"
#include "server/detect/detector.h"
#include "server/detect/detector_model.h"
#include "server/detect/scan_preparation.h"
#include "server/detect/votenet_model.h"
#include "tests/testing/synthetic.h"

namespace smnet::detect {
namespace {

constexpr int64_t kWindowPoints = 20000;

DetectorModel RandomModel(bool reference) {
  torch::manual_seed(1);
  DetectorModel model;
  model.net = VoteNet(reference ? VoteNetOptions::Reference() : VoteNetOptions::Cpu());
  model.net->eval();
  for (int c = 0; c < model.net->options().NumClasses(); ++c) model.class_names.push_back("class" + std::to_string(c));
  return model;
}

// Windows of the synthetic room, in a crop frame (x, y in [-2, 2], z in [0, 3]) with height = z.
torch::Tensor Windows(int64_t batch) {
  const PointCloud room = testing::MakeIndoorCloud(static_cast<size_t>(batch * kWindowPoints), 3);
  torch::Tensor input = torch::empty({batch, kWindowPoints, 7});
  auto a = input.accessor<float, 3>();
  for (int64_t i = 0; i < batch * kWindowPoints; ++i) {
    const Eigen::Vector3f& p = room.positions[static_cast<size_t>(i)];
    const int64_t b = i / kWindowPoints, j = i % kWindowPoints;
    a[b][j][0] = p.x() / 2.0f - 2.0f;
    a[b][j][1] = p.y() / 1.5f - 2.0f;
    a[b][j][2] = p.z();
    for (int c = 0; c < 3; ++c) a[b][j][3 + c] = room.colors[static_cast<size_t>(i)][c] / 255.0f;
    a[b][j][6] = p.z();
  }
  return input;
}

// range(0): 0 CPU preset, 1 reference preset; range(1): windows per forward; range(2): 0 LibTorch, 1 lean.
void BM_WindowForward(benchmark::State& state) {
  InstallCachingCpuAllocator();
  DetectorModel model = RandomModel(state.range(0) == 1);
  const torch::Tensor input = Windows(state.range(1));
  const bool lean = state.range(2) == 1;
  const LeanVoteNet engine = MakeLeanVoteNet(model.net);
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    VoteNetOutput out = lean ? LeanForward(engine, input, model.net->mean_sizes()) : model.net->forward(input);
    benchmark::DoNotOptimize(out.center.data_ptr());
  }
  // Seconds per window: windows per iteration as a rate, inverted.
  state.counters["s_per_window"] = benchmark::Counter(static_cast<double>(state.range(1)),
                                                      benchmark::Counter::kIsIterationInvariantRate |
                                                          benchmark::Counter::kInvert);
  state.SetLabel(std::string(state.range(0) == 1 ? "reference" : "cpu") + (lean ? " lean" : " torch"));
}
BENCHMARK(BM_WindowForward)
    ->ArgsProduct({{0, 1}, {1, 4}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The lean engine on four crops of the CPU preset at once: range(0) 0, four windows; 1, two windows and the
// x-mirror of each, as the detector batches a window's views, which share their sampling and grouping.
void BM_MirroredViews(benchmark::State& state) {
  InstallCachingCpuAllocator();
  DetectorModel model = RandomModel(false);
  const bool mirrored = state.range(0) == 1;
  torch::Tensor input = Windows(4);
  if (mirrored) {
    for (const int64_t b : {0, 2}) {
      input[b + 1].copy_(input[b]);
      input[b + 1].select(1, 0).neg_();
    }
  }
  const LeanVoteNet engine = MakeLeanVoteNet(model.net);
  for (auto _ : state) {
    VoteNetOutput out = LeanForward(engine, input, model.net->mean_sizes());
    benchmark::DoNotOptimize(out.center.data_ptr());
  }
  state.counters["s_per_view"] =
      benchmark::Counter(4.0, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.SetLabel(mirrored ? "2 windows x 2 views" : "4 windows");
}
BENCHMARK(BM_MirroredViews)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// A 24 x 18 m tour of about 2M points (nine copies of the 8 x 6 m synthetic room side by side) through
// models/detector-homes-2026.pt with the `detector` section of configs/detector.yaml, as the server runs it;
// range(0): 0 LibTorch, 1 lean.
void BM_WholeTour(benchmark::State& state) {
  static const PointCloud tour = testing::MakeGridTourCloud(222222, 5);
  DetectorOptions options = LoadOptionsFile<DetectorOptions>("configs/detector.yaml", "detector");
  options.engine = state.range(0) == 1 ? "lean" : "torch";
  state.SetLabel(options.engine);
  const Detector detector("models/detector-homes-2026.pt", options);
  DetectionSummary summary;
  const double resident_before = bench::ResidentBytes();
  bench::ResetPeakResident();
  for (auto _ : state) {
    std::vector<Detection> detections = detector.Detect(tour, &summary);
    benchmark::DoNotOptimize(detections.data());
  }
  // The process's peak resident size during detection, and how far above the loaded tour and model it went.
  state.counters["peak_MiB"] = bench::PeakResidentBytes() / (1 << 20);
  state.counters["peak_above_start_MiB"] = (bench::PeakResidentBytes() - resident_before) / (1 << 20);
  state.counters["points"] = static_cast<double>(summary.input_points);
  state.counters["windows"] = summary.windows_run;
  state.counters["views"] = options.mirror_views;
  state.counters["Mpoints_per_s"] = static_cast<double>(summary.input_points) / summary.seconds / 1e6;
}
BENCHMARK(BM_WholeTour)->Arg(0)->Arg(1)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(2);

// The scan preparation of that tour as it is (3 cm voxels) and in 10 cm voxels, as a sparser tool writes
// it, with filling off and on (the wider cell margin that filling needs costs every tour, the fill only
// the sparse one); range(0): spacing in cm (0: as is); range(1): 0 no filling, 1 the default filling.
void BM_ScanPreparation(benchmark::State& state) {
  static const PointCloud tour = testing::MakeGridTourCloud(222222, 5);
  VoxelGridOptions grid;
  grid.voxel_size = 0.01 * static_cast<double>(state.range(0));
  // Shifted by half a voxel first, so that the floor and walls (at whole metres) lie inside the voxels, not
  // on their faces, where each would give two layers of means.
  const Rigid3d shift(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Constant(0.5 * grid.voxel_size));
  const PointCloud cloud = state.range(0) == 0 ? tour : VoxelDownsample(shift.Apply(tour), grid);
  ScanPreparationOptions options;
  if (state.range(1) == 0) options.fill_above_spacing = 0.0;
  const ScanFrame frame = EstimateScanFrame(cloud, options, 1);
  PreparedScan scan;
  for (auto _ : state) {
    scan = PrepareScan(cloud, frame, options);
    benchmark::DoNotOptimize(scan.cloud.positions.data());
  }
  state.SetLabel(scan.filled ? "filled" : "not filled");
  state.counters["input_points"] = static_cast<double>(cloud.size());
  state.counters["prepared_points"] = static_cast<double>(scan.prepared_points);
}
BENCHMARK(BM_ScanPreparation)
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({10, 0})
    ->Args({10, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The whole-cloud part of a preparation of that tour: the floor plane from a sample and the spacing of its
// first kSpacingPoints points (BM_MedianSpacing); the frame procedure takes it 4 times for a 2M-point tour.
void BM_ScanFrame(benchmark::State& state) {
  static const PointCloud tour = testing::MakeGridTourCloud(222222, 5);
  const ScanPreparationOptions options;
  ScanFrame frame;
  for (auto _ : state) {
    frame = EstimateScanFrame(tour, options, 1);
    benchmark::DoNotOptimize(frame);
  }
  state.counters["points"] = static_cast<double>(tour.size());
  state.counters["spacing_cm"] = 100.0 * frame.spacing;
}
BENCHMARK(BM_ScanFrame)->Unit(benchmark::kMillisecond)->UseRealTime();

// The spacing part of it alone: MedianSpacing of 2000 of the tour's first kSpacingPoints points.
void BM_MedianSpacing(benchmark::State& state) {
  static const PointCloud tour = testing::MakeGridTourCloud(222222, 5);
  PointCloud head;
  head.positions.assign(tour.positions.begin(), tour.positions.begin() + static_cast<std::ptrdiff_t>(kSpacingPoints));
  double spacing = 0.0;
  for (auto _ : state) {
    spacing = MedianSpacing(head, 2000, 0.25);
    benchmark::DoNotOptimize(&spacing);
  }
  state.counters["spacing_cm"] = 100.0 * spacing;
}
BENCHMARK(BM_MedianSpacing)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace smnet::detect

BENCHMARK_MAIN();
