#include "common/draco_codec.h"

#include <array>
#include <cerrno>
#include <cstring>
#include <exception>
#include <fstream>
#include <limits>
#include <memory>
#include <new>

#include <draco/compression/decode.h>
#include <draco/compression/expert_encode.h>
#include <draco/compression/point_cloud/point_cloud_decoder.h>
#include <draco/point_cloud/point_cloud.h>
#include <zlib.h>

#include "common/error.h"
#include "common/file_io.h"

namespace smnet {
namespace {

constexpr char kMagic[4] = {'S', 'M', 'P', 'C'};
constexpr uint16_t kFlagHasColors = 1;
constexpr size_t kHeaderCrcOffset = 20;

static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float), "positions must be packed xyz floats");
static_assert(sizeof(Rgb) == 3, "colours must be packed rgb bytes");

void PutU16(uint16_t value, uint8_t* out) {
  out[0] = static_cast<uint8_t>(value);
  out[1] = static_cast<uint8_t>(value >> 8);
}

void PutU32(uint32_t value, uint8_t* out) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<uint8_t>(value >> (8 * i));
}

uint16_t GetU16(const uint8_t* in) { return static_cast<uint16_t>(in[0] | (in[1] << 8)); }

uint32_t GetU32(const uint8_t* in) {
  return uint32_t{in[0]} | (uint32_t{in[1]} << 8) | (uint32_t{in[2]} << 16) | (uint32_t{in[3]} << 24);
}

std::string PointText(const Eigen::Vector3f& p) {
  return "(" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ", " + std::to_string(p.z()) + ")";
}

// The Draco buffer for a non-empty, checked cloud.
draco::EncoderBuffer EncodePayload(const PointCloud& cloud, const DracoEncodeOptions& options) {
  const auto num_points = static_cast<draco::PointIndex::ValueType>(cloud.size());
  draco::PointCloud draco_cloud;
  draco_cloud.set_num_points(num_points);

  draco::GeometryAttribute position;
  position.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, 3 * sizeof(float), 0);
  const int position_id = draco_cloud.AddAttribute(position, true, num_points);
  draco_cloud.attribute(position_id)->buffer()->Write(0, cloud.positions.data(), cloud.size() * 3 * sizeof(float));

  if (cloud.HasColors()) {
    draco::GeometryAttribute color;
    color.Init(draco::GeometryAttribute::COLOR, nullptr, 3, draco::DT_UINT8, true, 3, 0);
    const int color_id = draco_cloud.AddAttribute(color, true, num_points);
    draco_cloud.attribute(color_id)->buffer()->Write(0, cloud.colors.data(), cloud.size() * 3);
  }

  draco::ExpertEncoder encoder(draco_cloud);
  encoder.SetSpeedOptions(options.speed, options.speed);
  encoder.SetAttributeQuantization(position_id, options.position_bits);
  if (options.speed == 10) encoder.SetEncodingMethod(draco::POINT_CLOUD_SEQUENTIAL_ENCODING);

  draco::EncoderBuffer buffer;
  const draco::Status status = encoder.EncodeToBuffer(&buffer);
  if (!status.ok()) throw Error("Draco encoder failed: " + status.error_msg_string());
  return buffer;
}

// The attribute of `type` in `draco_cloud`, checked to hold 3 components of `data_type` for every point.
const draco::PointAttribute& CheckedAttribute(const draco::PointCloud& draco_cloud,
                                              draco::GeometryAttribute::Type type, draco::DataType data_type,
                                              const char* what, const std::string& name) {
  const draco::PointAttribute* attribute = draco_cloud.GetNamedAttribute(type);
  if (attribute == nullptr) throw InputError(name + ": the Draco payload has no " + what + " attribute");
  if (attribute->data_type() != data_type || attribute->num_components() != 3) {
    throw InputError(name + ": the Draco " + what + " attribute has " +
                     std::to_string(attribute->num_components()) + " components of Draco type " +
                     std::to_string(attribute->data_type()) + ", expected 3 of type " + std::to_string(data_type));
  }
  return *attribute;
}

// Copies one 3-component attribute into `out`, point by point through the point-to-value mapping.
template <typename T, typename Vector>
void ReadAttribute(const draco::PointAttribute& attribute, const char* what, const std::string& name,
                   std::vector<Vector>* out) {
  std::array<T, 3> value;
  for (size_t i = 0; i < out->size(); ++i) {
    const draco::AttributeValueIndex index =
        attribute.mapped_index(draco::PointIndex(static_cast<draco::PointIndex::ValueType>(i)));
    if (!attribute.GetValue<T, 3>(index, &value)) {
      throw InputError(name + ": the Draco " + what + " attribute has no value for point " + std::to_string(i));
    }
    (*out)[i] = Vector(value[0], value[1], value[2]);
  }
}

// Draco sizes its buffers by the point count in its own header, so a corrupt payload with a valid CRC
// (a buggy sender) could make it allocate and fill GiBs: the header must be a point cloud's, without
// metadata (the encoder writes none), and declare the frame's point count.
void CheckDracoHeader(const uint8_t* payload, const FrameInfo& info, const std::string& name) {
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(payload), info.payload_bytes);
  draco::DracoHeader header;
  const draco::Status status = draco::PointCloudDecoder::DecodeHeader(&buffer, &header);
  if (!status.ok()) throw InputError(name + ": Draco header: " + status.error_msg_string());
  if (header.encoder_type != draco::POINT_CLOUD) {
    throw InputError(name + ": Draco header: not a point cloud (geometry type " +
                     std::to_string(header.encoder_type) + ")");
  }
  if ((header.flags & METADATA_FLAG_MASK) != 0) {
    throw InputError(name + ": Draco header: has metadata, which smnet never writes");
  }
  int32_t num_points = 0;
  if (!buffer.Decode(&num_points)) throw InputError(name + ": Draco header: ends before the point count");
  if (num_points < 0 || static_cast<uint32_t>(num_points) != info.num_points) {
    throw InputError(name + ": Draco header declares " + std::to_string(num_points) +
                     " points, the frame header " + std::to_string(info.num_points));
  }
}

// Decodes a payload that passed PeekFrame.
PointCloud DecodePayload(const uint8_t* payload, const FrameInfo& info, const std::string& name) {
  CheckDracoHeader(payload, info, name);
  draco::Status status;
  std::unique_ptr<draco::PointCloud> draco_cloud;
  try {
    draco::DecoderBuffer buffer;
    buffer.Init(reinterpret_cast<const char*>(payload), info.payload_bytes);
    draco::Decoder decoder;
    auto decoded = decoder.DecodePointCloudFromBuffer(&buffer);
    status = decoded.status();
    if (decoded.ok()) draco_cloud = std::move(decoded).value();
  } catch (const std::bad_alloc&) {
    throw InputError(name + ": Draco decoder ran out of memory (a corrupt payload with a valid CRC?)");
  } catch (const std::exception& e) {
    throw InputError(name + ": Draco decoder threw: " + e.what());
  }
  if (!status.ok()) throw InputError(name + ": Draco decoder failed: " + status.error_msg_string());

  if (draco_cloud->num_points() != info.num_points) {
    throw InputError(name + ": Draco decoded " + std::to_string(draco_cloud->num_points()) +
                     " points, the header declares " + std::to_string(info.num_points));
  }
  const draco::PointAttribute& positions =
      CheckedAttribute(*draco_cloud, draco::GeometryAttribute::POSITION, draco::DT_FLOAT32, "position", name);
  const draco::PointAttribute* colors = nullptr;
  if (info.has_colors) {
    colors = &CheckedAttribute(*draco_cloud, draco::GeometryAttribute::COLOR, draco::DT_UINT8, "colour", name);
  } else if (draco_cloud->GetNamedAttribute(draco::GeometryAttribute::COLOR) != nullptr) {
    throw InputError(name + ": the Draco payload has a colour attribute but the header flags say none");
  }

  PointCloud cloud;
  cloud.positions.resize(info.num_points);
  ReadAttribute<float>(positions, "position", name, &cloud.positions);
  if (colors != nullptr) {
    cloud.colors.resize(info.num_points);
    ReadAttribute<uint8_t>(*colors, "colour", name, &cloud.colors);
  }
  const int64_t bad = cloud.FirstNonFinite();
  if (bad >= 0) {
    throw InputError(name + ": decoded point " + std::to_string(bad) + " is not finite " +
                     PointText(cloud.positions[bad]));
  }
  return cloud;
}

}  // namespace

uint32_t Crc32(const uint8_t* data, size_t size, uint32_t seed) {
  if (size == 0) return seed;  // zlib returns 0 for a null buffer, whatever the seed
  return static_cast<uint32_t>(crc32_z(seed, data, size));
}

std::string Crc32Text(uint32_t value) {
  char text[11];
  std::snprintf(text, sizeof(text), "0x%08x", value);
  return text;
}

void DracoEncodeOptions::Check() const {
  CheckOptionRange("DracoEncodeOptions", "position_bits", position_bits, 1, 30);
  CheckOptionRange("DracoEncodeOptions", "speed", speed, 0, 10);
}

void DecodeLimits::Check() const {
  CheckOptionRange<int64_t>("DecodeLimits", "max_points", max_points, 1, std::numeric_limits<int32_t>::max());
  CheckOptionRange<int64_t>("DecodeLimits", "max_payload_bytes", max_payload_bytes, 1,
                            std::numeric_limits<uint32_t>::max());
}

void ReadOptions(const OptionsNode& node, DracoEncodeOptions* options) {
  node.Get("position_bits", &options->position_bits);
  node.Get("speed", &options->speed);
}

void ReadOptions(const OptionsNode& node, DecodeLimits* options) {
  node.Get("max_points", &options->max_points);
  node.Get("max_payload_bytes", &options->max_payload_bytes);
}

std::vector<uint8_t> EncodePointCloud(const PointCloud& cloud, const DracoEncodeOptions& options) {
  options.Check();
  cloud.CheckConsistent();
  const int64_t bad = cloud.FirstNonFinite();
  if (bad >= 0) {
    throw InputError("cannot encode point " + std::to_string(bad) + ": it is not finite " +
                     PointText(cloud.positions[bad]));
  }
  if (cloud.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
    throw InputError("cannot encode " + std::to_string(cloud.size()) + " points in one frame (Draco's limit is " +
                     std::to_string(std::numeric_limits<int32_t>::max()) + ")");
  }

  draco::EncoderBuffer payload;
  if (!cloud.empty()) payload = EncodePayload(cloud, options);
  if (payload.size() > std::numeric_limits<uint32_t>::max()) {
    throw InputError("the Draco payload of " + std::to_string(payload.size()) + " bytes does not fit one frame");
  }

  std::vector<uint8_t> frame(kFrameHeaderBytes + payload.size());
  const auto* payload_bytes = reinterpret_cast<const uint8_t*>(payload.data());
  std::memcpy(frame.data(), kMagic, sizeof(kMagic));
  PutU16(kFrameVersion, &frame[4]);
  PutU16(cloud.HasColors() ? kFlagHasColors : 0, &frame[6]);
  PutU32(static_cast<uint32_t>(cloud.size()), &frame[8]);
  PutU32(static_cast<uint32_t>(payload.size()), &frame[12]);
  PutU32(Crc32(payload_bytes, payload.size()), &frame[16]);
  PutU32(Crc32(frame.data(), kHeaderCrcOffset), &frame[kHeaderCrcOffset]);
  if (payload.size() > 0) std::memcpy(frame.data() + kFrameHeaderBytes, payload_bytes, payload.size());
  return frame;
}

FrameInfo PeekFrame(const uint8_t* data, size_t size, const DecodeLimits& limits, const std::string& name) {
  limits.Check();
  if (size < kFrameHeaderBytes) {
    throw InputError(name + ": too short for a frame header: " + std::to_string(size) + " bytes, need " +
                     std::to_string(kFrameHeaderBytes));
  }
  if (std::memcmp(data, kMagic, sizeof(kMagic)) != 0) {
    throw InputError(name + ": bad magic " + Crc32Text(GetU32(data)) + ", expected \"SMPC\" (not an smnet frame)");
  }
  FrameInfo info;
  info.version = GetU16(data + 4);
  if (info.version != kFrameVersion) {
    throw InputError(name + ": unsupported frame version " + std::to_string(info.version) + ", this build reads " +
                     std::to_string(kFrameVersion));
  }
  const uint32_t header_crc = GetU32(data + kHeaderCrcOffset);
  const uint32_t actual_header_crc = Crc32(data, kHeaderCrcOffset);
  if (header_crc != actual_header_crc) {
    throw InputError(name + ": header CRC mismatch: expected " + Crc32Text(header_crc) + ", actual " +
                     Crc32Text(actual_header_crc));
  }
  const uint16_t flags = GetU16(data + 6);
  if ((flags & ~kFlagHasColors) != 0) {
    throw InputError(name + ": unknown frame flags " + Crc32Text(flags));
  }
  info.has_colors = (flags & kFlagHasColors) != 0;
  info.num_points = GetU32(data + 8);
  info.payload_bytes = GetU32(data + 12);
  info.payload_crc = GetU32(data + 16);
  if (info.num_points > limits.max_points) {
    throw InputError(name + ": declares " + std::to_string(info.num_points) + " points, over the limit of " +
                     std::to_string(limits.max_points));
  }
  if (info.payload_bytes > limits.max_payload_bytes) {
    throw InputError(name + ": declares a payload of " + std::to_string(info.payload_bytes) +
                     " bytes, over the limit of " + std::to_string(limits.max_payload_bytes));
  }
  const size_t present = size - kFrameHeaderBytes;
  if (info.payload_bytes != present) {
    throw InputError(name + ": declares a payload of " + std::to_string(info.payload_bytes) + " bytes but " +
                     std::to_string(present) + " follow the header (" +
                     (present < info.payload_bytes ? "truncated" : "trailing bytes") + ")");
  }
  if ((info.num_points == 0) != (info.payload_bytes == 0)) {
    throw InputError(name + ": declares " + std::to_string(info.num_points) + " points with a payload of " +
                     std::to_string(info.payload_bytes) + " bytes; only an empty cloud has an empty payload");
  }
  const uint32_t actual_payload_crc = Crc32(data + kFrameHeaderBytes, info.payload_bytes);
  if (info.payload_crc != actual_payload_crc) {
    throw InputError(name + ": payload CRC mismatch: expected " + Crc32Text(info.payload_crc) + ", actual " +
                     Crc32Text(actual_payload_crc));
  }
  return info;
}

PointCloud DecodePointCloud(const uint8_t* data, size_t size, const DecodeLimits& limits,
                            const std::string& name) {
  const FrameInfo info = PeekFrame(data, size, limits, name);
  if (info.num_points == 0) return PointCloud();
  return DecodePayload(data + kFrameHeaderBytes, info, name);
}

void WriteDrc(const std::string& path, const PointCloud& cloud, const DracoEncodeOptions& options) {
  options.Check();
  std::vector<uint8_t> frame;
  try {
    frame = EncodePointCloud(cloud, options);
  } catch (const InputError& e) {
    throw InputError(path + ": " + e.what());
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  WriteFileAtomically(path, frame.data(), frame.size());
}

PointCloud ReadDrc(const std::string& path, const DecodeLimits& limits) {
  limits.Check();
  std::ifstream file(path, std::ios::binary | std::ios::ate);
  if (!file) throw InputError(path + ": cannot open: " + std::strerror(errno));
  const std::streamoff size = file.tellg();
  if (size < 0) throw InputError(path + ": cannot read its size");
  if (size > static_cast<std::streamoff>(kFrameHeaderBytes) + limits.max_payload_bytes) {
    throw InputError(path + ": " + std::to_string(size) + " bytes, more than a frame with the payload limit of " +
                     std::to_string(limits.max_payload_bytes) + " bytes");
  }
  std::vector<uint8_t> data(static_cast<size_t>(size));
  file.seekg(0);
  file.read(reinterpret_cast<char*>(data.data()), size);
  if (!file) throw InputError(path + ": read failed after " + std::to_string(file.gcount()) + " bytes");
  return DecodePointCloud(data.data(), data.size(), limits, path);
}

}  // namespace smnet
