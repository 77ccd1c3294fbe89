// Minimal PNG files through libpng: 8-bit RGB pictures (change pictures, colour frames) and 16-bit
// greyscale images (depth frames in millimetres).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/point_cloud.h"

namespace smnet::client {

// 8-bit RGB, row-major, row 0 at the top.
struct RgbImage {
  int width = 0;
  int height = 0;
  // 3 * width * height bytes: r, g, b of each pixel.
  std::vector<uint8_t> rgb;

  RgbImage() = default;
  // A width x height image filled with `fill`.
  RgbImage(int w, int h, const Rgb& fill);

  Rgb At(int x, int y) const;
  void Set(int x, int y, const Rgb& color);
  bool Contains(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
};

// 16-bit greyscale, row-major, row 0 at the top.
struct Gray16Image {
  int width = 0;
  int height = 0;
  std::vector<uint16_t> values;
};

// Write an 8-bit RGB or a 16-bit greyscale PNG atomically (common/file_io.h); throw InputError naming the
// path when the image is inconsistent or the file cannot be written.
void WriteRgbPng(const std::string& path, const RgbImage& image);
void WriteGray16Png(const std::string& path, const Gray16Image& image);

// Reads an 8-bit PNG as RGB (greyscale and palette images are expanded, alpha is dropped); throws
// InputError naming the path for a missing, corrupt or 16-bit file.
RgbImage ReadRgbPng(const std::string& path);
// Reads a 16-bit greyscale PNG; throws InputError naming the path for a missing or corrupt file or any
// other kind of PNG.
Gray16Image ReadGray16Png(const std::string& path);

}  // namespace smnet::client
