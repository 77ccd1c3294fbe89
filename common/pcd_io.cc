#include "common/pcd_io.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <string_view>
#include <vector>

#include "common/error.h"
#include "common/file_io.h"

namespace smnet {
namespace {

enum class PcdData { kAscii, kBinary, kBinaryCompressed };

struct PcdField {
  std::string name;
  int size = 4;
  char type = 'F';
  int count = 1;
  // Byte offset of the field in a binary record.
  size_t offset = 0;
};

struct PcdHeader {
  std::vector<PcdField> fields;
  int64_t width = -1;
  int64_t height = -1;
  int64_t points = -1;
  PcdData data = PcdData::kAscii;
  // Index in `fields` of x, y, z and the packed colour (-1 when absent).
  int x = -1, y = -1, z = -1, rgb = -1;
  size_t record_size = 0;
  // Where the data starts in the file.
  size_t data_offset = 0;
};

std::vector<std::string_view> Tokens(std::string_view line) {
  std::vector<std::string_view> tokens;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

std::string Quote(std::string_view token) { return "'" + std::string(token) + "'"; }

int64_t ParseCount(std::string_view token, const std::string& where) {
  int64_t value = 0;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (error != std::errc() || end != token.data() + token.size() || value < 0) {
    throw InputError(where + ": " + Quote(token) + " is not a non-negative integer");
  }
  return value;
}

double ParseNumber(std::string_view token, const std::string& where) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (error != std::errc() || end != token.data() + token.size()) {
    throw InputError(where + ": " + Quote(token) + " is not a number");
  }
  return value;
}

// Reads the header up to and including the DATA line and checks every field against what ReadPcd can use.
PcdHeader ParseHeader(const std::string& bytes, const std::string& name, const PcdReadLimits& limits) {
  PcdHeader header;
  std::vector<std::string_view> sizes, types, counts;
  bool has_fields = false;
  size_t at = 0;
  int line_number = 0;
  while (true) {
    if (at >= bytes.size()) throw InputError(name + ": the header ends before its DATA line");
    const size_t end = std::min(bytes.find('\n', at), bytes.size());
    const std::string_view line(bytes.data() + at, end - at);
    at = end + 1;
    ++line_number;
    const std::string where = name + ": header line " + std::to_string(line_number);
    if (line.find('\0') != std::string_view::npos) throw InputError(where + " holds a NUL byte: not a PCD header");
    const std::vector<std::string_view> tokens = Tokens(line);
    if (tokens.empty() || tokens[0][0] == '#') continue;
    const std::string_view key = tokens[0];
    const std::vector<std::string_view> values(tokens.begin() + 1, tokens.end());
    if (key == "VERSION") {
      continue;
    } else if (key == "FIELDS" || key == "COLUMNS") {
      if (values.empty()) throw InputError(where + ": FIELDS names no field");
      for (std::string_view v : values) header.fields.push_back(PcdField{std::string(v)});
      has_fields = true;
    } else if (key == "SIZE") {
      sizes = values;
    } else if (key == "TYPE") {
      types = values;
    } else if (key == "COUNT") {
      counts = values;
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      if (values.size() != 1) throw InputError(where + ": " + std::string(key) + " takes one integer");
      (key == "WIDTH" ? header.width : key == "HEIGHT" ? header.height : header.points) = ParseCount(values[0], where);
    } else if (key == "VIEWPOINT") {
      if (values.size() != 7) throw InputError(where + ": VIEWPOINT takes 7 numbers (tx ty tz qw qx qy qz)");
      for (std::string_view v : values) {
        if (!std::isfinite(ParseNumber(v, where))) throw InputError(where + ": VIEWPOINT holds a non-finite number");
      }
    } else if (key == "DATA") {
      if (values.size() != 1) throw InputError(where + ": DATA takes one of ascii, binary, binary_compressed");
      if (values[0] == "ascii") {
        header.data = PcdData::kAscii;
      } else if (values[0] == "binary") {
        header.data = PcdData::kBinary;
      } else if (values[0] == "binary_compressed") {
        header.data = PcdData::kBinaryCompressed;
      } else {
        throw InputError(where + ": DATA " + Quote(values[0]) + " is none of ascii, binary, binary_compressed");
      }
      header.data_offset = std::min(at, bytes.size());
      break;
    } else {
      throw InputError(where + ": unknown header key " + Quote(key) + " (not a PCD file?)");
    }
  }

  if (!has_fields) throw InputError(name + ": the header has no FIELDS line");
  const size_t n = header.fields.size();
  if (sizes.size() != n) throw InputError(name + ": SIZE gives " + std::to_string(sizes.size()) + " sizes for " + std::to_string(n) + " fields");
  if (types.size() != n) throw InputError(name + ": TYPE gives " + std::to_string(types.size()) + " types for " + std::to_string(n) + " fields");
  if (!counts.empty() && counts.size() != n) {
    throw InputError(name + ": COUNT gives " + std::to_string(counts.size()) + " counts for " + std::to_string(n) + " fields");
  }
  for (size_t i = 0; i < n; ++i) {
    PcdField& field = header.fields[i];
    const std::string where = name + ": field " + Quote(field.name);
    const int64_t size = ParseCount(sizes[i], where + " SIZE");
    if (size != 1 && size != 2 && size != 4 && size != 8) throw InputError(where + " has SIZE " + std::to_string(size) + " (1, 2, 4 or 8)");
    field.size = static_cast<int>(size);
    if (types[i].size() != 1 || std::string_view("IUF").find(types[i][0]) == std::string_view::npos) {
      throw InputError(where + " has TYPE " + Quote(types[i]) + " (I, U or F)");
    }
    field.type = types[i][0];
    if (field.type == 'F' && field.size != 4 && field.size != 8) throw InputError(where + " is a float of SIZE " + std::to_string(size) + " (4 or 8)");
    const int64_t count = counts.empty() ? 1 : ParseCount(counts[i], where + " COUNT");
    if (count < 1 || count > 4096) throw InputError(where + " has COUNT " + std::to_string(count) + " (1 to 4096)");
    field.count = static_cast<int>(count);
    field.offset = header.record_size;
    header.record_size += static_cast<size_t>(field.size) * static_cast<size_t>(field.count);
    int* index = field.name == "x" ? &header.x : field.name == "y" ? &header.y : field.name == "z" ? &header.z
               : (field.name == "rgb" || field.name == "rgba") ? &header.rgb : nullptr;
    if (index == nullptr) continue;
    if (*index >= 0) throw InputError(where + " appears twice");
    if (field.count != 1) throw InputError(where + " has COUNT " + std::to_string(count) + " (1)");
    if (index == &header.rgb) {
      if (field.size != 4) throw InputError(where + " has SIZE " + std::to_string(size) + " (a packed colour has 4)");
    } else if (field.type != 'F') {
      throw InputError(where + " has TYPE " + std::string(1, field.type) + " (positions are F, float or double)");
    }
    *index = static_cast<int>(i);
  }
  if (header.x < 0 || header.y < 0 || header.z < 0) throw InputError(name + ": FIELDS lacks x, y or z");
  if (header.width < 0 || header.height < 0) throw InputError(name + ": the header lacks WIDTH or HEIGHT");
  if (header.points < 0) header.points = header.width * header.height;  // optional before v0.7
  if (header.height != 0 && header.width > limits.max_points / std::max<int64_t>(header.height, 1)) {
    throw InputError(name + ": WIDTH x HEIGHT exceeds the limit of " + std::to_string(limits.max_points) + " points");
  }
  if (header.points != header.width * header.height) {
    throw InputError(name + ": POINTS " + std::to_string(header.points) + " is not WIDTH x HEIGHT = " +
                     std::to_string(header.width * header.height));
  }
  if (header.points > limits.max_points) {
    throw InputError(name + ": " + std::to_string(header.points) + " points exceed the limit of " + std::to_string(limits.max_points));
  }
  return header;
}

// One value of `field` at `p` (little-endian) as a double; packed colours go through RgbBits instead.
double ReadValue(const PcdField& field, const uint8_t* p) {
  uint64_t bits = 0;
  for (int i = 0; i < field.size; ++i) bits |= static_cast<uint64_t>(p[i]) << (8 * i);
  if (field.type == 'F') {
    if (field.size == 4) {
      const uint32_t b = static_cast<uint32_t>(bits);
      float value;
      std::memcpy(&value, &b, 4);
      return value;
    }
    double value;
    std::memcpy(&value, &bits, 8);
    return value;
  }
  if (field.type == 'U') return static_cast<double>(bits);
  const int shift = 64 - 8 * field.size;
  return static_cast<double>(static_cast<int64_t>(bits << shift) >> shift);
}

Rgb ColorFromBits(uint32_t bits) {
  return Rgb(static_cast<uint8_t>(bits >> 16), static_cast<uint8_t>(bits >> 8), static_cast<uint8_t>(bits));
}

// The packed colour's 4 bytes at `p`, whatever the field's type: PCL stores 0x00RRGGBB in them.
uint32_t RgbBits(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 | static_cast<uint32_t>(p[2]) << 16 |
         static_cast<uint32_t>(p[3]) << 24;
}

void AddPoint(const Eigen::Vector3d& position, const Rgb* color, PointCloud* cloud) {
  if (!position.allFinite()) return;  // a missing return of an organised cloud
  const Eigen::Vector3f p = position.cast<float>();
  if (!p.allFinite()) return;
  cloud->positions.push_back(p);
  if (color != nullptr) cloud->colors.push_back(*color);
}

PointCloud ParseAscii(const std::string& bytes, const PcdHeader& header, const std::string& name) {
  PointCloud cloud;
  size_t values_per_point = 0;
  for (const PcdField& field : header.fields) values_per_point += static_cast<size_t>(field.count);
  // The first token of each field, so that x, y, z and rgb can be found in a point's line.
  std::vector<size_t> first(header.fields.size(), 0);
  for (size_t i = 1; i < header.fields.size(); ++i) first[i] = first[i - 1] + static_cast<size_t>(header.fields[i - 1].count);
  size_t at = header.data_offset;
  int64_t point = 0;
  while (point < header.points) {
    if (at >= bytes.size()) {
      throw InputError(name + ": the data ends after " + std::to_string(point) + " of " + std::to_string(header.points) + " points");
    }
    const size_t end = std::min(bytes.find('\n', at), bytes.size());
    const std::vector<std::string_view> tokens = Tokens(std::string_view(bytes.data() + at, end - at));
    at = end + 1;
    if (tokens.empty()) continue;
    const std::string where = name + ": point " + std::to_string(point);
    if (tokens.size() != values_per_point) {
      throw InputError(where + " has " + std::to_string(tokens.size()) + " values, the fields " + std::to_string(values_per_point));
    }
    // "nan" is how PCL writes a missing return; from_chars reads it.
    const Eigen::Vector3d position(ParseNumber(tokens[first[header.x]], where), ParseNumber(tokens[first[header.y]], where),
                                   ParseNumber(tokens[first[header.z]], where));
    Rgb color;
    if (header.rgb >= 0) {
      const std::string_view token = tokens[first[header.rgb]];
      uint32_t bits = 0;
      const bool integer_text = token.find_first_not_of("0123456789") == std::string_view::npos;
      if (header.fields[header.rgb].type == 'F' && !integer_text) {
        // Open3D writes the float whose bits are the colour; PCL writes those bits as an integer.
        const float value = static_cast<float>(ParseNumber(token, where));
        std::memcpy(&bits, &value, 4);
      } else {
        const double value = ParseNumber(token, where);
        if (!(value >= -2147483648.0 && value <= 4294967295.0) || value != std::floor(value)) {
          throw InputError(where + ": its colour " + Quote(token) + " is not a 32-bit integer");
        }
        bits = static_cast<uint32_t>(static_cast<int64_t>(value));
      }
      color = ColorFromBits(bits);
    }
    AddPoint(position, header.rgb >= 0 ? &color : nullptr, &cloud);
    ++point;
  }
  return cloud;
}

// Points from records laid out one after another (binary) or field by field (binary_compressed).
PointCloud ParseRecords(const uint8_t* data, const PcdHeader& header, bool by_field) {
  PointCloud cloud;
  const size_t n = static_cast<size_t>(header.points);
  cloud.Reserve(n, header.rgb >= 0);
  // Where value `i` of field `f` starts.
  std::vector<size_t> field_start(header.fields.size(), 0);
  for (size_t f = 1; f < header.fields.size(); ++f) {
    const PcdField& previous = header.fields[f - 1];
    field_start[f] = field_start[f - 1] + n * static_cast<size_t>(previous.size * previous.count);
  }
  const auto at = [&](int f, size_t i) {
    const PcdField& field = header.fields[static_cast<size_t>(f)];
    return by_field ? data + field_start[static_cast<size_t>(f)] + i * static_cast<size_t>(field.size)
                    : data + i * header.record_size + field.offset;
  };
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d position(ReadValue(header.fields[header.x], at(header.x, i)),
                                   ReadValue(header.fields[header.y], at(header.y, i)),
                                   ReadValue(header.fields[header.z], at(header.z, i)));
    const Rgb color = header.rgb >= 0 ? ColorFromBits(RgbBits(at(header.rgb, i))) : Rgb();
    AddPoint(position, header.rgb >= 0 ? &color : nullptr, &cloud);
  }
  return cloud;
}

}  // namespace

std::string LzfDecompress(const uint8_t* data, size_t size, size_t raw_size, const std::string& name) {
  std::string out(raw_size, '\0');
  size_t in = 0, o = 0;
  while (in < size) {
    const unsigned ctrl = data[in++];
    if (ctrl < 32) {  // a literal run of ctrl + 1 bytes
      const size_t length = ctrl + 1;
      if (in + length > size) throw InputError(name + ": LZF literal run past the end of the compressed data");
      if (o + length > raw_size) throw InputError(name + ": LZF data decompresses to more than " + std::to_string(raw_size) + " bytes");
      std::memcpy(&out[o], data + in, length);
      in += length;
      o += length;
    } else {  // a back reference of length + 2 bytes, starting distance + 1 bytes back
      size_t length = ctrl >> 5;
      if (length == 7) {
        if (in >= size) throw InputError(name + ": LZF back reference past the end of the compressed data");
        length += data[in++];
      }
      if (in >= size) throw InputError(name + ": LZF back reference past the end of the compressed data");
      const size_t distance = ((ctrl & 0x1fu) << 8) + data[in++] + 1;
      length += 2;
      if (distance > o) throw InputError(name + ": LZF back reference before the start of the data");
      if (o + length > raw_size) throw InputError(name + ": LZF data decompresses to more than " + std::to_string(raw_size) + " bytes");
      for (size_t k = 0; k < length; ++k, ++o) out[o] = out[o - distance];  // may overlap itself
    }
  }
  if (o != raw_size) {
    throw InputError(name + ": LZF data decompresses to " + std::to_string(o) + " bytes, the header says " + std::to_string(raw_size));
  }
  return out;
}

PointCloud ParsePcd(const std::string& bytes, const std::string& name, const PcdReadLimits& limits) {
  const PcdHeader header = ParseHeader(bytes, name, limits);
  const size_t expected = static_cast<size_t>(header.points) * header.record_size;
  PointCloud cloud;
  if (header.data == PcdData::kAscii) {
    cloud = ParseAscii(bytes, header, name);
  } else if (header.data == PcdData::kBinary) {
    const size_t available = bytes.size() - header.data_offset;
    if (available < expected) {
      throw InputError(name + ": binary data of " + std::to_string(available) + " bytes, " + std::to_string(header.points) +
                       " points of " + std::to_string(header.record_size) + " bytes need " + std::to_string(expected));
    }
    cloud = ParseRecords(reinterpret_cast<const uint8_t*>(bytes.data()) + header.data_offset, header, false);
  } else {
    const uint8_t* data = reinterpret_cast<const uint8_t*>(bytes.data()) + header.data_offset;
    const size_t available = bytes.size() - header.data_offset;
    if (available < 8) throw InputError(name + ": binary_compressed data lacks its two sizes");
    uint32_t compressed = 0, raw = 0;
    for (int i = 0; i < 4; ++i) {
      compressed |= static_cast<uint32_t>(data[i]) << (8 * i);
      raw |= static_cast<uint32_t>(data[4 + i]) << (8 * i);
    }
    if (raw != expected) {
      throw InputError(name + ": binary_compressed data of " + std::to_string(raw) + " raw bytes, " + std::to_string(header.points) +
                       " points of " + std::to_string(header.record_size) + " bytes need " + std::to_string(expected));
    }
    // An LZF back reference of 3 bytes yields at most 264, so no valid stream expands more than 88 times.
    if (raw > 88.0 * compressed + 64) {
      throw InputError(name + ": binary_compressed data of " + std::to_string(compressed) + " bytes cannot hold " +
                       std::to_string(raw) + " raw bytes");
    }
    if (compressed > available - 8) {
      throw InputError(name + ": binary_compressed data says " + std::to_string(compressed) + " bytes, the file holds " +
                       std::to_string(available - 8));
    }
    const std::string records = expected == 0 ? std::string() : LzfDecompress(data + 8, compressed, raw, name);
    cloud = ParseRecords(reinterpret_cast<const uint8_t*>(records.data()), header, true);
  }
  return cloud;
}

PointCloud ReadPcd(const std::string& path, const PcdReadLimits& limits) {
  return ParsePcd(ReadFileToString(path), path, limits);
}

}  // namespace smnet
