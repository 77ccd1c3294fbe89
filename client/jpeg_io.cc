#include "client/jpeg_io.h"

#include <turbojpeg.h>

#include <fstream>
#include <memory>

#include "common/error.h"
#include "common/file_io.h"

namespace smnet::client {
namespace {

struct TjDestroyer {
  void operator()(void* handle) const { tjDestroy(handle); }
};

constexpr int kMaxSide = 16384;

}  // namespace

RgbImage ReadRgbJpeg(const std::string& path) {
  const std::string bytes = ReadFileToString(path);
  std::unique_ptr<void, TjDestroyer> handle(tjInitDecompress());
  if (!handle) throw Error(path + ": TurboJPEG could not start: " + tjGetErrorStr2(nullptr));
  int width = 0, height = 0, subsampling = 0, colorspace = 0;
  auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  if (tjDecompressHeader3(handle.get(), data, bytes.size(), &width, &height, &subsampling, &colorspace) != 0) {
    throw InputError(path + ": not a JPEG file we can read (" + tjGetErrorStr2(handle.get()) + ")");
  }
  if (width < 1 || height < 1 || width > kMaxSide || height > kMaxSide) {
    throw InputError(path + ": a " + std::to_string(width) + "x" + std::to_string(height) + " JPEG (1 to " +
                     std::to_string(kMaxSide) + " pixels a side)");
  }
  RgbImage image;
  image.width = width;
  image.height = height;
  image.rgb.resize(3 * static_cast<size_t>(width) * static_cast<size_t>(height));
  // TJFLAG_STOPONWARNING: a truncated or corrupt stream is an error, not a partly grey image.
  if (tjDecompress2(handle.get(), data, bytes.size(), image.rgb.data(), width, 0, height, TJPF_RGB,
                    TJFLAG_ACCURATEDCT | TJFLAG_STOPONWARNING) != 0) {
    throw InputError(path + ": corrupt JPEG data (" + tjGetErrorStr2(handle.get()) + ")");
  }
  return image;
}

RgbImage ReadRgbImage(const std::string& path) {
  // A JPEG starts with its SOI marker and the next marker's 0xFF; anything else goes to the PNG reader,
  // which names what is wrong.
  unsigned char head[3] = {0, 0, 0};
  std::ifstream file(path, std::ios::binary);
  file.read(reinterpret_cast<char*>(head), 3);
  if (file.gcount() == 3 && head[0] == 0xFF && head[1] == 0xD8 && head[2] == 0xFF) return ReadRgbJpeg(path);
  return ReadRgbPng(path);
}

}  // namespace smnet::client
