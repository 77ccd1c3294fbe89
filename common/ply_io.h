// Reading and writing point clouds as PLY 1.0 files (positions in metres, optional uint8 rgb).
// The reader accepts ascii and binary files as CloudCompare, MeshLab and PCL write them and
// rejects anything it cannot represent exactly with an InputError that says what is wrong.
#pragma once

#include <cstdint>
#include <string>

#include "common/point_cloud.h"

namespace smnet {

struct PlyWriteOptions {
  // binary_little_endian when true, ascii otherwise.
  bool binary = true;
};

struct PlyReadLimits {
  // Files declaring more vertices than this are rejected before any allocation.
  int64_t max_points = 50'000'000;
};

// Writes `cloud` as `element vertex N` with float x, y, z (metres) and, when the cloud has
// colours, uchar red, green, blue, through an AtomicFileWriter, so a crash never leaves a
// half-written file at `path`.
// Throws InputError naming the path and the OS error on IO failure, or when the cloud has
// inconsistent colours or a non-finite position (which ReadPly would reject).
void WritePly(const std::string& path, const PointCloud& cloud, const PlyWriteOptions& options = {});

// Reads the vertex positions (float or double x, y, z) and optional uchar colours (red, green,
// blue or diffuse_red, diffuse_green, diffuse_blue) of a PLY file. alpha, nx, ny, nz and
// curvature are read and ignored, as are all elements other than `vertex`.
// Throws InputError, starting with `path`, on an IO error or a malformed or unsupported file.
PointCloud ReadPly(const std::string& path, const PlyReadLimits& limits = {});

// As ReadPly, on the complete file contents `bytes`; `name` starts every error message.
PointCloud ParsePly(const std::string& bytes, const std::string& name, const PlyReadLimits& limits = {});

}  // namespace smnet
