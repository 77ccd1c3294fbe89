// Reading JPEG colour images (ScanNet's colour frames) through libjpeg-turbo's TurboJPEG API.
#pragma once

#include <string>

#include "client/png_io.h"

namespace smnet::client {

// Reads a baseline or progressive JPEG as 8-bit RGB (greyscale and CMYK are converted); throws InputError
// naming the path for a missing, corrupt or truncated file, or one larger than 16384 pixels a side.
RgbImage ReadRgbJpeg(const std::string& path);

// Reads `path` as a PNG or a JPEG, by its first bytes rather than its name.
RgbImage ReadRgbImage(const std::string& path);

}  // namespace smnet::client
