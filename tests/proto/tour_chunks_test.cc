#include "proto/tour_chunks.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "tests/testing/synthetic.h"

namespace smnet::proto {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(TourChunksTest, ChunksDecodeBackToTheCloudInOrder) {
  const PointCloud cloud = smnet::testing::MakeIndoorCloud(25'000, 3);
  ChunkingOptions options;
  options.max_points_per_chunk = 10'000;
  const EncodedTour tour = EncodeTour("flat", "monday", cloud, options);
  ASSERT_EQ(tour.chunks.size(), 3u);
  EXPECT_EQ(tour.commit.environment, "flat");
  EXPECT_EQ(tour.commit.tour, "monday");
  EXPECT_EQ(tour.commit.chunk_count, 3u);
  EXPECT_EQ(tour.commit.point_count, 25'000u);
  PointCloud decoded;
  for (uint32_t i = 0; i < 3; ++i) {
    const TourChunk& chunk = tour.chunks[i];
    EXPECT_EQ(chunk.environment, "flat");
    EXPECT_EQ(chunk.tour, "monday");
    EXPECT_EQ(chunk.index, i);
    EXPECT_EQ(chunk.crc32, Crc32(chunk.payload.data(), chunk.payload.size()));
    const PointCloud part = DecodePointCloud(chunk.payload.data(), chunk.payload.size(), DecodeLimits(), "chunk");
    EXPECT_EQ(part.size(), i < 2 ? 10'000u : 5'000u);
    decoded.Append(part);
  }
  ASSERT_EQ(decoded.size(), cloud.size());
  ASSERT_TRUE(decoded.HasColors());
  // Speed 10 keeps the order; 11-bit quantization of an 8 m extent errs by at most 2 mm per coordinate.
  float max_error = 0.0f;
  size_t color_mismatches = 0;
  for (size_t i = 0; i < cloud.size(); ++i) {
    max_error = std::max(max_error, (decoded.positions[i] - cloud.positions[i]).cwiseAbs().maxCoeff());
    color_mismatches += decoded.colors[i] != cloud.colors[i];
  }
  EXPECT_LE(max_error, 0.0025f);
  EXPECT_EQ(color_mismatches, 0u);
}

TEST(TourChunksTest, ChecksumIsTheCrcOfTheConcatenatedPayloads) {
  ChunkingOptions options;
  options.max_points_per_chunk = 4'000;
  const EncodedTour tour = EncodeTour("flat", "monday", smnet::testing::MakeIndoorCloud(10'000, 4), options);
  std::vector<uint8_t> all;
  for (const TourChunk& chunk : tour.chunks) all.insert(all.end(), chunk.payload.begin(), chunk.payload.end());
  EXPECT_EQ(tour.commit.checksum, Crc32(all.data(), all.size()));
  EXPECT_EQ(ChunksChecksum(tour.chunks), tour.commit.checksum);
  std::vector<TourChunk> swapped = tour.chunks;
  std::swap(swapped[0], swapped[1]);
  EXPECT_NE(ChunksChecksum(swapped), tour.commit.checksum);
}

TEST(TourChunksTest, EmptyCloudIsOneEmptyChunk) {
  const EncodedTour tour = EncodeTour("flat", "empty", PointCloud(), ChunkingOptions());
  ASSERT_EQ(tour.chunks.size(), 1u);
  EXPECT_EQ(tour.commit.chunk_count, 1u);
  EXPECT_EQ(tour.commit.point_count, 0u);
  const TourChunk& chunk = tour.chunks[0];
  EXPECT_TRUE(DecodePointCloud(chunk.payload.data(), chunk.payload.size(), DecodeLimits(), "chunk").empty());
}

TEST(TourChunksTest, BadNamesAreInputErrors) {
  const PointCloud cloud = smnet::testing::MakeIndoorCloud(100, 5);
  EXPECT_THAT([&] { EncodeTour("../flat", "monday", cloud, ChunkingOptions()); },
              ThrowsMessage<InputError>(HasSubstr("invalid environment id '../flat'")));
  EXPECT_THAT([&] { EncodeChunk("flat", std::string(65, 't'), 0, cloud, DracoEncodeOptions()); },
              ThrowsMessage<InputError>(HasSubstr("invalid tour id")));
}

TEST(ChunkingOptionsTest, CheckNamesTheBadField) {
  ChunkingOptions options;
  EXPECT_NO_THROW(options.Check());
  options.max_points_per_chunk = 0;
  EXPECT_THAT([&] { options.Check(); },
              ThrowsMessage<OptionsError>(HasSubstr("ChunkingOptions.max_points_per_chunk = 0")));
  options = ChunkingOptions();
  options.encode.speed = 11;
  EXPECT_THAT([&] { options.Check(); }, ThrowsMessage<OptionsError>(HasSubstr("DracoEncodeOptions.speed = 11")));
}

TEST(ChunkingOptionsTest, ReadsNestedEncodeOptions) {
  ChunkingOptions options;
  LoadOptions(OptionsNode::Parse("max_points_per_chunk: 5000\nencode:\n  position_bits: 14\n", "test"), &options);
  EXPECT_EQ(options.max_points_per_chunk, 5000);
  EXPECT_EQ(options.encode.position_bits, 14);
  EXPECT_EQ(options.encode.speed, 10);
  EXPECT_THAT([&] { LoadOptions(OptionsNode::Parse("encode:\n  bits: 3\n", "test"), &options); },
              ThrowsMessage<OptionsError>(HasSubstr("encode.bits")));
}

}  // namespace
}  // namespace smnet::proto
