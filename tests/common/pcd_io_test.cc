#include "common/pcd_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "common/error.h"

namespace smnet {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

void Put(std::string* out, const void* value, size_t size) { out->append(static_cast<const char*>(value), size); }

uint32_t Bits(float f) {
  uint32_t bits;
  std::memcpy(&bits, &f, 4);
  return bits;
}

float FloatOf(uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

// The header of PCL's own format documentation, with a packed float colour written as PCL writes it in
// ascii (the integer of its bits) and a missing return as "nan".
TEST(PcdIo, ReadsPclsAsciiLayoutAndDropsMissingReturns) {
  const std::string file =
      "# .PCD v.7 - Point Cloud Data file format\n"
      "VERSION .7\n"
      "FIELDS x y z rgb\n"
      "SIZE 4 4 4 4\n"
      "TYPE F F F F\n"
      "COUNT 1 1 1 1\n"
      "WIDTH 3\n"
      "HEIGHT 1\n"
      "VIEWPOINT 0 0 0 1 0 0 0\n"
      "POINTS 3\n"
      "DATA ascii\n"
      "0.93773 0.33763 0 4278190335\n"     // 0xFF0000FF: blue, opaque
      "nan nan nan 4278190335\n"
      "-1.5 2.25 0.5 4294901760\n";        // 0xFFFF0000: red
  const PointCloud cloud = ParsePcd(file, "doc.pcd");
  ASSERT_EQ(cloud.size(), 2u);
  ASSERT_TRUE(cloud.HasColors());
  EXPECT_FLOAT_EQ(cloud.positions[0].x(), 0.93773f);
  EXPECT_FLOAT_EQ(cloud.positions[0].y(), 0.33763f);
  EXPECT_EQ(cloud.colors[0], Rgb(0, 0, 255));
  EXPECT_FLOAT_EQ(cloud.positions[1].x(), -1.5f);
  EXPECT_EQ(cloud.colors[1], Rgb(255, 0, 0));
}

TEST(PcdIo, ReadsAnAsciiColourWrittenAsItsFloat) {
  const uint32_t bits = 0x00102030;
  char text[64];
  std::snprintf(text, sizeof(text), "%.9g", FloatOf(bits));
  const std::string file = std::string("FIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n") +
                           "1 2 3 " + text + "\n";
  const PointCloud cloud = ParsePcd(file, "open3d.pcd");
  ASSERT_EQ(cloud.size(), 1u);
  EXPECT_EQ(cloud.colors[0], Rgb(0x10, 0x20, 0x30));
}

// A binary organised cloud with fields around the ones read: normals, a COUNT 3 descriptor, double z.
TEST(PcdIo, ReadsBinaryRecordsAndSkipsOtherFields) {
  std::string file =
      "VERSION 0.7\nFIELDS normal_x x y z rgba hist\nSIZE 4 4 4 8 4 2\nTYPE F F F F U U\nCOUNT 1 1 1 1 1 3\n"
      "WIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA binary\n";
  for (int i = 0; i < 4; ++i) {
    const float normal = 0.5f, x = static_cast<float>(i), y = i == 2 ? FloatOf(0x7fc00000) : -1.0f;  // point 2 missing
    const double z = 0.125 * i;
    const uint32_t rgba = 0xFF000000u | static_cast<uint32_t>(10 * i) << 16 | static_cast<uint32_t>(20 * i) << 8 | 7u;
    const uint16_t hist[3] = {1, 2, 3};
    Put(&file, &normal, 4);
    Put(&file, &x, 4);
    Put(&file, &y, 4);
    Put(&file, &z, 8);
    Put(&file, &rgba, 4);
    Put(&file, hist, 6);
  }
  const PointCloud cloud = ParsePcd(file, "organised.pcd");
  ASSERT_EQ(cloud.size(), 3u);
  EXPECT_EQ(cloud.positions[2], Eigen::Vector3f(3.0f, -1.0f, 0.375f));
  EXPECT_EQ(cloud.colors[2], Rgb(30, 60, 7));
  EXPECT_FALSE(ParsePcd("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nHEIGHT 1\nDATA binary\n", "empty.pcd").HasColors());
}

// LZF streams built by hand from liblzf's format: literal runs and back references, one overlapping itself.
TEST(PcdIo, LzfDecompressesLiteralsAndBackReferences) {
  // "abc" as a literal run, then a reference of 5 + 2 = 7 bytes starting three bytes back.
  const std::vector<uint8_t> stream = {2, 'a', 'b', 'c', (7 - 2) << 5, 2};
  EXPECT_EQ(LzfDecompress(stream.data(), stream.size(), 3 + 7, "lzf"), "abcabcabca");
  // A long reference (length code 7 plus an extra byte) repeating one byte 40 times.
  const std::vector<uint8_t> run = {0, 'z', 7 << 5, 40 - 2 - 7, 0};
  EXPECT_EQ(LzfDecompress(run.data(), run.size(), 41, "lzf"), std::string(41, 'z'));
  const std::vector<uint8_t> before_start = {0, 'a', 1 << 5, 5};
  EXPECT_THAT([&] { LzfDecompress(before_start.data(), before_start.size(), 4, "lzf"); },
              ThrowsMessage<InputError>(HasSubstr("before the start")));
  EXPECT_THAT([&] { LzfDecompress(stream.data(), stream.size(), 5, "lzf"); },
              ThrowsMessage<InputError>(HasSubstr("more than 5 bytes")));
  EXPECT_THAT([&] { LzfDecompress(stream.data(), 3, 3, "lzf"); }, ThrowsMessage<InputError>(HasSubstr("past the end")));
  EXPECT_THAT([&] { LzfDecompress(stream.data(), stream.size(), 12, "lzf"); },
              ThrowsMessage<InputError>(HasSubstr("decompresses to 10 bytes, the header says 12")));
}

// binary_compressed: the records transposed field by field, then LZF (here one literal run per 32 bytes).
TEST(PcdIo, ReadsBinaryCompressedFieldByField) {
  std::string raw;
  const float xs[2] = {1.0f, 2.0f}, ys[2] = {3.0f, 4.0f}, zs[2] = {5.0f, 6.0f};
  const uint32_t rgb[2] = {Bits(FloatOf(0x00010203)), 0x00FFFFFF};
  Put(&raw, xs, 8);
  Put(&raw, ys, 8);
  Put(&raw, zs, 8);
  Put(&raw, rgb, 8);
  std::string compressed;
  for (size_t at = 0; at < raw.size(); at += 32) {
    const size_t n = std::min<size_t>(32, raw.size() - at);
    compressed.push_back(static_cast<char>(n - 1));
    compressed.append(raw, at, n);
  }
  std::string file = "FIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary_compressed\n";
  const uint32_t sizes[2] = {static_cast<uint32_t>(compressed.size()), static_cast<uint32_t>(raw.size())};
  Put(&file, sizes, 8);
  file += compressed;
  const PointCloud cloud = ParsePcd(file, "compressed.pcd");
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_EQ(cloud.positions[1], Eigen::Vector3f(2.0f, 4.0f, 6.0f));
  EXPECT_EQ(cloud.colors[0], Rgb(1, 2, 3));
  EXPECT_EQ(cloud.colors[1], Rgb(255, 255, 255));
  // A raw size that no LZF stream of that length can reach is refused before it is allocated.
  std::string bomb = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 10000000\nHEIGHT 1\nDATA binary_compressed\n";
  const uint32_t bomb_sizes[2] = {4, 120000000};
  Put(&bomb, bomb_sizes, 8);
  bomb += std::string(4, '\0');
  EXPECT_THAT([&] { ParsePcd(bomb, "bomb.pcd"); }, ThrowsMessage<InputError>(HasSubstr("cannot hold 120000000 raw bytes")));
}

TEST(PcdIo, ErrorsNameTheFileAndWhatIsWrong) {
  const std::string head = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n";
  const auto error = [](const std::string& file) {
    try {
      ParsePcd(file, "bad.pcd");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(error("FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2\n"), HasSubstr("bad.pcd: FIELDS lacks x, y or z"));
  EXPECT_THAT(error(head + "WIDTH 2\nHEIGHT 1\nPOINTS 3\nDATA ascii\n"), HasSubstr("POINTS 3 is not WIDTH x HEIGHT = 2"));
  EXPECT_THAT(error(head + "WIDTH 1\nHEIGHT 1\nDATA ascii\n1 2\n"), HasSubstr("point 0 has 2 values, the fields 3"));
  EXPECT_THAT(error(head + "WIDTH 2\nHEIGHT 1\nDATA ascii\n1 2 3\n"), HasSubstr("the data ends after 1 of 2 points"));
  EXPECT_THAT(error(head + "WIDTH 1\nHEIGHT 1\nDATA ascii\n1 two 3\n"), HasSubstr("point 0: 'two' is not a number"));
  EXPECT_THAT(error(head + "WIDTH 2\nHEIGHT 1\nDATA binary\n12345678"), HasSubstr("binary data of 8 bytes, 2 points of 12 bytes need 24"));
  EXPECT_THAT(error(head + "WIDTH 1\nHEIGHT 1\nDATA xml\n"), HasSubstr("header line 6: DATA 'xml' is none of"));
  EXPECT_THAT(error(head + "WIDTH 1\nHEIGHT 1\n"), HasSubstr("the header ends before its DATA line"));
  EXPECT_THAT(error("FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n"), HasSubstr("field 'z' has SIZE 3"));
  EXPECT_THAT(error("FIELDS x y z\nSIZE 4 4 4\nTYPE F F U\nWIDTH 1\nHEIGHT 1\nDATA ascii\n"), HasSubstr("positions are F"));
  EXPECT_THAT(error("ply\nformat ascii 1.0\n"), HasSubstr("header line 1: unknown header key 'ply' (not a PCD file?)"));
  EXPECT_THAT(error(head + "WIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0\nDATA ascii\n"), HasSubstr("VIEWPOINT takes 7 numbers"));
  PcdReadLimits limits;
  limits.max_points = 10;
  EXPECT_THAT([&] { ParsePcd(head + "WIDTH 11\nHEIGHT 1\nDATA binary\n", "big.pcd", limits); },
              ThrowsMessage<InputError>(HasSubstr("exceeds the limit of 10 points")));
  EXPECT_THAT([] { ReadPcd("/nonexistent/cloud.pcd"); }, ThrowsMessage<InputError>(HasSubstr("/nonexistent/cloud.pcd")));
}

}  // namespace
}  // namespace smnet
