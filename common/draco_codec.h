// Compressing point clouds with Draco inside a checked frame, so corrupt or hostile buffers fail cleanly.
//
// Draco has no checksum: a corrupted buffer usually decodes "successfully" into wrong points, and a
// corrupted header can make it allocate many GiB. Every Draco buffer smnet sends or stores is therefore
// wrapped in a frame (little-endian, 24 bytes, then the payload):
//
//   offset  size  field
//        0     4  magic "SMPC"
//        4     2  format version, u16 (= kFrameVersion)
//        6     2  flags, u16; bit 0: the payload has a colour attribute; other bits must be zero
//        8     4  point count, u32
//       12     4  payload length in bytes, u32
//       16     4  CRC32 of the payload, u32
//       20     4  CRC32 of bytes 0-19 of the header, u32
//       24     -  payload: one Draco point cloud buffer (empty when the point count is zero)
//
// A decoder checks the whole frame (sizes against DecodeLimits, both CRCs) before Draco sees a byte.
// `.drc` files written by WriteDrc hold exactly one such frame, not a bare Draco buffer.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "common/options.h"
#include "common/point_cloud.h"

namespace smnet {

// Bytes in the frame header, and the only frame version this build reads and writes.
constexpr size_t kFrameHeaderBytes = 24;
constexpr uint16_t kFrameVersion = 1;

// The CRC-32 of zlib (ISO-HDLC, "123456789" -> 0xCBF43926); `seed` is the CRC of the bytes before
// `data`, so a long buffer can be checksummed in pieces.
uint32_t Crc32(const uint8_t* data, size_t size, uint32_t seed = 0);
// "0x1234abcd": a CRC (or any 32-bit value) as messages print it.
std::string Crc32Text(uint32_t value);

struct DracoEncodeOptions {
  // Quantization of positions: the error per coordinate is at most half of
  // (largest extent over the axes) / (2^position_bits - 1), plus float rounding.
  int position_bits = 11;
  // Draco encoding speed, 0 (smallest) to 10 (fastest). Speeds 0-9 code a kd-tree, which reorders the
  // points; 10 keeps the input order, which callers that pair points with other data rely on, at about
  // twice the size (2M-point coloured room, 11 bits: 6.9 bytes/point at speed 10, 3.0 at speed 5).
  int speed = 10;

  void Check() const;
};

// Ceilings a decoder applies to a frame's declared sizes before allocating anything for it.
struct DecodeLimits {
  // Most points one frame may declare.
  int64_t max_points = 20'000'000;
  // Most payload bytes one frame may declare (256 MiB).
  int64_t max_payload_bytes = int64_t{256} << 20;

  void Check() const;
};

void ReadOptions(const OptionsNode& node, DracoEncodeOptions* options);
void ReadOptions(const OptionsNode& node, DecodeLimits* options);

// The header fields of a frame that passed every check short of decoding the payload.
struct FrameInfo {
  uint16_t version = 0;
  bool has_colors = false;
  uint32_t num_points = 0;
  uint32_t payload_bytes = 0;
  uint32_t payload_crc = 0;
};

// Compresses `cloud` into one frame; throws InputError for non-finite positions or colours that do
// not match the positions in number. An empty cloud gives a frame with zero points and no payload.
std::vector<uint8_t> EncodePointCloud(const PointCloud& cloud, const DracoEncodeOptions& options);

// Checks the frame in data[0, size) without decoding it: header, limits, that exactly the declared
// payload follows the header, and the payload CRC. Throws InputError "<name>: <reason>", where
// `name` says which buffer it is (for example "env/tour chunk 3").
FrameInfo PeekFrame(const uint8_t* data, size_t size, const DecodeLimits& limits, const std::string& name);

// PeekFrame, then decodes the payload; throws InputError "<name>: <reason>" for any frame that fails a
// check, that Draco rejects or runs out of memory on, or whose decoded points disagree with the header.
PointCloud DecodePointCloud(const uint8_t* data, size_t size, const DecodeLimits& limits,
                            const std::string& name);

// Writes one frame to the `.drc` file `path` with WriteFileAtomically, so a reader never sees a
// partial file; throws InputError naming the path for a bad cloud or an I/O failure.
void WriteDrc(const std::string& path, const PointCloud& cloud, const DracoEncodeOptions& options);
// Reads a `.drc` file written by WriteDrc; errors name the path.
PointCloud ReadDrc(const std::string& path, const DecodeLimits& limits);

}  // namespace smnet
