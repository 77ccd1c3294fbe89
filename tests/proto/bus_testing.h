// What the bus tests share: a domain of their own (tests/testing/dds_domain.h) and instance keys of their own
// process, so that CTest can run tests in parallel without one reading another's samples, and the payload the
// peer process sends.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "common/random.h"
#include "proto/bus.h"
#include "tests/testing/dds_domain.h"

namespace smnet::proto::testing {

// The loopback configuration of the repository, relative to the source root CTest runs tests in.
constexpr const char* kConfigFile = "configs/cyclonedds.xml";

inline BusOptions TestBusOptions() {
  BusOptions options;
  options.domain_id = smnet::testing::ClaimTestDomain();
  options.config_file = kConfigFile;
  options.max_blocking_s = 5.0;
  return options;
}

// `base` made unique to this process, for instance keys.
inline std::string UniqueName(const std::string& base) { return base + "-" + std::to_string(getpid()); }

// Byte `i` of the pseudo-random payload the peer sends in a large TourChunk.
inline uint8_t PatternByte(size_t i) { return static_cast<uint8_t>(Mix64(i) >> 56); }

}  // namespace smnet::proto::testing
