// Truncated and corrupted frames must fail with an InputError naming the buffer, never crash.
// Also built into smnet_codec_asan_test, so out-of-bounds reads in the checks and decoding are reported.
#include <cstdio>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/draco_codec.h"
#include "common/error.h"
#include "tests/testing/synthetic.h"

namespace smnet {
namespace {

// A valid 20k-point coloured frame at 11 bits and `speed`, made once per speed.
const std::vector<uint8_t>& Frame(int speed) {
  static const PointCloud cloud = testing::MakeIndoorCloud(20'000, 11);
  auto encode = [](int s) {
    DracoEncodeOptions options;
    options.speed = s;
    return EncodePointCloud(cloud, options);
  };
  static const std::vector<uint8_t> speed10 = encode(10);
  static const std::vector<uint8_t> speed5 = encode(5);
  return speed == 10 ? speed10 : speed5;
}

std::string ChunkName(int index) { return "env/tour chunk " + std::to_string(index); }

// Success when DecodePointCloud(buffer) throws an InputError whose message starts with "<name>: ".
// The buffer is decoded from its own allocation of exactly its size, so ASan sees any read past it.
::testing::AssertionResult ThrowsNamedInputError(const std::vector<uint8_t>& buffer, const std::string& name,
                                                 std::string* message = nullptr) {
  try {
    DecodePointCloud(buffer.data(), buffer.size(), DecodeLimits(), name);
  } catch (const InputError& e) {
    if (message != nullptr) *message = e.what();
    if (std::string(e.what()).rfind(name + ": ", 0) == 0) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "message does not start with \"" << name << ": \": " << e.what();
  } catch (const std::exception& e) {
    return ::testing::AssertionFailure() << "threw a non-InputError: " << e.what();
  }
  return ::testing::AssertionFailure() << "decoded without an error";
}

// Rewrites the u32 at `offset` of the frame header and recomputes the header CRC, as a buggy sender would.
void SetHeaderU32(size_t offset, uint32_t value, std::vector<uint8_t>* frame) {
  auto put = [frame](size_t at, uint32_t v) {
    for (int i = 0; i < 4; ++i) (*frame)[at + i] = static_cast<uint8_t>(v >> (8 * i));
  };
  put(offset, value);
  put(20, Crc32(frame->data(), 20));
}

// Changes 1-8 distinct bytes of `buffer` in [begin, end), each to a different value (a bit flip or a new byte).
void CorruptBytes(size_t begin, size_t end, std::mt19937* random, std::vector<uint8_t>* buffer) {
  const size_t count = 1 + (*random)() % 8;
  std::set<size_t> positions;
  while (positions.size() < count) positions.insert(begin + (*random)() % (end - begin));
  for (size_t position : positions) {
    uint8_t& byte = (*buffer)[position];
    if ((*random)() % 2 == 0) {
      byte ^= static_cast<uint8_t>(1u << ((*random)() % 8));
    } else {
      byte = static_cast<uint8_t>(byte + 1 + (*random)() % 255);
    }
  }
}

TEST(CodecCorruption, TruncatedFramesThrowNamedInputError) {
  const std::vector<uint8_t>& frame = Frame(10);
  std::vector<size_t> lengths;
  for (size_t length = 0; length <= kFrameHeaderBytes; ++length) lengths.push_back(length);  // inside the header
  lengths.push_back(frame.size() - 1);                                                         // one byte short
  std::mt19937 random(1);
  while (lengths.size() < 2000) {
    lengths.push_back(kFrameHeaderBytes + 1 + random() % (frame.size() - kFrameHeaderBytes - 1));  // inside payload
  }
  for (size_t i = 0; i < lengths.size(); ++i) {
    const std::vector<uint8_t> truncated(frame.begin(), frame.begin() + lengths[i]);
    ASSERT_TRUE(ThrowsNamedInputError(truncated, ChunkName(i))) << "length " << lengths[i] << " of " << frame.size();
  }
}

TEST(CodecCorruption, CorruptedBytesThrowNamedInputError) {
  std::mt19937 random(2);
  for (int i = 0; i < 2000; ++i) {
    std::vector<uint8_t> corrupted = Frame(i % 2 == 0 ? 10 : 5);
    // A quarter of the cases hit only the header, the rest anywhere in the frame.
    const size_t end = i % 4 == 0 ? kFrameHeaderBytes : corrupted.size();
    CorruptBytes(0, end, &random, &corrupted);
    ASSERT_TRUE(ThrowsNamedInputError(corrupted, ChunkName(i))) << "case " << i;
  }
}

TEST(CodecCorruption, TrailingBytesThrowNamedInputError) {
  std::mt19937 random(3);
  for (int i = 0; i < 200; ++i) {
    std::vector<uint8_t> padded = Frame(10);
    const int extra = 1 + static_cast<int>(random() % 64);
    for (int k = 0; k < extra; ++k) padded.push_back(static_cast<uint8_t>(random()));
    std::string message;
    ASSERT_TRUE(ThrowsNamedInputError(padded, ChunkName(i), &message)) << "case " << i;
    EXPECT_NE(message.find("trailing bytes"), std::string::npos) << message;
  }
  std::vector<uint8_t> twice = Frame(10);
  twice.insert(twice.end(), Frame(10).begin(), Frame(10).end());
  EXPECT_TRUE(ThrowsNamedInputError(twice, "two frames"));
}

TEST(CodecCorruption, EachCheckReportsItsReason) {
  const std::vector<uint8_t>& frame = Frame(10);
  auto expect_reason = [](const std::vector<uint8_t>& buffer, const std::string& reason) {
    std::string message;
    EXPECT_TRUE(ThrowsNamedInputError(buffer, "chunk", &message)) << reason;
    EXPECT_NE(message.find(reason), std::string::npos) << message;
  };
  expect_reason(std::vector<uint8_t>(frame.begin(), frame.begin() + 10), "too short");
  std::vector<uint8_t> buffer = frame;
  buffer[0] = 'X';
  expect_reason(buffer, "bad magic");
  buffer = frame;
  buffer[4] = 2;
  expect_reason(buffer, "unsupported frame version 2");
  buffer = frame;
  buffer[9] ^= 1;
  expect_reason(buffer, "header CRC mismatch");
  buffer = frame;
  SetHeaderU32(4, 1 | (2u << 16), &buffer);  // version 1, flags 2
  expect_reason(buffer, "unknown frame flags");
  buffer = frame;
  SetHeaderU32(8, 4'000'000'000u, &buffer);
  expect_reason(buffer, "points, over the limit");
  buffer = frame;
  SetHeaderU32(12, 4'000'000'000u, &buffer);
  expect_reason(buffer, "bytes, over the limit");
  expect_reason(std::vector<uint8_t>(frame.begin(), frame.end() - 1), "(truncated)");
  buffer = frame;
  buffer.back() ^= 0x80;
  expect_reason(buffer, "payload CRC mismatch");
  buffer = frame;
  SetHeaderU32(8, 0, &buffer);
  expect_reason(buffer, "only an empty cloud has an empty payload");
  // Payload changes under a recomputed CRC reach the checks on Draco's header.
  auto set_payload = [&frame](size_t at, uint8_t value) {
    std::vector<uint8_t> changed = frame;
    changed[kFrameHeaderBytes + at] = value;
    SetHeaderU32(16, Crc32(changed.data() + kFrameHeaderBytes, changed.size() - kFrameHeaderBytes), &changed);
    return changed;
  };
  expect_reason(set_payload(0, 'X'), "Draco header: ");
  expect_reason(set_payload(14, 0x7f), "Draco header declares");
}

TEST(CodecCorruption, CrcValidPayloadCorruptionNeverCrashes) {
  // A sender that corrupts the Draco payload before computing the CRC: the frame checks pass, so the
  // decoder either rejects the payload or returns wrong points, which is why the CRC exists.
  const size_t kDracoHeadBytes = 32;
  std::mt19937 random(4);
  for (int speed : {10, 5}) {
    const std::vector<uint8_t>& frame = Frame(speed);
    const PointCloud clean = DecodePointCloud(frame.data(), frame.size(), DecodeLimits(), "clean");
    int by_header_check = 0, by_draco = 0, after_decoding = 0, wrong = 0, unchanged = 0;
    for (int i = 0; i < 300; ++i) {
      std::vector<uint8_t> corrupted = frame;
      // A third of the cases hit Draco's own header and attribute descriptions at the payload start.
      const size_t end = i % 3 == 0 ? kFrameHeaderBytes + kDracoHeadBytes : corrupted.size();
      CorruptBytes(kFrameHeaderBytes, end, &random, &corrupted);
      SetHeaderU32(16, Crc32(corrupted.data() + kFrameHeaderBytes, corrupted.size() - kFrameHeaderBytes),
                   &corrupted);
      const std::string name = ChunkName(i);
      try {
        const PointCloud decoded = DecodePointCloud(corrupted.data(), corrupted.size(), DecodeLimits(), name);
        ++(decoded.positions == clean.positions && decoded.colors == clean.colors ? unchanged : wrong);
      } catch (const InputError& e) {
        const std::string message = e.what();
        EXPECT_EQ(message.rfind(name + ": ", 0), 0u) << message;
        if (message.find(": Draco header") != std::string::npos) {
          ++by_header_check;
        } else if (message.find(": Draco decoder") != std::string::npos) {
          ++by_draco;
        } else {
          ++after_decoding;
        }
      }
    }
    const std::string suffix = "_speed" + std::to_string(speed);
    RecordProperty("rejected_by_draco_header_check" + suffix, by_header_check);
    RecordProperty("rejected_by_draco_decoder" + suffix, by_draco);
    RecordProperty("rejected_after_decoding" + suffix, after_decoding);
    RecordProperty("decoded_wrong" + suffix, wrong);
    RecordProperty("decoded_unchanged" + suffix, unchanged);
    std::printf("speed %d, 300 CRC-valid corrupt payloads: rejected %d by the Draco header check, %d by the "
                "Draco decoder, %d by the checks after decoding; %d decoded into wrong points, %d unchanged\n",
                speed, by_header_check, by_draco, after_decoding, wrong, unchanged);
  }
}

}  // namespace
}  // namespace smnet
