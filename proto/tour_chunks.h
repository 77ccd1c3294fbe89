// Cutting a tour's point cloud into TourChunks and its TourCommit, for the client that uploads it and the
// server that checks what arrived (docs/protocol.md: chunk, commit and checksum rules).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/draco_codec.h"
#include "common/options.h"
#include "common/point_cloud.h"
#include "proto/messages.h"

namespace smnet::proto {

struct ChunkingOptions {
  // Most points in one chunk; 100k coloured points at Draco speed 10 and 11 bits are about 0.7 MB.
  int max_points_per_chunk = 100000;
  // How each chunk's points are compressed.
  DracoEncodeOptions encode;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};
void ReadOptions(const OptionsNode& node, ChunkingOptions* options);

// One chunk: payload = EncodePointCloud(points), crc32 = Crc32(payload). Throws InputError for an
// environment or tour that is not a valid name (common/ids.h) or points EncodePointCloud rejects.
TourChunk EncodeChunk(const std::string& environment, const std::string& tour, uint32_t index,
                      const PointCloud& points, const DracoEncodeOptions& options);

// A whole upload: its chunks in index order and the commit that closes it.
struct EncodedTour {
  std::vector<TourChunk> chunks;
  TourCommit commit;
};

// Splits `cloud` into consecutive runs of at most max_points_per_chunk points, one chunk each (an empty
// cloud gives one empty chunk, so chunk_count >= 1), and the commit with chunk_count, point_count and
// checksum = ChunksChecksum(chunks). The upload id of all of them is ContentUploadId(commit), so that the
// same cloud uploaded twice is one upload. Errors as EncodeChunk.
EncodedTour EncodeTour(const std::string& environment, const std::string& tour, const PointCloud& cloud,
                       const ChunkingOptions& options);

// CRC-32 (common Crc32) of the payloads of `chunks_in_index_order` concatenated, chained through Crc32's
// seed so nothing is copied: the TourCommit checksum.
uint32_t ChunksChecksum(const std::vector<TourChunk>& chunks_in_index_order);

// An upload id that only the same content gives: checksum in the high 32 bits, chunk count in the low
// (never 0, since a tour has at least one chunk).
uint64_t ContentUploadId(const TourCommit& commit);

}  // namespace smnet::proto
