// Encode and decode time and compressed size of the framed Draco codec on a 2M-point indoor cloud.
#include <benchmark/benchmark.h>

#include <vector>

#include "common/draco_codec.h"
#include "tests/testing/synthetic.h"

namespace smnet {
namespace {

constexpr size_t kNumPoints = 2'000'000;
// Uncompressed size of one point: xyz float32 and rgb uint8.
constexpr double kRawBytesPerPoint = 3 * sizeof(float) + 3;

const PointCloud& Cloud() {
  static const PointCloud cloud = testing::MakeIndoorCloud(kNumPoints, 7);
  return cloud;
}

DracoEncodeOptions OptionsFrom(const benchmark::State& state) {
  DracoEncodeOptions options;
  options.position_bits = static_cast<int>(state.range(0));
  options.speed = static_cast<int>(state.range(1));
  return options;
}

// Compressed bytes per point (frame included), raw bytes per point, the ratio and the point rate.
void SetCounters(size_t frame_bytes, benchmark::State* state) {
  const double bytes_per_point = static_cast<double>(frame_bytes) / kNumPoints;
  state->counters["bytes_per_point"] = bytes_per_point;
  state->counters["raw_bytes_per_point"] = kRawBytesPerPoint;
  state->counters["ratio"] = kRawBytesPerPoint / bytes_per_point;
  state->counters["points_per_s"] =
      benchmark::Counter(static_cast<double>(state->iterations()) * kNumPoints, benchmark::Counter::kIsRate);
}

void BM_Encode(benchmark::State& state) {
  const PointCloud& cloud = Cloud();
  const DracoEncodeOptions options = OptionsFrom(state);
  size_t frame_bytes = 0;
  for (auto _ : state) {
    const std::vector<uint8_t> frame = EncodePointCloud(cloud, options);
    frame_bytes = frame.size();
    benchmark::DoNotOptimize(frame.data());
  }
  SetCounters(frame_bytes, &state);
}

void BM_Decode(benchmark::State& state) {
  const std::vector<uint8_t> frame = EncodePointCloud(Cloud(), OptionsFrom(state));
  const DecodeLimits limits;
  for (auto _ : state) {
    const PointCloud cloud = DecodePointCloud(frame.data(), frame.size(), limits, "bench frame");
    benchmark::DoNotOptimize(cloud.positions.data());
  }
  SetCounters(frame.size(), &state);
}

void CodecArgs(benchmark::internal::Benchmark* benchmark) {
  benchmark->ArgNames({"bits", "speed"});
  for (int speed : {10, 5}) {
    for (int bits : {11, 14}) benchmark->Args({bits, speed});
  }
  benchmark->Unit(benchmark::kMillisecond);
}

BENCHMARK(BM_Encode)->Apply(CodecArgs);
BENCHMARK(BM_Decode)->Apply(CodecArgs);

}  // namespace
}  // namespace smnet

BENCHMARK_MAIN();
