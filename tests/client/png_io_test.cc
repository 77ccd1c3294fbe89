// PNG writing and reading through libpng: both kinds round-trip exactly; wrong kinds and bad files fail
// with the path in the message.
#include "client/png_io.h"

#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "tests/client/client_testing.h"

namespace smnet::client {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(PngIoTest, RgbImagesRoundTrip) {
  const testing::ScratchDir dir("png_rgb");
  RgbImage image(7, 5, Rgb(255, 255, 255));
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 7; ++x) image.Set(x, y, Rgb(static_cast<uint8_t>(30 * x), static_cast<uint8_t>(50 * y), 9));
  }
  WriteRgbPng(dir / "a.png", image);
  const RgbImage read = ReadRgbPng(dir / "a.png");
  EXPECT_EQ(read.width, 7);
  EXPECT_EQ(read.height, 5);
  EXPECT_EQ(read.rgb, image.rgb);
}

TEST(PngIoTest, SixteenBitImagesRoundTrip) {
  const testing::ScratchDir dir("png_16");
  Gray16Image image;
  image.width = 3;
  image.height = 2;
  image.values = {0, 1, 255, 256, 4660, 65535};
  WriteGray16Png(dir / "d.png", image);
  const Gray16Image read = ReadGray16Png(dir / "d.png");
  EXPECT_EQ(read.width, 3);
  EXPECT_EQ(read.height, 2);
  EXPECT_EQ(read.values, image.values);
}

TEST(PngIoTest, WrongKindsAndBadFilesFailNamingThePath) {
  const testing::ScratchDir dir("png_bad");
  WriteRgbPng(dir / "rgb.png", RgbImage(2, 2, Rgb(1, 2, 3)));
  Gray16Image depth;
  depth.width = depth.height = 2;
  depth.values.assign(4, 1000);
  WriteGray16Png(dir / "depth.png", depth);
  EXPECT_THAT([&] { ReadGray16Png(dir / "rgb.png"); },
              ThrowsMessage<InputError>(HasSubstr("rgb.png: not a 16-bit greyscale PNG")));
  EXPECT_THAT([&] { ReadRgbPng(dir / "depth.png"); }, ThrowsMessage<InputError>(HasSubstr("depth.png: a 16-bit PNG")));
  EXPECT_THAT([&] { ReadRgbPng(dir / "missing.png"); }, ThrowsMessage<InputError>(HasSubstr("missing.png")));
  std::ofstream(dir / "text.png") << "not a png at all";
  EXPECT_THAT([&] { ReadRgbPng(dir / "text.png"); }, ThrowsMessage<InputError>(HasSubstr("text.png: ")));
  // A PNG cut short.
  std::ifstream in(dir / "rgb.png", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(dir / "cut.png", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_THAT([&] { ReadRgbPng(dir / "cut.png"); }, ThrowsMessage<InputError>(HasSubstr("cut.png: ")));
  RgbImage inconsistent(2, 2, Rgb(0, 0, 0));
  inconsistent.rgb.pop_back();
  EXPECT_THAT([&] { WriteRgbPng(dir / "x.png", inconsistent); },
              ThrowsMessage<InputError>(HasSubstr("x.png: cannot write an RGB image of 2x2 pixels with 11 bytes")));
}

}  // namespace
}  // namespace smnet::client
