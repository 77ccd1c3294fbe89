#include "common/ply_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cfloat>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "common/error.h"

namespace smnet {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

constexpr bool kHostBigEndian = __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__;

enum class Format { kAscii, kLittleEndian, kBigEndian };

std::string FormatLine(Format format) {
  switch (format) {
    case Format::kAscii:
      return "format ascii 1.0\n";
    case Format::kLittleEndian:
      return "format binary_little_endian 1.0\n";
    case Format::kBigEndian:
      return "format binary_big_endian 1.0\n";
  }
  return "";
}

// A unique path under the test temp directory; the file and its ".tmp" sibling go at scope exit.
class TempPlyPath {
 public:
  TempPlyPath() {
    static int counter = 0;
    const testing::TestInfo* info = testing::UnitTest::GetInstance()->current_test_info();
    const std::string file = std::string("smnet_") + info->test_suite_name() + "_" + info->name() + "_" +
                             std::to_string(getpid()) + "_" + std::to_string(counter++) + ".ply";
    path_ = (std::filesystem::path(testing::TempDir()) / file).string();
  }

  TempPlyPath(const TempPlyPath&) = delete;
  TempPlyPath& operator=(const TempPlyPath&) = delete;

  ~TempPlyPath() {
    std::error_code error;
    std::filesystem::remove(path_, error);
    std::filesystem::remove(path_ + ".tmp", error);
  }

  const std::string& str() const { return path_; }

 private:
  std::string path_;
};

std::string ReadFile(const std::string& path) {
  std::ifstream stream(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(stream), std::istreambuf_iterator<char>());
}

void WriteFile(const std::string& path, const std::string& bytes) {
  std::ofstream stream(path, std::ios::binary);
  stream.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Random positions (metres) and colours, led by the floats whose decimal form is hardest to round trip.
PointCloud RandomCloud(size_t n, bool with_colors, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> coordinate(-500.0f, 500.0f);
  std::uniform_int_distribution<int> channel(0, 255);
  PointCloud cloud;
  for (size_t i = 0; i < n; ++i) {
    cloud.positions.emplace_back(coordinate(rng), coordinate(rng), coordinate(rng));
    if (with_colors) {
      cloud.colors.emplace_back(static_cast<uint8_t>(channel(rng)), static_cast<uint8_t>(channel(rng)),
                                static_cast<uint8_t>(channel(rng)));
    }
  }
  if (n >= 2) {
    cloud.positions[0] = Eigen::Vector3f(-0.0f, FLT_MAX, -FLT_MAX);
    cloud.positions[1] = Eigen::Vector3f(FLT_MIN, std::numeric_limits<float>::denorm_min(), 0.1f);
  }
  return cloud;
}

void ExpectBitIdentical(const PointCloud& expected, const PointCloud& actual) {
  ASSERT_EQ(expected.size(), actual.size());
  ASSERT_EQ(expected.HasColors(), actual.HasColors());
  EXPECT_EQ(0,
            std::memcmp(expected.positions.data(), actual.positions.data(), expected.size() * sizeof(Eigen::Vector3f)));
  EXPECT_TRUE(expected.colors == actual.colors);
}

// Appends `value` as a `T` in the given byte order.
template <typename T>
void Put(T value, bool big_endian, std::string* bytes) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  if (big_endian != kHostBigEndian) std::reverse(raw, raw + sizeof(T));
  bytes->append(raw, sizeof(T));
}

// Appends `value` as PLY type `type` (either spelling) in `format`; an ascii value ends with a space.
void PutValue(const std::string& type, double value, Format format, std::string* bytes) {
  if (format == Format::kAscii) {
    char number[64];
    std::snprintf(number, sizeof(number), "%.17g ", value);
    *bytes += number;
    return;
  }
  const bool big = format == Format::kBigEndian;
  if (type == "char" || type == "int8") return Put(static_cast<int8_t>(value), big, bytes);
  if (type == "uchar" || type == "uint8") return Put(static_cast<uint8_t>(value), big, bytes);
  if (type == "short" || type == "int16") return Put(static_cast<int16_t>(value), big, bytes);
  if (type == "ushort" || type == "uint16") return Put(static_cast<uint16_t>(value), big, bytes);
  if (type == "int" || type == "int32") return Put(static_cast<int32_t>(value), big, bytes);
  if (type == "uint" || type == "uint32") return Put(static_cast<uint32_t>(value), big, bytes);
  if (type == "float" || type == "float32") return Put(static_cast<float>(value), big, bytes);
  ASSERT_TRUE(type == "double" || type == "float64") << type;
  Put(value, big, bytes);
}

void EndInstance(Format format, std::string* bytes) {
  if (format == Format::kAscii) *bytes += "\n";
}

// Three points with values exact in float, and their colours.
const Eigen::Vector3f kSamplePositions[3] = {{1.5f, -2.25f, 3.0f}, {0.125f, 4.0f, -8.5f}, {1e6f, -0.0625f, 7.75f}};
const Rgb kSampleColors[3] = {{10, 20, 30}, {255, 0, 128}, {1, 2, 3}};

void ExpectSample(const PointCloud& cloud, bool with_colors) {
  ASSERT_EQ(cloud.size(), 3u);
  ASSERT_EQ(cloud.HasColors(), with_colors);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(cloud.positions[i], kSamplePositions[i]) << "point " << i;
    if (with_colors) {
      EXPECT_EQ(cloud.colors[i], kSampleColors[i]) << "point " << i;
    }
  }
}

// The sample as `element vertex 3` with float x, y, z and uchar red, green, blue (and `extra`
// uchar properties after them, e.g. "alpha"), then `element face 2` of vertex_indices lists.
std::string SampleFile(Format format, const std::vector<std::string>& extra = {}) {
  std::string bytes = "ply\n" + FormatLine(format) +
                      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                      "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  for (const std::string& property : extra) bytes += "property uchar " + property + "\n";
  bytes += "element face 2\nproperty list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 3; ++i) {
    for (int axis = 0; axis < 3; ++axis) PutValue("float", kSamplePositions[i][axis], format, &bytes);
    for (int channel = 0; channel < 3; ++channel) PutValue("uchar", kSampleColors[i][channel], format, &bytes);
    for (size_t k = 0; k < extra.size(); ++k) PutValue("uchar", 255, format, &bytes);
    EndInstance(format, &bytes);
  }
  for (int face = 0; face < 2; ++face) {
    PutValue("uchar", 3, format, &bytes);
    for (int k = 0; k < 3; ++k) PutValue("int", (face + k) % 3, format, &bytes);
    EndInstance(format, &bytes);
  }
  return bytes;
}

// A header for `element vertex <count>` with the given property lines, then the `after` lines
// (more elements) and end_header.
std::string Header(Format format, int count, const std::string& properties, const std::string& after = "") {
  return "ply\n" + FormatLine(format) + "element vertex " + std::to_string(count) + "\n" + properties + after +
         "end_header\n";
}

const std::string kXyz = "property float x\nproperty float y\nproperty float z\n";

// The message of the InputError that parsing `bytes` throws; fails the test when there is none.
std::string ParseError(const std::string& bytes, const PlyReadLimits& limits = {}) {
  try {
    ParsePly(bytes, "test.ply", limits);
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), StartsWith("test.ply: "));
    return error.what();
  }
  ADD_FAILURE() << "no InputError for:\n" << bytes.substr(0, 400);
  return "";
}

TEST(PlyRoundTrip, BinaryWithColors) {
  const TempPlyPath path;
  const PointCloud cloud = RandomCloud(1000, true, 1);
  WritePly(path.str(), cloud);
  ExpectBitIdentical(cloud, ReadPly(path.str()));
}

TEST(PlyRoundTrip, BinaryWithoutColors) {
  const TempPlyPath path;
  const PointCloud cloud = RandomCloud(1000, false, 2);
  WritePly(path.str(), cloud);
  ExpectBitIdentical(cloud, ReadPly(path.str()));
}

TEST(PlyRoundTrip, AsciiWithColors) {
  const TempPlyPath path;
  const PointCloud cloud = RandomCloud(1000, true, 3);
  WritePly(path.str(), cloud, PlyWriteOptions{false});
  ExpectBitIdentical(cloud, ReadPly(path.str()));
}

TEST(PlyRoundTrip, AsciiWithoutColors) {
  const TempPlyPath path;
  const PointCloud cloud = RandomCloud(1000, false, 4);
  WritePly(path.str(), cloud, PlyWriteOptions{false});
  ExpectBitIdentical(cloud, ReadPly(path.str()));
}

TEST(PlyRoundTrip, EmptyCloud) {
  for (const bool binary : {true, false}) {
    const TempPlyPath path;
    WritePly(path.str(), PointCloud(), PlyWriteOptions{binary});
    const PointCloud read = ReadPly(path.str());
    EXPECT_TRUE(read.empty());
    EXPECT_FALSE(read.HasColors());
  }
}

TEST(PlyRoundTrip, WritesTheDeclaredHeaderAndSize) {
  const TempPlyPath path;
  PointCloud cloud = RandomCloud(7, true, 5);
  WritePly(path.str(), cloud);
  const std::string bytes = ReadFile(path.str());
  const std::string header = "ply\nformat binary_little_endian 1.0\ncomment written by smnet\nelement vertex 7\n" +
                             kXyz + "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  EXPECT_EQ(bytes.substr(0, header.size()), header);
  EXPECT_EQ(bytes.size(), header.size() + 7 * 15);

  cloud.colors.clear();
  WritePly(path.str(), cloud, PlyWriteOptions{false});
  const std::string ascii = ReadFile(path.str());
  EXPECT_THAT(ascii, StartsWith("ply\nformat ascii 1.0\n"));
  EXPECT_THAT(ascii, HasSubstr("element vertex 7\n" + kXyz + "end_header\n"));
  EXPECT_EQ(std::count(ascii.begin(), ascii.end(), '\n'), 7 + 8);
}

TEST(PlyRoundTrip, OverwritesAndLeavesNoTempFile) {
  const TempPlyPath path;
  WritePly(path.str(), RandomCloud(100, true, 6));
  const PointCloud second = RandomCloud(10, false, 7);
  WritePly(path.str(), second);
  ExpectBitIdentical(second, ReadPly(path.str()));
  EXPECT_FALSE(std::filesystem::exists(path.str() + ".tmp"));
}

TEST(PlyWrite, FailureNamesPathAndOsError) {
  const std::string path =
      (std::filesystem::path(testing::TempDir()) / ("smnet_no_such_dir_" + std::to_string(getpid())) / "cloud.ply")
          .string();
  try {
    WritePly(path, RandomCloud(3, true, 8));
    FAIL() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), StartsWith(path));
    EXPECT_THAT(error.what(), HasSubstr(std::strerror(ENOENT)));
  }
}

TEST(PlyWrite, RejectsInconsistentCloudsWithoutWriting) {
  const TempPlyPath path;
  PointCloud cloud = RandomCloud(3, true, 9);
  cloud.colors.pop_back();
  EXPECT_THROW(WritePly(path.str(), cloud), InputError);
  cloud = RandomCloud(3, false, 10);
  cloud.positions[2].y() = std::numeric_limits<float>::quiet_NaN();
  try {
    WritePly(path.str(), cloud);
    FAIL() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("point 2"));
  }
  EXPECT_FALSE(std::filesystem::exists(path.str()));
  EXPECT_FALSE(std::filesystem::exists(path.str() + ".tmp"));
}

TEST(PlyRead, MissingFileNamesPathAndOsError) {
  const TempPlyPath path;
  try {
    ReadPly(path.str());
    FAIL() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), StartsWith(path.str()));
    EXPECT_THAT(error.what(), HasSubstr(std::strerror(ENOENT)));
  }
}

TEST(PlyRead, ReadsAFileFromDisk) {
  const TempPlyPath path;
  WriteFile(path.str(), SampleFile(Format::kLittleEndian));
  ExpectSample(ReadPly(path.str()), true);
}

TEST(PlyParse, SampleInAllFormats) {
  for (const Format format : {Format::kAscii, Format::kLittleEndian, Format::kBigEndian}) {
    SCOPED_TRACE(FormatLine(format));
    ExpectSample(ParsePly(SampleFile(format), "sample.ply"), true);
    ExpectSample(ParsePly(SampleFile(format, {"alpha"}), "sample.ply"), true);
  }
}

TEST(PlyParse, CloudCompareStyle) {
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\ncomment Author: CloudCompare (TELECOM PARISTECH/EDF R&D)\n"
      "obj_info Generated by CloudCompare!\nelement vertex 3\n" +
      kXyz + "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  for (int i = 0; i < 3; ++i) {
    for (int axis = 0; axis < 3; ++axis) Put(kSamplePositions[i][axis], false, &bytes);
    for (int channel = 0; channel < 3; ++channel) Put(kSampleColors[i][channel], false, &bytes);
  }
  ExpectSample(ParsePly(bytes, "cc.ply"), true);
}

// pcl::PLYWriter output for PointXYZRGBNormal: rgb as red, green, blue, alpha, normals, curvature,
// then a camera element.
std::string PclFile(Format format) {
  const std::vector<std::string> camera_floats = {"view_px", "view_py", "view_pz", "x_axisx", "x_axisy", "x_axisz",
                                                  "y_axisx", "y_axisy", "y_axisz", "z_axisx", "z_axisy", "z_axisz",
                                                  "focal",   "scalex",  "scaley",  "centerx", "centery"};
  std::string bytes = "ply\n" + FormatLine(format) + "comment PCL generated\nelement vertex 3\n" + kXyz +
                      "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n"
                      "property float nx\nproperty float ny\nproperty float nz\nproperty float curvature\n"
                      "element camera 1\n";
  for (const std::string& name : camera_floats) bytes += "property float " + name + "\n";
  bytes += "property int viewportx\nproperty int viewporty\nproperty float k1\nproperty float k2\nend_header\n";
  for (int i = 0; i < 3; ++i) {
    for (int axis = 0; axis < 3; ++axis) PutValue("float", kSamplePositions[i][axis], format, &bytes);
    for (int channel = 0; channel < 3; ++channel) PutValue("uchar", kSampleColors[i][channel], format, &bytes);
    PutValue("uchar", 255, format, &bytes);
    for (const double value : {0.0, 0.0, 1.0, 0.25}) PutValue("float", value, format, &bytes);
    EndInstance(format, &bytes);
  }
  for (size_t k = 0; k < camera_floats.size(); ++k) PutValue("float", 0.5 * k, format, &bytes);
  for (const double value : {640.0, 480.0}) PutValue("int", value, format, &bytes);
  for (const double value : {0.0, 0.0}) PutValue("float", value, format, &bytes);
  EndInstance(format, &bytes);
  return bytes;
}

TEST(PlyParse, PclStyleWithCamera) {
  for (const Format format : {Format::kAscii, Format::kLittleEndian, Format::kBigEndian}) {
    SCOPED_TRACE(FormatLine(format));
    ExpectSample(ParsePly(PclFile(format), "pcl.ply"), true);
  }
}

// VCGLIB (MeshLab) output: normals between xyz and the colours, then faces.
std::string MeshLabFile(Format format, int num_faces) {
  std::string bytes = "ply\n" + FormatLine(format) + "comment VCGLIB generated\nelement vertex 3\n" + kXyz +
                      "property float nx\nproperty float ny\nproperty float nz\nproperty uchar red\n"
                      "property uchar green\nproperty uchar blue\nproperty uchar alpha\nelement face " +
                      std::to_string(num_faces) + "\nproperty list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 3; ++i) {
    for (int axis = 0; axis < 3; ++axis) PutValue("float", kSamplePositions[i][axis], format, &bytes);
    for (const double value : {0.0, 1.0, 0.0}) PutValue("float", value, format, &bytes);
    for (int channel = 0; channel < 3; ++channel) PutValue("uchar", kSampleColors[i][channel], format, &bytes);
    PutValue("uchar", 255, format, &bytes);
    EndInstance(format, &bytes);
  }
  for (int face = 0; face < num_faces; ++face) {
    const int corners = 3 + face % 2;
    PutValue("uchar", corners, format, &bytes);
    for (int k = 0; k < corners; ++k) PutValue("int", k % 3, format, &bytes);
    EndInstance(format, &bytes);
  }
  return bytes;
}

TEST(PlyParse, MeshLabStyleWithFaces) {
  for (const Format format : {Format::kAscii, Format::kLittleEndian, Format::kBigEndian}) {
    for (const int num_faces : {0, 1, 5}) {
      SCOPED_TRACE(FormatLine(format) + std::to_string(num_faces) + " faces");
      ExpectSample(ParsePly(MeshLabFile(format, num_faces), "meshlab.ply"), true);
    }
  }
}

// Faces of 0 and 4 corners, then the sample positions without colours.
std::string FacesFirstFile(Format format) {
  std::string bytes = "ply\n" + FormatLine(format) +
                      "element face 2\nproperty list uint short vertex_indices\nproperty uchar flags\n"
                      "element vertex 3\n" +
                      kXyz + "end_header\n";
  for (int face = 0; face < 2; ++face) {
    PutValue("uint", 4 * face, format, &bytes);
    for (int k = 0; k < 4 * face; ++k) PutValue("short", -k, format, &bytes);
    PutValue("uchar", 7, format, &bytes);
    EndInstance(format, &bytes);
  }
  for (int i = 0; i < 3; ++i) {
    for (int axis = 0; axis < 3; ++axis) PutValue("float", kSamplePositions[i][axis], format, &bytes);
    EndInstance(format, &bytes);
  }
  return bytes;
}

TEST(PlyParse, FacesBeforeVertices) {
  for (const Format format : {Format::kAscii, Format::kLittleEndian, Format::kBigEndian}) {
    SCOPED_TRACE(FormatLine(format));
    ExpectSample(ParsePly(FacesFirstFile(format), "faces_first.ply"), false);
  }
}

TEST(PlyParse, BigEndianBinary) {
  std::string bytes =
      Header(Format::kBigEndian, 3, kXyz + "property uchar red\nproperty uchar green\nproperty uchar blue\n");
  for (int i = 0; i < 3; ++i) {
    for (int axis = 0; axis < 3; ++axis) Put(kSamplePositions[i][axis], true, &bytes);
    for (int channel = 0; channel < 3; ++channel) Put(kSampleColors[i][channel], true, &bytes);
  }
  ExpectSample(ParsePly(bytes, "big.ply"), true);
}

TEST(PlyParse, DoubleCoordinates) {
  const double values[2][3] = {{1234567.891, -0.1, 3.0}, {-1e30, 1e-30, 2.5e-5}};
  for (const Format format : {Format::kAscii, Format::kLittleEndian, Format::kBigEndian}) {
    SCOPED_TRACE(FormatLine(format));
    std::string bytes =
        Header(format, 2, "property double x\nproperty float64 y\nproperty double z\nproperty float alpha\n");
    for (const auto& point : values) {
      for (const double value : point) PutValue("double", value, format, &bytes);
      PutValue("float", 1.0, format, &bytes);
      EndInstance(format, &bytes);
    }
    const PointCloud cloud = ParsePly(bytes, "double.ply");
    ASSERT_EQ(cloud.size(), 2u);
    EXPECT_FALSE(cloud.HasColors());
    for (int i = 0; i < 2; ++i) {
      for (int axis = 0; axis < 3; ++axis) {
        EXPECT_EQ(cloud.positions[i][axis], static_cast<float>(values[i][axis])) << i << " " << axis;
      }
    }
  }
}

TEST(PlyParse, SkipsEveryScalarAndListType) {
  const std::vector<std::string> types = {"char", "int8",  "uchar", "uint8",  "short", "int16",   "ushort", "uint16",
                                          "int",  "int32", "uint",  "uint32", "float", "float32", "double", "float64"};
  const std::vector<std::string> count_types = {"char", "uchar", "short", "ushort", "int", "uint", "uint8"};
  for (const Format format : {Format::kAscii, Format::kLittleEndian, Format::kBigEndian}) {
    SCOPED_TRACE(FormatLine(format));
    std::string header = "ply\n" + FormatLine(format) + "element extra 2\n";
    for (const std::string& type : types) header += "property " + type + " s_" + type + "\n";
    for (const std::string& count : count_types) {
      for (const std::string& item : types)
        header += "property list " + count + " " + item + " l_" + count + item + "\n";
    }
    header += "element vertex 3\n" + kXyz +
              "property uchar diffuse_red\nproperty uchar diffuse_green\nproperty uchar diffuse_blue\n"
              "element trailer 1\nproperty double t\nend_header\n";
    std::string bytes = header;
    for (int instance = 0; instance < 2; ++instance) {
      for (const std::string& type : types) PutValue(type, 100 + instance, format, &bytes);
      for (const std::string& count : count_types) {
        for (const std::string& item : types) {
          const int length = (instance + static_cast<int>(item.size())) % 4;
          PutValue(count, length, format, &bytes);
          for (int k = 0; k < length; ++k) PutValue(item, 42, format, &bytes);
        }
      }
      EndInstance(format, &bytes);
    }
    for (int i = 0; i < 3; ++i) {
      for (int axis = 0; axis < 3; ++axis) PutValue("float", kSamplePositions[i][axis], format, &bytes);
      for (int channel = 0; channel < 3; ++channel) PutValue("uchar", kSampleColors[i][channel], format, &bytes);
      EndInstance(format, &bytes);
    }
    PutValue("double", 9.0, format, &bytes);
    EndInstance(format, &bytes);
    ExpectSample(ParsePly(bytes, "types.ply"), true);
    // The trailer is the last element: without its 8 bytes the file is too short.
    if (format != Format::kAscii) {
      EXPECT_THAT(ParseError(bytes.substr(0, bytes.size() - 1)), HasSubstr("ends inside element 'trailer'"));
    }
  }
}

TEST(PlyParse, CrlfLineEndings) {
  for (const Format format : {Format::kAscii, Format::kLittleEndian, Format::kBigEndian}) {
    SCOPED_TRACE(FormatLine(format));
    const std::string unix_file = SampleFile(format);
    const size_t data_offset = unix_file.find("end_header\n") + 11;
    std::string bytes;
    for (size_t i = 0; i < unix_file.size(); ++i) {
      if (unix_file[i] == '\n' && (i < data_offset || format == Format::kAscii)) bytes += '\r';
      bytes += unix_file[i];
    }
    ExpectSample(ParsePly(bytes, "crlf.ply"), true);
  }
}

TEST(PlyParse, AsciiToleratesBlankLinesTabsAndPlusSigns) {
  const std::string bytes = Header(Format::kAscii, 2, kXyz) + "\n+1.5\t-2.25  +3\n\n  \n0.125 4 -8.5\n\n";
  const PointCloud cloud = ParsePly(bytes, "loose.ply");
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_EQ(cloud.positions[0], kSamplePositions[0]);
  EXPECT_EQ(cloud.positions[1], kSamplePositions[1]);
}

TEST(PlyReject, MissingMagic) {
  EXPECT_THAT(ParseError(""), HasSubstr("not a PLY file"));
  EXPECT_THAT(ParseError("plx\nformat ascii 1.0\nend_header\n"), HasSubstr("'ply'"));
  EXPECT_THAT(ParseError("solid ascii\n"), HasSubstr("not a PLY file"));
}

TEST(PlyReject, UnknownFormat) {
  const std::string message =
      ParseError("ply\nformat binary_middle_endian 1.0\nelement vertex 0\n" + kXyz + "end_header\n");
  EXPECT_THAT(message, HasSubstr("header line 2"));
  EXPECT_THAT(message, HasSubstr("unknown format 'binary_middle_endian'"));
  EXPECT_THAT(ParseError("ply\nelement vertex 0\n" + kXyz + "end_header\n"), HasSubstr("no format line"));
  EXPECT_THAT(ParseError("ply\nformat ascii 1.0\nformat ascii 1.0\nend_header\n"), HasSubstr("second format"));
}

TEST(PlyReject, BadVersion) {
  const std::string message = ParseError("ply\nformat ascii 2.0\nelement vertex 0\n" + kXyz + "end_header\n");
  EXPECT_THAT(message, HasSubstr("header line 2"));
  EXPECT_THAT(message, HasSubstr("version '2.0'"));
  EXPECT_THAT(ParseError("ply\nformat ascii\nend_header\n"), HasSubstr("header line 2"));
}

TEST(PlyReject, MissingEndHeader) {
  EXPECT_THAT(ParseError("ply\nformat ascii 1.0\nelement vertex 1\n" + kXyz), HasSubstr("no end_header"));
  EXPECT_THAT(ParseError("ply\nformat ascii 1.0\nelement vertex 1\n" + kXyz + "end_header extra\n"),
              HasSubstr("header line 7"));
}

TEST(PlyReject, PropertyBeforeAnyElement) {
  const std::string message = ParseError("ply\nformat ascii 1.0\ncomment c\nproperty float x\nend_header\n");
  EXPECT_THAT(message, HasSubstr("header line 4"));
  EXPECT_THAT(message, HasSubstr("property before any element"));
}

TEST(PlyReject, UnknownType) {
  const std::string message = ParseError(Header(Format::kAscii, 1, kXyz + "property float16 nx\n"));
  EXPECT_THAT(message, HasSubstr("header line 7"));
  EXPECT_THAT(message, HasSubstr("unknown property type 'float16'"));
  EXPECT_THAT(ParseError(Header(Format::kAscii, 1, kXyz, "element face 1\nproperty list uchar int24 i\n")),
              HasSubstr("'int24'"));
  EXPECT_THAT(ParseError(Header(Format::kAscii, 1, kXyz + "property list float int vertex_indices\n")),
              HasSubstr("not an integer type"));
}

TEST(PlyReject, MalformedHeaderLines) {
  EXPECT_THAT(ParseError("ply\nformat ascii 1.0\nelement vertex\nend_header\n"), HasSubstr("header line 3"));
  EXPECT_THAT(ParseError("ply\nformat ascii 1.0\nelement vertex -1\nend_header\n"), HasSubstr("'-1'"));
  EXPECT_THAT(ParseError("ply\nformat ascii 1.0\nelement vertex 1x\nend_header\n"), HasSubstr("'1x'"));
  EXPECT_THAT(ParseError(Header(Format::kAscii, 1, "property float x y\n")), HasSubstr("header line 4"));
  EXPECT_THAT(ParseError(Header(Format::kAscii, 1, kXyz + "propertee float nx\n")),
              HasSubstr("unknown keyword 'propertee'"));
  EXPECT_THAT(ParseError(Header(Format::kAscii, 0, kXyz, "element vertex 0\n")),
              HasSubstr("duplicate element 'vertex'"));
}

TEST(PlyReject, DuplicateProperty) {
  const std::string message = ParseError(Header(Format::kAscii, 1, kXyz + "property float y\n"));
  EXPECT_THAT(message, HasSubstr("header line 7"));
  EXPECT_THAT(message, HasSubstr("duplicate property 'y'"));
  EXPECT_THAT(ParseError(Header(Format::kAscii, 1, kXyz + "property uchar red\nproperty uchar diffuse_red\n")),
              HasSubstr("'diffuse_red'"));
}

TEST(PlyReject, MissingCoordinate) {
  for (const char* axis : {"x", "y", "z"}) {
    std::string properties;
    for (const char* other : {"x", "y", "z"}) {
      if (std::strcmp(other, axis) != 0) properties += std::string("property float ") + other + "\n";
    }
    const std::string message = ParseError(Header(Format::kLittleEndian, 0, properties));
    EXPECT_THAT(message, HasSubstr(std::string("no property '") + axis + "'"));
    EXPECT_THAT(message, HasSubstr("header line 3"));
  }
  EXPECT_THAT(ParseError("ply\nformat ascii 1.0\nelement point 1\n" + kXyz + "end_header\n0 0 0\n"),
              HasSubstr("no 'vertex' element"));
}

TEST(PlyReject, WrongCoordinateOrColourType) {
  const std::string message =
      ParseError(Header(Format::kAscii, 1, "property int x\nproperty float y\nproperty float z\n"));
  EXPECT_THAT(message, HasSubstr("'x'"));
  EXPECT_THAT(message, HasSubstr("float or double"));
  EXPECT_THAT(
      ParseError(Header(Format::kAscii, 1, kXyz + "property float red\nproperty uchar green\nproperty uchar blue\n")),
      HasSubstr("colours must be uchar"));
  EXPECT_THAT(ParseError(Header(Format::kAscii, 1, kXyz + "property list uchar float nx\n")), HasSubstr("is a list"));
}

TEST(PlyReject, PartialRgb) {
  const std::string message =
      ParseError(Header(Format::kAscii, 1, kXyz + "property uchar red\nproperty uchar green\n"));
  EXPECT_THAT(message, HasSubstr("red, green"));
  EXPECT_THAT(message, HasSubstr("all present or all absent"));
  EXPECT_THAT(ParseError(Header(Format::kAscii, 1, kXyz + "property uchar diffuse_blue\n")), HasSubstr("diffuse_blue"));
}

TEST(PlyReject, UnsupportedVertexProperty) {
  const std::string message = ParseError(Header(Format::kLittleEndian, 1, kXyz + "property float scalar_Intensity\n"));
  EXPECT_THAT(message, HasSubstr("header line 7"));
  EXPECT_THAT(message, HasSubstr("'scalar_Intensity' is not supported"));
  EXPECT_THAT(message, HasSubstr("x, y, z"));
  EXPECT_THAT(message, HasSubstr("curvature"));
}

TEST(PlyReject, VertexCountOverLimit) {
  PlyReadLimits limits;
  limits.max_points = 2;
  const std::string message = ParseError(SampleFile(Format::kLittleEndian), limits);
  EXPECT_THAT(message, HasSubstr("vertex count 3 exceeds the limit of 2"));
  EXPECT_THAT(ParseError("ply\nformat ascii 1.0\nelement vertex 999999999999999999999\n" + kXyz + "end_header\n"),
              HasSubstr("not a non-negative integer"));
  EXPECT_THAT(ParseError(Header(Format::kBigEndian, 60'000'000, kXyz)), HasSubstr("exceeds the limit"));
}

TEST(PlyReject, BinaryShorterThanHeader) {
  for (const Format format : {Format::kLittleEndian, Format::kBigEndian}) {
    // 40M points fit the limit but not the file: rejected before anything is allocated.
    const std::string message = ParseError(Header(format, 40'000'000, kXyz) + std::string(120, '\0'));
    EXPECT_THAT(message, HasSubstr("shorter than its header declares"));
    EXPECT_THAT(message, HasSubstr("120 bytes"));
    const std::string faces =
        Header(format, 0, kXyz, "element face 1000000000\nproperty list uint int vertex_indices\n");
    EXPECT_THAT(ParseError(faces + std::string(64, '\0')), HasSubstr("'face'"));
    const std::string sample = SampleFile(format);
    EXPECT_THAT(ParseError(sample.substr(0, sample.size() - 2)), HasSubstr("ends inside element 'face' instance 1"));
  }
}

TEST(PlyReject, NegativeListCount) {
  for (const Format format : {Format::kAscii, Format::kLittleEndian}) {
    std::string bytes = Header(format, 0, kXyz, "element face 1\nproperty list char int vertex_indices\n");
    PutValue("char", -1, format, &bytes);
    EndInstance(format, &bytes);
    EXPECT_THAT(ParseError(bytes), HasSubstr("negative 'vertex_indices' count"));
  }
}

TEST(PlyReject, AsciiTooFewOrTooManyValues) {
  const std::string header = Header(Format::kAscii, 2, kXyz);  // 7 header lines
  std::string message = ParseError(header + "1 2 3\n4 5\n");
  EXPECT_THAT(message, HasSubstr("line 9: vertex 1 has too few values: 2, expected 3"));
  EXPECT_THAT(ParseError(header + "1 2 3\n4 5 6 7\n"), HasSubstr("too many values"));
  message = ParseError(header + "1 2 3\n");
  EXPECT_THAT(message, HasSubstr("shorter than its header declares"));
  EXPECT_THAT(message, HasSubstr("after 1 of 2 'vertex'"));
  std::string faces = MeshLabFile(Format::kAscii, 2);
  faces.replace(faces.rfind("4 0 1 2 0"), 9, "4 0 1 2");
  EXPECT_THAT(ParseError(faces), HasSubstr("element 'face' instance 1 has too few values"));
}

TEST(PlyReject, AsciiNonNumericValues) {
  const std::string header =
      Header(Format::kAscii, 2, kXyz + "property uchar red\nproperty uchar green\nproperty uchar blue\n");
  std::string message = ParseError(header + "1 2 3 4 5 6\n1 abc 3 4 5 6\n");
  EXPECT_THAT(message, HasSubstr("line 12: vertex 1"));
  EXPECT_THAT(message, HasSubstr("'abc' is not a valid float for property 'y'"));
  EXPECT_THAT(ParseError(header + "1 2 3 4 5 256\n1 2 3 4 5 6\n"), HasSubstr("'256' is not a valid uchar"));
  EXPECT_THAT(ParseError(header + "1 2 3 4 5 6.0\n1 2 3 4 5 6\n"), HasSubstr("'blue'"));
  EXPECT_THAT(ParseError(header + "1 2 3,5 4 5 6\n1 2 3 4 5 6\n"), HasSubstr("'3,5'"));
  std::string faces = MeshLabFile(Format::kAscii, 1);
  faces.replace(faces.rfind("3 0 1 2"), 7, "3 0 x 2");
  EXPECT_THAT(ParseError(faces), HasSubstr("'x' is not a valid int for property 'vertex_indices'"));
}

TEST(PlyReject, NonFiniteCoordinates) {
  const std::string header = Header(Format::kAscii, 3, kXyz);
  EXPECT_THAT(ParseError(header + "1 2 3\n4 5 6\n7 nan 9\n"), HasSubstr("vertex 2"));
  EXPECT_THAT(ParseError(header + "1 2 3\n-inf 5 6\n7 8 9\n"), HasSubstr("vertex 1"));
  EXPECT_THAT(ParseError(header + "1e39 2 3\n4 5 6\n7 8 9\n"), HasSubstr("vertex 0"));
  for (const Format format : {Format::kLittleEndian, Format::kBigEndian}) {
    for (const char* type : {"float", "double"}) {
      SCOPED_TRACE(FormatLine(format) + type);
      const std::string t = type;
      std::string bytes = Header(format, 3, "property " + t + " x\nproperty " + t + " y\nproperty " + t + " z\n");
      for (int i = 0; i < 9; ++i) {
        PutValue(type, i == 5 ? std::numeric_limits<double>::infinity() : i, format, &bytes);
      }
      EXPECT_THAT(ParseError(bytes), HasSubstr("vertex 1 has a coordinate that is not finite"));
    }
  }
  std::string bytes = Header(Format::kLittleEndian, 1, "property double x\nproperty double y\nproperty double z\n");
  for (const double value : {0.0, 1e300, 0.0}) Put(value, false, &bytes);
  EXPECT_THAT(ParseError(bytes), HasSubstr("does not fit a float"));
}

// Every proper prefix of a valid binary file must be rejected, whatever byte it ends on.
TEST(PlyFuzz, TruncatedBinaryAtEveryLength) {
  for (const Format format : {Format::kLittleEndian, Format::kBigEndian}) {
    for (const std::string& bytes :
         {SampleFile(format), MeshLabFile(format, 3), PclFile(format), FacesFirstFile(format)}) {
      ASSERT_NO_THROW(ParsePly(bytes, "full.ply"));
      for (size_t length = 0; length < bytes.size(); ++length) {
        EXPECT_THROW(ParsePly(bytes.substr(0, length), "truncated.ply"), InputError) << "length " << length;
      }
    }
  }
}

TEST(PlyFuzz, TruncatedAsciiNeverCrashes) {
  for (const std::string& bytes : {SampleFile(Format::kAscii), MeshLabFile(Format::kAscii, 3), PclFile(Format::kAscii),
                                   FacesFirstFile(Format::kAscii)}) {
    for (size_t length = 0; length < bytes.size(); ++length) {
      try {
        const PointCloud cloud = ParsePly(bytes.substr(0, length), "truncated.ply");
        EXPECT_LE(cloud.size(), 3u);
      } catch (const InputError&) {
      }
    }
  }
}

TEST(PlyFuzz, RandomHeaderCorruptionsNeverCrash) {
  const std::string kBytes = "\n\r \t0123456789-+.xyzeplist";
  std::mt19937 rng(12345);
  const std::vector<std::string> files = {SampleFile(Format::kAscii), SampleFile(Format::kLittleEndian),
                                          MeshLabFile(Format::kBigEndian, 3), PclFile(Format::kLittleEndian)};
  int accepted = 0;
  for (const std::string& file : files) {
    const size_t header_size = file.find("end_header\n") + 11;
    for (int trial = 0; trial < 3000; ++trial) {
      std::string bytes = file;
      const int num_edits = 1 + static_cast<int>(rng() % 4);
      for (int edit = 0; edit < num_edits; ++edit) {
        const size_t pos = rng() % std::min(bytes.size(), header_size + 4);
        const char c = rng() % 2 ? kBytes[rng() % kBytes.size()] : static_cast<char>(rng());
        switch (rng() % 3) {
          case 0:
            bytes[pos] = c;
            break;
          case 1:
            bytes.erase(pos, 1);
            break;
          default:
            bytes.insert(pos, 1, c);
        }
      }
      try {
        const PointCloud cloud = ParsePly(bytes, "corrupt.ply");
        EXPECT_TRUE(cloud.colors.empty() || cloud.colors.size() == cloud.size());
        EXPECT_EQ(cloud.FirstNonFinite(), -1);
        ++accepted;
      } catch (const InputError& error) {
        EXPECT_THAT(error.what(), StartsWith("corrupt.ply: "));
      }
    }
  }
  // Some edits (inside comments, in whitespace) keep the file valid.
  EXPECT_GT(accepted, 0);
}

}  // namespace
}  // namespace smnet
