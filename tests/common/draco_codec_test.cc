#include "common/draco_codec.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/options.h"
#include "tests/testing/synthetic.h"

namespace smnet {
namespace {

// The 2M-point cloud of the round-trip tests, made once.
const PointCloud& LargeCloud() {
  static const PointCloud cloud = testing::MakeIndoorCloud(2'000'000, 7);
  return cloud;
}

// Most a decoded coordinate may differ from its input: half a quantization step of the largest
// extent, plus 1e-6 of that extent for float rounding in Draco's (de)quantization.
float ErrorBound(const PointCloud& cloud, int position_bits) {
  const float extent = (cloud.MaxBound() - cloud.MinBound()).maxCoeff();
  const float step = extent / static_cast<float>((1 << position_bits) - 1);
  return 0.5f * step + 1e-6f * extent;
}

PointCloud RoundTrip(const PointCloud& cloud, const DracoEncodeOptions& options, size_t* frame_bytes = nullptr) {
  const std::vector<uint8_t> frame = EncodePointCloud(cloud, options);
  if (frame_bytes != nullptr) *frame_bytes = frame.size();
  return DecodePointCloud(frame.data(), frame.size(), DecodeLimits(), "test frame");
}

// Largest per-coordinate difference between the points of `a` and `b` at the same index.
float MaxError(const PointCloud& a, const PointCloud& b) {
  float max_error = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    max_error = std::max(max_error, (a.positions[i] - b.positions[i]).cwiseAbs().maxCoeff());
  }
  return max_error;
}

size_t CountColorMismatches(const PointCloud& a, const PointCloud& b) {
  size_t mismatches = 0;
  for (size_t i = 0; i < a.size(); ++i) mismatches += a.colors[i] != b.colors[i];
  return mismatches;
}

void CheckOrderedRoundTrip(int position_bits) {
  const PointCloud& cloud = LargeCloud();
  DracoEncodeOptions options;
  options.position_bits = position_bits;
  options.speed = 10;
  size_t frame_bytes = 0;
  const PointCloud decoded = RoundTrip(cloud, options, &frame_bytes);
  ASSERT_EQ(decoded.size(), cloud.size());
  ASSERT_TRUE(decoded.HasColors());
  const float bound = ErrorBound(cloud, position_bits);
  const float max_error = MaxError(cloud, decoded);
  EXPECT_LE(max_error, bound);
  EXPECT_EQ(CountColorMismatches(cloud, decoded), 0u);
  std::printf("%d bits, speed 10: %zu bytes (%.2f bytes/point), max error %.6g m, bound %.6g m\n", position_bits,
              frame_bytes, static_cast<double>(frame_bytes) / cloud.size(), max_error, bound);
}

TEST(DracoCodec, RoundTrip11BitsSpeed10KeepsOrderAndColors) { CheckOrderedRoundTrip(11); }

TEST(DracoCodec, RoundTrip14BitsSpeed10KeepsOrderAndColors) { CheckOrderedRoundTrip(14); }

TEST(DracoCodec, RoundTripSpeed5MatchesAsMultiset) {
  // Speed 5 reorders the points, so each decoded point is paired with an input point through the
  // order-keeping speed-10 decode at the same quantization: sorting both decodes by (position, colour)
  // lines up equal quantized points, and the speed-10 decode says which input point each one is.
  const PointCloud& cloud = LargeCloud();
  const int position_bits = 11;
  DracoEncodeOptions options;
  options.position_bits = position_bits;
  options.speed = 10;
  const PointCloud ordered = RoundTrip(cloud, options);
  options.speed = 5;
  const PointCloud shuffled = RoundTrip(cloud, options);
  ASSERT_EQ(shuffled.size(), cloud.size());
  ASSERT_TRUE(shuffled.HasColors());

  auto key = [](const PointCloud& c, size_t i) {
    const Eigen::Vector3f& p = c.positions[i];
    const Rgb& rgb = c.colors[i];
    return std::make_tuple(p.x(), p.y(), p.z(), rgb.x(), rgb.y(), rgb.z());
  };
  auto sorted_indices = [&key](const PointCloud& c) {
    std::vector<size_t> indices(c.size());
    std::iota(indices.begin(), indices.end(), size_t{0});
    std::sort(indices.begin(), indices.end(), [&](size_t a, size_t b) { return key(c, a) < key(c, b); });
    return indices;
  };
  const std::vector<size_t> ordered_sorted = sorted_indices(ordered);
  const std::vector<size_t> shuffled_sorted = sorted_indices(shuffled);

  const float bound = ErrorBound(cloud, position_bits);
  float max_error = 0;
  size_t color_mismatches = 0;
  for (size_t k = 0; k < cloud.size(); ++k) {
    const size_t input = ordered_sorted[k];
    const size_t decoded = shuffled_sorted[k];
    max_error = std::max(max_error, (cloud.positions[input] - shuffled.positions[decoded]).cwiseAbs().maxCoeff());
    color_mismatches += cloud.colors[input] != shuffled.colors[decoded];
  }
  EXPECT_LE(max_error, bound);
  EXPECT_EQ(color_mismatches, 0u);
}

TEST(DracoCodec, EmptyCloudIsAHeaderOnlyFrame) {
  const std::vector<uint8_t> frame = EncodePointCloud(PointCloud(), DracoEncodeOptions());
  EXPECT_EQ(frame.size(), kFrameHeaderBytes);
  const FrameInfo info = PeekFrame(frame.data(), frame.size(), DecodeLimits(), "empty");
  EXPECT_EQ(info.num_points, 0u);
  EXPECT_EQ(info.payload_bytes, 0u);
  EXPECT_TRUE(DecodePointCloud(frame.data(), frame.size(), DecodeLimits(), "empty").empty());
}

TEST(DracoCodec, CloudWithoutColors) {
  PointCloud cloud = testing::MakeIndoorCloud(5000, 3);
  cloud.colors.clear();
  const PointCloud decoded = RoundTrip(cloud, DracoEncodeOptions());
  ASSERT_EQ(decoded.size(), cloud.size());
  EXPECT_FALSE(decoded.HasColors());
  EXPECT_LE(MaxError(cloud, decoded), ErrorBound(cloud, DracoEncodeOptions().position_bits));
}

TEST(DracoCodec, SinglePointAndRepeatedPoints) {
  PointCloud cloud;
  for (int i = 0; i < 3; ++i) cloud.Add(Eigen::Vector3f(1.5f, -2.0f, 0.25f), Rgb(1, 2, 3));
  const PointCloud decoded = RoundTrip(cloud, DracoEncodeOptions());
  ASSERT_EQ(decoded.size(), 3u);
  for (size_t i = 0; i < decoded.size(); ++i) {
    EXPECT_TRUE(decoded.positions[i].isApprox(cloud.positions[i], 1e-6f));
    EXPECT_EQ(decoded.colors[i], cloud.colors[i]);
  }
}

TEST(DracoCodec, PeekFrameReturnsHeaderFields) {
  const PointCloud cloud = testing::MakeIndoorCloud(1000, 5);
  const std::vector<uint8_t> frame = EncodePointCloud(cloud, DracoEncodeOptions());
  const FrameInfo info = PeekFrame(frame.data(), frame.size(), DecodeLimits(), "peek");
  EXPECT_EQ(info.version, kFrameVersion);
  EXPECT_TRUE(info.has_colors);
  EXPECT_EQ(info.num_points, 1000u);
  EXPECT_EQ(info.payload_bytes, frame.size() - kFrameHeaderBytes);
  EXPECT_EQ(info.payload_crc, Crc32(frame.data() + kFrameHeaderBytes, info.payload_bytes));
}

TEST(DracoCodec, LimitsRejectLargeFrames) {
  const PointCloud cloud = testing::MakeIndoorCloud(1000, 5);
  const std::vector<uint8_t> frame = EncodePointCloud(cloud, DracoEncodeOptions());
  DecodeLimits limits;
  limits.max_points = 999;
  EXPECT_THROW(PeekFrame(frame.data(), frame.size(), limits, "limited"), InputError);
  limits = DecodeLimits();
  limits.max_payload_bytes = static_cast<int64_t>(frame.size() - kFrameHeaderBytes) - 1;
  EXPECT_THROW(DecodePointCloud(frame.data(), frame.size(), limits, "limited"), InputError);
}

TEST(DracoCodec, EncodeRejectsBadInput) {
  PointCloud cloud = testing::MakeIndoorCloud(100, 1);
  cloud.colors.pop_back();
  EXPECT_THROW(EncodePointCloud(cloud, DracoEncodeOptions()), InputError);
  cloud = testing::MakeIndoorCloud(100, 1);
  cloud.positions[42].y() = std::nanf("");
  try {
    EncodePointCloud(cloud, DracoEncodeOptions());
    FAIL() << "a NaN position was encoded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("point 42"), std::string::npos) << e.what();
  }
  cloud.positions[42].y() = INFINITY;
  EXPECT_THROW(EncodePointCloud(cloud, DracoEncodeOptions()), InputError);
}

// Expects options.Check() to throw an OptionsError whose message contains `field`.
template <typename Options>
void ExpectCheckNames(const Options& options, const std::string& field) {
  try {
    options.Check();
    ADD_FAILURE() << field << " was accepted";
  } catch (const OptionsError& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(DracoCodec, OptionsCheckNamesTheField) {
  EXPECT_NO_THROW(DracoEncodeOptions().Check());
  EXPECT_NO_THROW(DecodeLimits().Check());
  for (int bits : {0, 31}) {
    DracoEncodeOptions options;
    options.position_bits = bits;
    ExpectCheckNames(options, "DracoEncodeOptions.position_bits");
  }
  for (int speed : {-1, 11}) {
    DracoEncodeOptions options;
    options.speed = speed;
    ExpectCheckNames(options, "DracoEncodeOptions.speed");
    EXPECT_THROW(EncodePointCloud(PointCloud(), options), OptionsError);
  }
  DecodeLimits limits;
  limits.max_points = 0;
  ExpectCheckNames(limits, "DecodeLimits.max_points");
  limits = DecodeLimits();
  limits.max_payload_bytes = int64_t{1} << 32;
  ExpectCheckNames(limits, "DecodeLimits.max_payload_bytes");
}

TEST(DracoCodec, ReadOptionsFromYaml) {
  const OptionsNode node = OptionsNode::Parse(
      "encode: {position_bits: 14, speed: 5}\nlimits: {max_points: 1000, max_payload_bytes: 65536}\n", "test.yaml");
  DracoEncodeOptions options;
  LoadOptions(node.Child("encode"), &options);
  EXPECT_EQ(options.position_bits, 14);
  EXPECT_EQ(options.speed, 5);
  DecodeLimits limits;
  LoadOptions(node.Child("limits"), &limits);
  EXPECT_EQ(limits.max_points, 1000);
  EXPECT_EQ(limits.max_payload_bytes, 65536);
  DracoEncodeOptions bad;
  EXPECT_THROW(LoadOptions(OptionsNode::Parse("position_bits: 40", "bad.yaml"), &bad), OptionsError);
}

TEST(DracoCodec, Crc32KnownVectors) {
  auto crc = [](const std::string& text, uint32_t seed = 0) {
    return Crc32(reinterpret_cast<const uint8_t*>(text.data()), text.size(), seed);
  };
  EXPECT_EQ(crc("123456789"), 0xCBF43926u);
  EXPECT_EQ(crc(""), 0u);
  EXPECT_EQ(crc("a"), 0xE8B7BE43u);
  EXPECT_EQ(crc("The quick brown fox jumps over the lazy dog"), 0x414FA339u);
  EXPECT_EQ(crc("56789", crc("1234")), 0xCBF43926u);
  EXPECT_EQ(Crc32(nullptr, 0, 0x12345678u), 0x12345678u);
}

TEST(DracoCodec, DrcFileRoundTrip) {
  const std::string path = ::testing::TempDir() + "draco_codec_test.drc";
  const PointCloud cloud = testing::MakeIndoorCloud(3000, 9);
  WriteDrc(path, cloud, DracoEncodeOptions());
  const PointCloud decoded = ReadDrc(path, DecodeLimits());
  ASSERT_EQ(decoded.size(), cloud.size());
  EXPECT_LE(MaxError(cloud, decoded), ErrorBound(cloud, DracoEncodeOptions().position_bits));
  EXPECT_EQ(CountColorMismatches(cloud, decoded), 0u);
  std::remove(path.c_str());

  try {
    ReadDrc(path, DecodeLimits());
    FAIL() << "a missing file was read";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": ", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace smnet
