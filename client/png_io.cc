#include "client/png_io.h"

#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>

#include "common/error.h"
#include "common/file_io.h"

namespace smnet::client {
namespace {

// What libpng's callbacks share with the code that drives them. Only plain data lives in the functions
// that call setjmp, so libpng's longjmp on an error skips no destructor.
struct PngIo {
  const uint8_t* data = nullptr;
  size_t size = 0;
  size_t offset = 0;
  std::vector<uint8_t>* out = nullptr;
  char error[256] = {};
};

void OnError(png_structp png, png_const_charp message) {
  PngIo* io = static_cast<PngIo*>(png_get_error_ptr(png));
  std::snprintf(io->error, sizeof(io->error), "%s", message);
  png_longjmp(png, 1);
}

void OnWarning(png_structp, png_const_charp) {}

void OnRead(png_structp png, png_bytep out, png_size_t length) {
  PngIo* io = static_cast<PngIo*>(png_get_io_ptr(png));
  if (length > io->size - io->offset) png_error(png, "the file ends too early");
  std::memcpy(out, io->data + io->offset, length);
  io->offset += length;
}

void OnWrite(png_structp png, png_bytep data, png_size_t length) {
  std::vector<uint8_t>& out = *static_cast<PngIo*>(png_get_io_ptr(png))->out;
  out.insert(out.end(), data, data + length);
}

void OnFlush(png_structp) {}

// The image to encode or the decoded one; rows are `row_bytes` apart in `pixels`.
struct Raster {
  int width = 0;
  int height = 0;
  int bit_depth = 8;
  int color_type = PNG_COLOR_TYPE_RGB;
  uint8_t* pixels = nullptr;
  size_t row_bytes = 0;
};

// Encodes `raster` into io->out; false with io->error set on failure. 16-bit samples are native-endian.
bool Encode(const Raster& raster, PngIo* io) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, io, OnError, OnWarning);
  if (png == nullptr) return false;
  png_infop info = png_create_info_struct(png);
  if (info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, io, OnWrite, OnFlush);
  png_set_IHDR(png, info, static_cast<png_uint_32>(raster.width), static_cast<png_uint_32>(raster.height),
               raster.bit_depth, raster.color_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  if (raster.bit_depth == 16) png_set_swap(png);
  for (int y = 0; y < raster.height; ++y) png_write_row(png, raster.pixels + static_cast<size_t>(y) * raster.row_bytes);
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

// Reads the header of io->data into `raster` (after the transformations for `want_16_bit` or 8-bit RGB)
// and, when raster->pixels is set, the pixels. Called twice: once for the size, once to fill the buffer.
bool Decode(bool want_16_bit, Raster* raster, PngIo* io) {
  io->offset = 0;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, io, OnError, OnWarning);
  if (png == nullptr) return false;
  png_infop info = png_create_info_struct(png);
  if (info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_set_read_fn(png, io, OnRead);
  png_read_info(png, info);
  const int bit_depth = png_get_bit_depth(png, info);
  const int color_type = png_get_color_type(png, info);
  if (want_16_bit) {
    if (bit_depth != 16 || color_type != PNG_COLOR_TYPE_GRAY) {
      std::snprintf(io->error, sizeof(io->error), "not a 16-bit greyscale PNG (bit depth %d, colour type %d)",
                    bit_depth, color_type);
      png_destroy_read_struct(&png, &info, nullptr);
      return false;
    }
    png_set_swap(png);
  } else {
    if (bit_depth == 16) {
      std::snprintf(io->error, sizeof(io->error), "a 16-bit PNG where an 8-bit colour image is expected");
      png_destroy_read_struct(&png, &info, nullptr);
      return false;
    }
    png_set_expand(png);
    png_set_strip_alpha(png);
    if (color_type == PNG_COLOR_TYPE_GRAY || color_type == PNG_COLOR_TYPE_GRAY_ALPHA) png_set_gray_to_rgb(png);
  }
  const int passes = png_set_interlace_handling(png);
  png_read_update_info(png, info);
  raster->width = static_cast<int>(png_get_image_width(png, info));
  raster->height = static_cast<int>(png_get_image_height(png, info));
  raster->row_bytes = png_get_rowbytes(png, info);
  raster->bit_depth = want_16_bit ? 16 : 8;
  raster->color_type = want_16_bit ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB;
  if (raster->pixels != nullptr) {
    png_bytep rows[1];
    for (int pass = 0; pass < passes; ++pass) {
      for (int y = 0; y < raster->height; ++y) {
        rows[0] = raster->pixels + static_cast<size_t>(y) * raster->row_bytes;
        png_read_rows(png, rows, nullptr, 1);
      }
    }
    png_read_end(png, nullptr);
  }
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

// Largest side this reader accepts, so a corrupt header cannot make it allocate gigabytes.
constexpr int kMaxSide = 1 << 15;

void WritePng(const std::string& path, Raster raster) {
  std::vector<uint8_t> bytes;
  PngIo io;
  io.out = &bytes;
  if (!Encode(raster, &io)) throw InputError(path + ": cannot encode the PNG: " + io.error);
  WriteFileAtomically(path, bytes.data(), bytes.size());
}

// The file's bytes and its decoded size; the caller sizes the buffer and decodes again.
template <typename Pixel>
std::vector<Pixel> ReadPng(const std::string& path, bool want_16_bit, int channels, int* width, int* height) {
  const std::string bytes = ReadFileToString(path);
  PngIo io;
  io.data = reinterpret_cast<const uint8_t*>(bytes.data());
  io.size = bytes.size();
  Raster raster;
  if (!Decode(want_16_bit, &raster, &io)) throw InputError(path + ": " + (io.error[0] ? io.error : "not a PNG"));
  if (raster.width < 1 || raster.height < 1 || raster.width > kMaxSide || raster.height > kMaxSide ||
      raster.row_bytes != static_cast<size_t>(raster.width) * channels * sizeof(Pixel)) {
    throw InputError(path + ": unsupported PNG of " + std::to_string(raster.width) + "x" +
                     std::to_string(raster.height) + " pixels");
  }
  std::vector<Pixel> pixels(static_cast<size_t>(raster.width) * raster.height * channels);
  raster.pixels = reinterpret_cast<uint8_t*>(pixels.data());
  if (!Decode(want_16_bit, &raster, &io)) throw InputError(path + ": " + io.error);
  *width = raster.width;
  *height = raster.height;
  return pixels;
}

}  // namespace

RgbImage::RgbImage(int w, int h, const Rgb& fill) : width(w), height(h), rgb(static_cast<size_t>(w) * h * 3) {
  for (size_t i = 0; i < rgb.size(); i += 3) {
    rgb[i] = fill[0];
    rgb[i + 1] = fill[1];
    rgb[i + 2] = fill[2];
  }
}

Rgb RgbImage::At(int x, int y) const {
  SMNET_CHECK(Contains(x, y));
  const size_t i = (static_cast<size_t>(y) * width + x) * 3;
  return Rgb(rgb[i], rgb[i + 1], rgb[i + 2]);
}

void RgbImage::Set(int x, int y, const Rgb& color) {
  SMNET_CHECK(Contains(x, y));
  const size_t i = (static_cast<size_t>(y) * width + x) * 3;
  rgb[i] = color[0];
  rgb[i + 1] = color[1];
  rgb[i + 2] = color[2];
}

void WriteRgbPng(const std::string& path, const RgbImage& image) {
  if (image.width < 1 || image.height < 1 || image.rgb.size() != static_cast<size_t>(image.width) * image.height * 3) {
    throw InputError(path + ": cannot write an RGB image of " + std::to_string(image.width) + "x" +
                     std::to_string(image.height) + " pixels with " + std::to_string(image.rgb.size()) + " bytes");
  }
  Raster raster;
  raster.width = image.width;
  raster.height = image.height;
  raster.pixels = const_cast<uint8_t*>(image.rgb.data());
  raster.row_bytes = static_cast<size_t>(image.width) * 3;
  WritePng(path, raster);
}

void WriteGray16Png(const std::string& path, const Gray16Image& image) {
  if (image.width < 1 || image.height < 1 || image.values.size() != static_cast<size_t>(image.width) * image.height) {
    throw InputError(path + ": cannot write a 16-bit image of " + std::to_string(image.width) + "x" +
                     std::to_string(image.height) + " pixels with " + std::to_string(image.values.size()) + " values");
  }
  Raster raster;
  raster.width = image.width;
  raster.height = image.height;
  raster.bit_depth = 16;
  raster.color_type = PNG_COLOR_TYPE_GRAY;
  raster.pixels = reinterpret_cast<uint8_t*>(const_cast<uint16_t*>(image.values.data()));
  raster.row_bytes = static_cast<size_t>(image.width) * 2;
  WritePng(path, raster);
}

RgbImage ReadRgbPng(const std::string& path) {
  RgbImage image;
  image.rgb = ReadPng<uint8_t>(path, false, 3, &image.width, &image.height);
  return image;
}

Gray16Image ReadGray16Png(const std::string& path) {
  Gray16Image image;
  image.values = ReadPng<uint16_t>(path, true, 1, &image.width, &image.height);
  return image;
}

}  // namespace smnet::client
