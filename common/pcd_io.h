// Reading point clouds from PCD files (PCL's Point Cloud Data format, v0.5 to v0.7), as PCL, Open3D and
// the reconstruction tools built on them write them. Positions in metres, optional 8-bit colour.
//
// A PCD file is an ASCII header, one "KEY values" line each, then the data:
//
//   VERSION 0.7                     optional
//   FIELDS x y z rgb                field names; x, y and z are required, others are skipped except:
//                                   rgb or rgba, one 4-byte packed colour (0xAARRGGBB in its bits, as a
//                                   float F or an unsigned U: PCL writes both; in ascii an F colour is
//                                   the integer of its bits as PCL writes it, or the float as Open3D does)
//   SIZE 4 4 4 4                    bytes per value of each field: 1, 2, 4 or 8
//   TYPE F F F U                    I (signed), U (unsigned) or F (float: size 4 or 8) for each field
//   COUNT 1 1 1 1                   values per field (optional, default 1; x, y, z and rgb must be 1)
//   WIDTH 640                       points per row
//   HEIGHT 480                      rows (1 for an unorganised cloud)
//   VIEWPOINT 0 0 0 1 0 0 0         the sensor pose (tx ty tz qw qx qy qz): checked, not applied
//   POINTS 307200                   = WIDTH * HEIGHT
//   DATA ascii                      ascii (one point per line), binary (packed little-endian records) or
//                                   binary_compressed (uint32 compressed size, uint32 raw size, then LZF
//                                   of the records transposed: all values of field 1, then field 2, ...)
//
// Points with a non-finite coordinate (an organised cloud's missing returns, PCL's is_dense = false) are
// dropped. The VIEWPOINT is not applied to the points, as PCL's and Open3D's readers do not apply it.
#pragma once

#include <cstdint>
#include <string>

#include "common/point_cloud.h"

namespace smnet {

struct PcdReadLimits {
  // Files declaring more points than this are rejected before any allocation.
  int64_t max_points = 50'000'000;
};

// Reads the finite points of a PCD file and, when it has an rgb or rgba field, their colours.
// Throws InputError, starting with `path`, on an IO error or a malformed or unsupported file: the message
// names the header line or the point that is wrong.
PointCloud ReadPcd(const std::string& path, const PcdReadLimits& limits = {});

// As ReadPcd, on the complete file contents `bytes`; `name` starts every error message.
PointCloud ParsePcd(const std::string& bytes, const std::string& name, const PcdReadLimits& limits = {});

// Decompresses LZF data (liblzf's format, which PCD's binary_compressed uses) into exactly `raw_size`
// bytes; throws InputError starting with `name` when the data is malformed or does not fill raw_size.
std::string LzfDecompress(const uint8_t* data, size_t size, size_t raw_size, const std::string& name);

}  // namespace smnet
