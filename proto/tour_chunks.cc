#include "proto/tour_chunks.h"

#include <algorithm>
#include <limits>

#include "common/error.h"
#include "common/ids.h"

namespace smnet::proto {

void ChunkingOptions::Check() const {
  // 2M points are one whole room tour, about 14 MB at speed 10: more in one sample defeats chunking.
  CheckOptionRange("ChunkingOptions", "max_points_per_chunk", max_points_per_chunk, 1, 2'000'000);
  encode.Check();
}

void ReadOptions(const OptionsNode& node, ChunkingOptions* options) {
  node.Get("max_points_per_chunk", &options->max_points_per_chunk);
  if (node.Has("encode")) LoadOptions(node.Child("encode"), &options->encode);
}

TourChunk EncodeChunk(const std::string& environment, const std::string& tour, uint32_t index,
                      const PointCloud& points, const DracoEncodeOptions& options) {
  CheckName(environment, EnvIdTag::kWhat);
  CheckName(tour, TourIdTag::kWhat);
  TourChunk chunk;
  chunk.environment = environment;
  chunk.tour = tour;
  chunk.index = index;
  chunk.payload = EncodePointCloud(points, options);
  chunk.crc32 = Crc32(chunk.payload.data(), chunk.payload.size());
  return chunk;
}

EncodedTour EncodeTour(const std::string& environment, const std::string& tour, const PointCloud& cloud,
                       const ChunkingOptions& options) {
  options.Check();
  CheckName(environment, EnvIdTag::kWhat);
  CheckName(tour, TourIdTag::kWhat);
  cloud.CheckConsistent();
  const size_t per_chunk = static_cast<size_t>(options.max_points_per_chunk);
  const size_t num_chunks = std::max<size_t>(1, (cloud.size() + per_chunk - 1) / per_chunk);
  if (num_chunks > std::numeric_limits<uint32_t>::max()) {
    throw InputError("a tour of " + std::to_string(cloud.size()) + " points needs more than 2^32 - 1 chunks");
  }
  EncodedTour encoded;
  encoded.chunks.reserve(num_chunks);
  PointCloud part;
  for (size_t c = 0; c < num_chunks; ++c) {
    const size_t begin = std::min(cloud.size(), c * per_chunk);
    const size_t end = std::min(cloud.size(), begin + per_chunk);
    part.positions.assign(cloud.positions.begin() + begin, cloud.positions.begin() + end);
    if (cloud.HasColors()) part.colors.assign(cloud.colors.begin() + begin, cloud.colors.begin() + end);
    encoded.chunks.push_back(EncodeChunk(environment, tour, static_cast<uint32_t>(c), part, options.encode));
  }
  encoded.commit.environment = environment;
  encoded.commit.tour = tour;
  encoded.commit.chunk_count = static_cast<uint32_t>(num_chunks);
  encoded.commit.point_count = cloud.size();
  encoded.commit.checksum = ChunksChecksum(encoded.chunks);
  encoded.commit.upload = ContentUploadId(encoded.commit);
  for (TourChunk& chunk : encoded.chunks) chunk.upload = encoded.commit.upload;
  return encoded;
}

uint64_t ContentUploadId(const TourCommit& commit) {
  return uint64_t{commit.checksum} << 32 | commit.chunk_count;
}

uint32_t ChunksChecksum(const std::vector<TourChunk>& chunks_in_index_order) {
  uint32_t crc = 0;
  for (const TourChunk& chunk : chunks_in_index_order) crc = Crc32(chunk.payload.data(), chunk.payload.size(), crc);
  return crc;
}

}  // namespace smnet::proto
