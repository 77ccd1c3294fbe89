#include "common/ply_io.h"


#include <algorithm>
#include <cfloat>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string_view>
#include <system_error>
#include <vector>

#include "common/error.h"
#include "common/file_io.h"

namespace smnet {
namespace {

enum class PlyFormat { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

struct PlyTypeName {
  std::string_view name;
  PlyType type;
};

// Both spellings the PLY 1.0 specification allows for each type.
constexpr PlyTypeName kPlyTypeNames[] = {
    {"char", PlyType::kInt8},       {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
    {"uint8", PlyType::kUint8},     {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
    {"ushort", PlyType::kUint16},   {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
    {"int32", PlyType::kInt32},     {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
    {"float", PlyType::kFloat32},   {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
    {"float64", PlyType::kFloat64},
};

constexpr std::string_view kAcceptedVertexProperties =
    "x, y, z (float or double), red, green, blue or diffuse_red, diffuse_green, diffuse_blue (uchar), "
    "alpha, nx, ny, nz, curvature";

constexpr bool kHostBigEndian = __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__;

struct PlyProperty {
  std::string name;
  // The item type for a list property.
  PlyType type = PlyType::kFloat32;
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
  int header_line = 0;
};

struct PlyElement {
  std::string name;
  int64_t count = 0;
  std::vector<PlyProperty> properties;
  int header_line = 0;
};

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<PlyElement> elements;
  // Offset of the first byte after the end_header line.
  size_t data_offset = 0;
  // Number of the end_header line; ascii data lines follow it.
  int end_line = 0;
};

// Property indices, within the vertex element, of the values the reader keeps; -1 when absent.
struct VertexLayout {
  int xyz[3] = {-1, -1, -1};
  int rgb[3] = {-1, -1, -1};

  bool HasColors() const { return rgb[0] >= 0; }
};

int TypeSize(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

std::string_view TypeName(PlyType type) {
  for (const PlyTypeName& entry : kPlyTypeNames) {
    if (entry.type == type) return entry.name;
  }
  return "?";
}

bool IsFloatType(PlyType type) { return type == PlyType::kFloat32 || type == PlyType::kFloat64; }

[[noreturn]] void Fail(const std::string& name, const std::string& message) { throw InputError(name + ": " + message); }

std::string AtHeaderLine(int line) { return "header line " + std::to_string(line) + ": "; }

std::string AtLine(int line) { return "line " + std::to_string(line) + ": "; }

// A token from the file in quotes for a message, unprintable bytes replaced and long tokens cut.
std::string Quote(std::string_view token) {
  constexpr size_t kMaxChars = 40;
  std::string quoted = "'";
  for (size_t i = 0; i < std::min(token.size(), kMaxChars); ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    quoted += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (token.size() > kMaxChars) quoted += "...";
  return quoted + "'";
}

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Splits `line` at whitespace; a '\r' of a CRLF line ending counts as whitespace.
void SplitTokens(std::string_view line, std::vector<std::string_view>* tokens) {
  tokens->clear();
  size_t begin = 0;
  while (true) {
    while (begin < line.size() && IsSpace(line[begin])) ++begin;
    if (begin == line.size()) return;
    size_t end = begin;
    while (end < line.size() && !IsSpace(line[end])) ++end;
    tokens->push_back(line.substr(begin, end - begin));
    begin = end;
  }
}

// Steps through the '\n'-terminated lines of a buffer, counting them from 1.
class LineReader {
 public:
  LineReader(std::string_view bytes, size_t pos, int lines_before)
      : bytes_(bytes), pos_(pos), line_number_(lines_before) {}

  bool Next(std::string_view* line) {
    if (pos_ >= bytes_.size()) return false;
    size_t end = bytes_.find('\n', pos_);
    if (end == std::string_view::npos) end = bytes_.size();
    *line = bytes_.substr(pos_, end - pos_);
    pos_ = std::min(end + 1, bytes_.size());
    ++line_number_;
    return true;
  }

  // Number of the line Next() returned last.
  int line_number() const { return line_number_; }
  // Offset of the first byte after that line.
  size_t pos() const { return pos_; }

 private:
  std::string_view bytes_;
  size_t pos_;
  int line_number_;
};

bool ParseInt64(std::string_view token, int64_t* value) {
  const auto result = std::from_chars(token.data(), token.data() + token.size(), *value);
  return result.ec == std::errc() && result.ptr == token.data() + token.size();
}

// Parses an ascii value of `type`; integers must be in the type's range.
bool ParseAsciiValue(std::string_view token, PlyType type, double* value) {
  // from_chars rejects the leading '+' some writers emit.
  if (token.size() > 1 && token[0] == '+' && token[1] != '-' && token[1] != '+') token.remove_prefix(1);
  const char* const begin = token.data();
  const char* const end = token.data() + token.size();
  if (type == PlyType::kFloat32) {
    float f = 0.0f;
    const auto result = std::from_chars(begin, end, f);
    if (result.ptr != end) return false;
    if (result.ec == std::errc()) {
      *value = f;
      return true;
    }
    // Out of the float range: parse as double, which rounds to zero below the range and which
    // ToCoordinate rejects above it.
    if (result.ec != std::errc::result_out_of_range) return false;
  }
  if (IsFloatType(type)) {
    const auto result = std::from_chars(begin, end, *value);
    return result.ec == std::errc() && result.ptr == end;
  }
  int64_t integer = 0;
  if (!ParseInt64(token, &integer)) return false;
  const int bits = 8 * TypeSize(type);
  const bool is_signed = type == PlyType::kInt8 || type == PlyType::kInt16 || type == PlyType::kInt32;
  const int64_t min = is_signed ? -(int64_t{1} << (bits - 1)) : 0;
  const int64_t max = is_signed ? (int64_t{1} << (bits - 1)) - 1 : (int64_t{1} << bits) - 1;
  if (integer < min || integer > max) return false;
  *value = static_cast<double>(integer);
  return true;
}

PlyType ParseType(std::string_view token, const std::string& name, int line) {
  for (const PlyTypeName& entry : kPlyTypeNames) {
    if (entry.name == token) return entry.type;
  }
  Fail(name, AtHeaderLine(line) + "unknown property type " + Quote(token) +
                 " (expected char, uchar, short, ushort, int, uint, float, double or int8 ... float64)");
}

PlyHeader ParseHeader(std::string_view bytes, const std::string& name) {
  LineReader lines(bytes, 0, 0);
  std::string_view line;
  std::vector<std::string_view> tokens;
  if (lines.Next(&line)) SplitTokens(line, &tokens);
  if (tokens.size() != 1 || tokens[0] != "ply") Fail(name, "not a PLY file: the first line is not 'ply'");

  PlyHeader header;
  bool have_format = false;
  while (true) {
    if (!lines.Next(&line)) Fail(name, "the header has no end_header line");
    SplitTokens(line, &tokens);
    const int n = lines.line_number();
    if (tokens.empty()) continue;
    const std::string_view keyword = tokens[0];
    if (keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") {
      if (tokens.size() != 1) Fail(name, AtHeaderLine(n) + "unexpected text after end_header");
      break;
    }
    if (keyword == "format") {
      if (have_format) Fail(name, AtHeaderLine(n) + "a second format line");
      if (tokens.size() != 3) {
        Fail(name, AtHeaderLine(n) + "expected 'format <ascii|binary_little_endian|binary_big_endian> 1.0'");
      }
      if (tokens[1] == "ascii") {
        header.format = PlyFormat::kAscii;
      } else if (tokens[1] == "binary_little_endian") {
        header.format = PlyFormat::kBinaryLittleEndian;
      } else if (tokens[1] == "binary_big_endian") {
        header.format = PlyFormat::kBinaryBigEndian;
      } else {
        Fail(name, AtHeaderLine(n) + "unknown format " + Quote(tokens[1]) +
                       " (expected ascii, binary_little_endian or binary_big_endian)");
      }
      if (tokens[2] != "1.0" && tokens[2] != "1") {
        Fail(name, AtHeaderLine(n) + "unsupported PLY version " + Quote(tokens[2]) + " (expected 1.0)");
      }
      have_format = true;
      continue;
    }
    if (keyword == "element") {
      if (tokens.size() != 3) Fail(name, AtHeaderLine(n) + "expected 'element <name> <count>'");
      PlyElement element;
      element.name = std::string(tokens[1]);
      element.header_line = n;
      if (!ParseInt64(tokens[2], &element.count) || element.count < 0) {
        Fail(name, AtHeaderLine(n) + "element count " + Quote(tokens[2]) + " is not a non-negative integer");
      }
      for (const PlyElement& other : header.elements) {
        if (other.name == element.name) {
          Fail(name, AtHeaderLine(n) + "duplicate element " + Quote(element.name) + " (first on header line " +
                         std::to_string(other.header_line) + ")");
        }
      }
      header.elements.push_back(std::move(element));
      continue;
    }
    if (keyword == "property") {
      if (header.elements.empty()) Fail(name, AtHeaderLine(n) + "property before any element");
      PlyProperty property;
      property.header_line = n;
      if (tokens.size() >= 2 && tokens[1] == "list") {
        if (tokens.size() != 5)
          Fail(name, AtHeaderLine(n) + "expected 'property list <count type> <item type> <name>'");
        property.is_list = true;
        property.count_type = ParseType(tokens[2], name, n);
        if (IsFloatType(property.count_type)) {
          Fail(name, AtHeaderLine(n) + "list count type " + Quote(tokens[2]) + " is not an integer type");
        }
        property.type = ParseType(tokens[3], name, n);
        property.name = std::string(tokens[4]);
      } else {
        if (tokens.size() != 3) Fail(name, AtHeaderLine(n) + "expected 'property <type> <name>'");
        property.type = ParseType(tokens[1], name, n);
        property.name = std::string(tokens[2]);
      }
      PlyElement& element = header.elements.back();
      for (const PlyProperty& other : element.properties) {
        if (other.name == property.name) {
          Fail(name, AtHeaderLine(n) + "duplicate property " + Quote(property.name) + " in element " +
                         Quote(element.name) + " (first on header line " + std::to_string(other.header_line) + ")");
        }
      }
      element.properties.push_back(std::move(property));
      continue;
    }
    Fail(name, AtHeaderLine(n) + "unknown keyword " + Quote(keyword));
  }
  if (!have_format) Fail(name, "the header has no format line");
  header.data_offset = lines.pos();
  header.end_line = lines.line_number();
  return header;
}

VertexLayout ResolveVertexLayout(const PlyElement& vertex, const std::string& name) {
  static constexpr std::string_view kXyz[3] = {"x", "y", "z"};
  static constexpr std::string_view kRgb[3] = {"red", "green", "blue"};
  static constexpr std::string_view kDiffuse[3] = {"diffuse_red", "diffuse_green", "diffuse_blue"};
  static constexpr std::string_view kIgnored[] = {"alpha", "nx", "ny", "nz", "curvature"};
  VertexLayout layout;
  for (int i = 0; i < static_cast<int>(vertex.properties.size()); ++i) {
    const PlyProperty& property = vertex.properties[i];
    const std::string where = AtHeaderLine(property.header_line) + "vertex property " + Quote(property.name);
    int* slot = nullptr;
    bool is_color = false;
    for (int axis = 0; axis < 3; ++axis) {
      if (property.name == kXyz[axis]) slot = &layout.xyz[axis];
      if (property.name == kRgb[axis] || property.name == kDiffuse[axis]) {
        slot = &layout.rgb[axis];
        is_color = true;
      }
    }
    const bool ignored = std::find(std::begin(kIgnored), std::end(kIgnored), property.name) != std::end(kIgnored);
    if (slot == nullptr && !ignored) {
      Fail(name, where + " is not supported; accepted vertex properties: " + std::string(kAcceptedVertexProperties));
    }
    if (property.is_list) Fail(name, where + " is a list; vertex properties must be scalars");
    if (slot == nullptr) continue;
    if (*slot >= 0) Fail(name, where + " repeats the channel of " + Quote(vertex.properties[*slot].name));
    if (is_color && property.type != PlyType::kUint8) {
      Fail(name, where + " has type " + std::string(TypeName(property.type)) + "; colours must be uchar");
    }
    if (!is_color && !IsFloatType(property.type)) {
      Fail(name, where + " has type " + std::string(TypeName(property.type)) + "; coordinates must be float or double");
    }
    *slot = i;
  }
  for (int axis = 0; axis < 3; ++axis) {
    if (layout.xyz[axis] < 0) {
      Fail(name, AtHeaderLine(vertex.header_line) + "element 'vertex' has no property " + Quote(kXyz[axis]));
    }
  }
  const int num_channels = (layout.rgb[0] >= 0) + (layout.rgb[1] >= 0) + (layout.rgb[2] >= 0);
  if (num_channels != 0 && num_channels != 3) {
    std::string found;
    for (int channel = 0; channel < 3; ++channel) {
      if (layout.rgb[channel] >= 0) found += (found.empty() ? "" : ", ") + vertex.properties[layout.rgb[channel]].name;
    }
    Fail(name, AtHeaderLine(vertex.header_line) + "element 'vertex' has only some colour channels (" + found +
                   "); red, green and blue must be all present or all absent");
  }
  return layout;
}

[[noreturn]] void FailNonFinite(const std::string& name, int64_t vertex) {
  Fail(name, "vertex " + std::to_string(vertex) + " has a coordinate that is not finite or does not fit a float");
}

// Converts a coordinate to float; false when it is not finite or beyond the float range.
bool ToCoordinate(double value, float* coordinate) {
  if (!(std::abs(value) <= static_cast<double>(FLT_MAX))) return false;
  *coordinate = static_cast<float>(value);
  return true;
}

uint64_t LoadBits(const char* bytes, int size, bool big_endian) {
  uint64_t bits = 0;
  for (int i = 0; i < size; ++i) {
    bits = (bits << 8) | static_cast<unsigned char>(bytes[big_endian ? i : size - 1 - i]);
  }
  return bits;
}

double LoadBinaryValue(const char* bytes, PlyType type, bool big_endian) {
  const uint64_t bits = LoadBits(bytes, TypeSize(type), big_endian);
  switch (type) {
    case PlyType::kInt8:
      return static_cast<int8_t>(bits);
    case PlyType::kUint8:
      return static_cast<uint8_t>(bits);
    case PlyType::kInt16:
      return static_cast<int16_t>(bits);
    case PlyType::kUint16:
      return static_cast<uint16_t>(bits);
    case PlyType::kInt32:
      return static_cast<int32_t>(bits);
    case PlyType::kUint32:
      return static_cast<uint32_t>(bits);
    case PlyType::kFloat32: {
      const uint32_t bits32 = static_cast<uint32_t>(bits);
      float value;
      std::memcpy(&value, &bits32, sizeof(value));
      return value;
    }
    case PlyType::kFloat64: {
      double value;
      std::memcpy(&value, &bits, sizeof(value));
      return value;
    }
  }
  return 0.0;
}

// Smallest number of bytes one instance of `element` takes in a binary file (lists empty).
uint64_t MinBinaryInstanceSize(const PlyElement& element) {
  uint64_t size = 0;
  for (const PlyProperty& property : element.properties) {
    size += TypeSize(property.is_list ? property.count_type : property.type);
  }
  return size;
}

// Reads `vertex.count` vertices (fixed size, no lists) from `data`, which holds them all.
void ReadBinaryVertices(const char* data, const PlyElement& vertex, const VertexLayout& layout, bool big_endian,
                        const std::string& name, PointCloud* cloud) {
  std::vector<size_t> offsets;
  size_t stride = 0;
  for (const PlyProperty& property : vertex.properties) {
    offsets.push_back(stride);
    stride += TypeSize(property.type);
  }
  const size_t n = static_cast<size_t>(vertex.count);
  const bool with_colors = layout.HasColors();
  cloud->positions.resize(n);
  if (with_colors) cloud->colors.resize(n);
  const PlyType x_type = vertex.properties[layout.xyz[0]].type;
  const size_t x_offset = offsets[layout.xyz[0]];
  const size_t red_offset = with_colors ? offsets[layout.rgb[0]] : 0;
  const bool packed_xyz = x_type == PlyType::kFloat32 && vertex.properties[layout.xyz[1]].type == x_type &&
                          vertex.properties[layout.xyz[2]].type == x_type && offsets[layout.xyz[1]] == x_offset + 4 &&
                          offsets[layout.xyz[2]] == x_offset + 8;
  const bool packed_rgb =
      !with_colors || (offsets[layout.rgb[1]] == red_offset + 1 && offsets[layout.rgb[2]] == red_offset + 2);
  if (packed_xyz && packed_rgb && big_endian == kHostBigEndian) {
    // The common layout (CloudCompare, MeshLab, PCL): native-endian float xyz, then uchar rgb.
    for (size_t i = 0; i < n; ++i) {
      const char* const point = data + i * stride;
      std::memcpy(cloud->positions[i].data(), point + x_offset, 3 * sizeof(float));
      if (with_colors) std::memcpy(cloud->colors[i].data(), point + red_offset, 3);
    }
    if (const int64_t bad = cloud->FirstNonFinite(); bad >= 0) FailNonFinite(name, bad);
    return;
  }
  for (size_t i = 0; i < n; ++i) {
    const char* const point = data + i * stride;
    for (int axis = 0; axis < 3; ++axis) {
      const PlyProperty& property = vertex.properties[layout.xyz[axis]];
      const double value = LoadBinaryValue(point + offsets[layout.xyz[axis]], property.type, big_endian);
      if (!ToCoordinate(value, &cloud->positions[i][axis])) FailNonFinite(name, static_cast<int64_t>(i));
    }
    for (int channel = 0; channel < 3 && with_colors; ++channel) {
      cloud->colors[i][channel] = static_cast<uint8_t>(point[offsets[layout.rgb[channel]]]);
    }
  }
}

// Steps over the instances of a non-vertex `element` that contains list properties.
const char* SkipBinaryListElement(const char* data, const char* end, const PlyElement& element, bool big_endian,
                                  const std::string& name) {
  for (int64_t i = 0; i < element.count; ++i) {
    const auto truncated = [&]() {
      Fail(name, "the file is shorter than its header declares: it ends inside element " + Quote(element.name) +
                     " instance " + std::to_string(i));
    };
    for (const PlyProperty& property : element.properties) {
      if (!property.is_list) {
        if (end - data < TypeSize(property.type)) truncated();
        data += TypeSize(property.type);
        continue;
      }
      if (end - data < TypeSize(property.count_type)) truncated();
      const double count = LoadBinaryValue(data, property.count_type, big_endian);
      data += TypeSize(property.count_type);
      if (count < 0) {
        Fail(name, "element " + Quote(element.name) + " instance " + std::to_string(i) + " has a negative " +
                       Quote(property.name) + " count");
      }
      const uint64_t item_size = TypeSize(property.type);
      if (static_cast<uint64_t>(end - data) / item_size < static_cast<uint64_t>(count)) truncated();
      data += static_cast<uint64_t>(count) * item_size;
    }
  }
  return data;
}

PointCloud ParseBinary(std::string_view bytes, const PlyHeader& header, size_t vertex_index, const VertexLayout& layout,
                       const std::string& name) {
  // Every element takes at least its minimum size; checking that first bounds every count by the
  // file size before anything is allocated.
  const uint64_t available = bytes.size() - header.data_offset;
  uint64_t needed = 0;
  for (const PlyElement& element : header.elements) {
    const uint64_t min_size = MinBinaryInstanceSize(element);
    if (min_size == 0) continue;
    if (static_cast<uint64_t>(element.count) > (available - needed) / min_size) {
      Fail(name, "the file is shorter than its header declares: " + std::to_string(available) +
                     " bytes of data cannot hold " + (needed > 0 ? "the elements before plus " : "") +
                     std::to_string(element.count) + " " + Quote(element.name) + " of at least " +
                     std::to_string(min_size) + " bytes each");
    }
    needed += static_cast<uint64_t>(element.count) * min_size;
  }

  const bool big_endian = header.format == PlyFormat::kBinaryBigEndian;
  const char* data = bytes.data() + header.data_offset;
  const char* const end = bytes.data() + bytes.size();
  PointCloud cloud;
  for (size_t e = 0; e < header.elements.size(); ++e) {
    const PlyElement& element = header.elements[e];
    const bool has_lists = std::any_of(element.properties.begin(), element.properties.end(),
                                       [](const PlyProperty& property) { return property.is_list; });
    // The vertex element never has lists (ResolveVertexLayout rejects them).
    if (has_lists) {
      data = SkipBinaryListElement(data, end, element, big_endian, name);
      continue;
    }
    // Lists before this element may have taken more than their minimum size.
    const uint64_t size = static_cast<uint64_t>(element.count) * MinBinaryInstanceSize(element);
    if (static_cast<uint64_t>(end - data) < size) {
      Fail(name, "the file is shorter than its header declares: it ends inside element " + Quote(element.name));
    }
    if (e == vertex_index) ReadBinaryVertices(data, element, layout, big_endian, name, &cloud);
    data += size;
  }
  return cloud;
}

// Checks the values of one ascii instance of a non-vertex element.
void CheckAsciiInstance(const std::vector<std::string_view>& tokens, const PlyElement& element, int64_t index, int line,
                        const std::string& name) {
  const auto fail = [&](const std::string& what) {
    Fail(name, AtLine(line) + "element " + Quote(element.name) + " instance " + std::to_string(index) + what);
  };
  size_t next = 0;
  const auto take = [&](PlyType type, const PlyProperty& property) {
    if (next == tokens.size()) fail(" has too few values");
    double value = 0.0;
    if (!ParseAsciiValue(tokens[next], type, &value)) {
      fail(": " + Quote(tokens[next]) + " is not a valid " + std::string(TypeName(type)) + " for property " +
           Quote(property.name));
    }
    ++next;
    return value;
  };
  for (const PlyProperty& property : element.properties) {
    if (!property.is_list) {
      take(property.type, property);
      continue;
    }
    const int64_t count = static_cast<int64_t>(take(property.count_type, property));
    if (count < 0) fail(" has a negative " + Quote(property.name) + " count");
    for (int64_t k = 0; k < count; ++k) take(property.type, property);
  }
  if (next != tokens.size()) {
    fail(" has too many values: " + std::to_string(tokens.size()) + ", expected " + std::to_string(next));
  }
}

void ParseAsciiVertex(const std::vector<std::string_view>& tokens, const PlyElement& vertex, const VertexLayout& layout,
                      int64_t index, int line, const std::string& name, PointCloud* cloud) {
  const size_t num_properties = vertex.properties.size();
  if (tokens.size() != num_properties) {
    Fail(name, AtLine(line) + "vertex " + std::to_string(index) + " has too " +
                   (tokens.size() < num_properties ? "few" : "many") + " values: " + std::to_string(tokens.size()) +
                   ", expected " + std::to_string(num_properties));
  }
  double values[3] = {0.0, 0.0, 0.0};
  Rgb color = Rgb::Zero();
  for (size_t i = 0; i < num_properties; ++i) {
    const PlyProperty& property = vertex.properties[i];
    double value = 0.0;
    if (!ParseAsciiValue(tokens[i], property.type, &value)) {
      Fail(name, AtLine(line) + "vertex " + std::to_string(index) + ": " + Quote(tokens[i]) + " is not a valid " +
                     std::string(TypeName(property.type)) + " for property " + Quote(property.name));
    }
    for (int k = 0; k < 3; ++k) {
      if (layout.xyz[k] == static_cast<int>(i)) values[k] = value;
      if (layout.rgb[k] == static_cast<int>(i)) color[k] = static_cast<uint8_t>(value);
    }
  }
  Eigen::Vector3f position;
  for (int axis = 0; axis < 3; ++axis) {
    if (!ToCoordinate(values[axis], &position[axis])) FailNonFinite(name, index);
  }
  cloud->positions.push_back(position);
  if (layout.HasColors()) cloud->colors.push_back(color);
}

PointCloud ParseAscii(std::string_view bytes, const PlyHeader& header, size_t vertex_index, const VertexLayout& layout,
                      const std::string& name) {
  PointCloud cloud;
  const PlyElement& vertex = header.elements[vertex_index];
  // A vertex line takes at least two bytes a value, so the file size bounds the reservation.
  const size_t max_vertices = (bytes.size() - header.data_offset) / (2 * vertex.properties.size());
  cloud.Reserve(std::min(static_cast<size_t>(vertex.count), max_vertices), layout.HasColors());
  LineReader lines(bytes, header.data_offset, header.end_line);
  std::string_view line;
  std::vector<std::string_view> tokens;
  for (size_t e = 0; e < header.elements.size(); ++e) {
    const PlyElement& element = header.elements[e];
    if (element.properties.empty()) continue;
    for (int64_t i = 0; i < element.count; ++i) {
      do {
        if (!lines.Next(&line)) {
          Fail(name, "the file is shorter than its header declares: it ends after " + std::to_string(i) + " of " +
                         std::to_string(element.count) + " " + Quote(element.name) + " lines");
        }
        SplitTokens(line, &tokens);
      } while (tokens.empty());
      if (e == vertex_index) {
        ParseAsciiVertex(tokens, element, layout, i, lines.line_number(), name, &cloud);
      } else {
        CheckAsciiInstance(tokens, element, i, lines.line_number(), name);
      }
    }
  }
  return cloud;
}

void StoreFloat32Le(float value, char* out) {
  uint32_t bits;
  std::memcpy(&bits, &value, sizeof(bits));
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((bits >> (8 * i)) & 0xff);
}

void WriteBinaryData(const PointCloud& cloud, AtomicFileWriter* writer) {
  constexpr size_t kChunkPoints = 1 << 16;
  const bool with_colors = cloud.HasColors();
  const size_t stride = 3 * sizeof(float) + (with_colors ? 3 : 0);
  std::vector<char> chunk(std::min(kChunkPoints, cloud.size()) * stride);
  for (size_t begin = 0; begin < cloud.size(); begin += kChunkPoints) {
    const size_t end = std::min(begin + kChunkPoints, cloud.size());
    char* out = chunk.data();
    for (size_t i = begin; i < end; ++i) {
      for (int axis = 0; axis < 3; ++axis, out += sizeof(float)) StoreFloat32Le(cloud.positions[i][axis], out);
      if (with_colors) {
        std::memcpy(out, cloud.colors[i].data(), 3);
        out += 3;
      }
    }
    writer->Write(chunk.data(), (end - begin) * stride);
  }
}

void WriteAsciiData(const PointCloud& cloud, AtomicFileWriter* writer) {
  constexpr size_t kChunkBytes = 1 << 20;
  std::string chunk;
  char number[64];
  for (size_t i = 0; i < cloud.size(); ++i) {
    for (int axis = 0; axis < 3; ++axis) {
      // The shortest representation that parses back to the same float.
      const auto result = std::to_chars(number, number + sizeof(number), cloud.positions[i][axis]);
      chunk.append(number, result.ptr);
      if (axis < 2) chunk += ' ';
    }
    if (cloud.HasColors()) {
      for (int channel = 0; channel < 3; ++channel) {
        chunk += ' ';
        chunk += std::to_string(cloud.colors[i][channel]);
      }
    }
    chunk += '\n';
    if (chunk.size() >= kChunkBytes) {
      writer->Write(chunk.data(), chunk.size());
      chunk.clear();
    }
  }
  writer->Write(chunk.data(), chunk.size());
}

}  // namespace

void WritePly(const std::string& path, const PointCloud& cloud, const PlyWriteOptions& options) {
  try {
    cloud.CheckConsistent();
  } catch (const InputError& error) {
    throw InputError(path + ": " + error.what());
  }
  if (const int64_t bad = cloud.FirstNonFinite(); bad >= 0) {
    throw InputError(path + ": point " + std::to_string(bad) + " has a non-finite position, which PLY readers reject");
  }
  std::string header = "ply\nformat ";
  header += options.binary ? "binary_little_endian" : "ascii";
  header += " 1.0\ncomment written by smnet\nelement vertex " + std::to_string(cloud.size()) +
            "\nproperty float x\nproperty float y\nproperty float z\n";
  if (cloud.HasColors()) header += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  header += "end_header\n";

  AtomicFileWriter writer(path);
  writer.Write(header.data(), header.size());
  if (options.binary) {
    WriteBinaryData(cloud, &writer);
  } else {
    WriteAsciiData(cloud, &writer);
  }
  writer.Commit();
}

PointCloud ReadPly(const std::string& path, const PlyReadLimits& limits) {
  return ParsePly(ReadFileToString(path), path, limits);
}

PointCloud ParsePly(const std::string& bytes, const std::string& name, const PlyReadLimits& limits) {
  const PlyHeader header = ParseHeader(bytes, name);
  const auto vertex = std::find_if(header.elements.begin(), header.elements.end(),
                                   [](const PlyElement& element) { return element.name == "vertex"; });
  if (vertex == header.elements.end()) Fail(name, "the header declares no 'vertex' element");
  if (vertex->count > limits.max_points) {
    Fail(name, AtHeaderLine(vertex->header_line) + "vertex count " + std::to_string(vertex->count) +
                   " exceeds the limit of " + std::to_string(limits.max_points) + " points");
  }
  const VertexLayout layout = ResolveVertexLayout(*vertex, name);
  const size_t vertex_index = static_cast<size_t>(vertex - header.elements.begin());
  if (header.format == PlyFormat::kAscii) return ParseAscii(bytes, header, vertex_index, layout, name);
  return ParseBinary(bytes, header, vertex_index, layout, name);
}

}  // namespace smnet
