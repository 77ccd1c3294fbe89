// A tour chunk's payload as the server receives it: the frame header checks, then the Draco decode. The
// first byte picks the input: 0, the frame's bytes as they are (the header and CRC checks); 1, a flags
// byte, a u32 point count and a Draco buffer that the target wraps in a frame with valid CRCs, so that
// the mutations reach Draco's decoder behind the checks.
#include <cstring>
#include <vector>

#include "common/draco_codec.h"
#include "fuzz/fuzz_common.h"

namespace {

void PutU32(uint8_t* at, uint32_t value) {
  for (int i = 0; i < 4; ++i) at[i] = static_cast<uint8_t>(value >> (8 * i));
}

// The frame of common/draco_codec.h around `payload`, flags bit 0 from `flags`.
std::vector<uint8_t> Frame(uint8_t flags, uint32_t points, const uint8_t* payload, size_t size) {
  std::vector<uint8_t> frame(smnet::kFrameHeaderBytes + size);
  std::memcpy(frame.data(), "SMPC", 4);
  frame[4] = static_cast<uint8_t>(smnet::kFrameVersion);
  frame[5] = 0;
  frame[6] = flags & 1;
  frame[7] = 0;
  PutU32(&frame[8], points);
  PutU32(&frame[12], static_cast<uint32_t>(size));
  PutU32(&frame[16], smnet::Crc32(payload, size));
  PutU32(&frame[20], smnet::Crc32(frame.data(), 20));
  if (size > 0) std::memcpy(frame.data() + smnet::kFrameHeaderBytes, payload, size);
  return frame;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  std::vector<uint8_t> frame;
  if (data[0] % 2 == 0) {
    frame.assign(data + 1, data + size);
  } else {
    if (size < 6) return 0;
    uint32_t points = 0;
    for (int i = 0; i < 4; ++i) points |= static_cast<uint32_t>(data[2 + i]) << (8 * i);
    frame = Frame(data[1], points % 100000, data + 6, size - 6);
  }
  smnet::DecodeLimits limits;
  limits.max_points = 1'000'000;  // the fuzzer's memory limit, not the server's
  smnet::fuzz::ExpectOnlySmnetErrors([&] {
    smnet::PeekFrame(frame.data(), frame.size(), limits, "fuzz chunk");
    const smnet::PointCloud cloud = smnet::DecodePointCloud(frame.data(), frame.size(), limits, "fuzz chunk");
    cloud.CheckConsistent();
  });
  return 0;
}
