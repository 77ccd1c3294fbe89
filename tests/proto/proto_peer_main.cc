// The other process of bus_cross_process_test.cc, so that samples cross loopback UDP instead of Cyclone's
// in-process delivery. Usage: smnet_proto_peer DOMAIN CONFIG KEY state|chunk [BYTES [PARTITION]]
//   state: writes three versions (chunks_received 0, 1, 2) of 50 TourStatus instances (environment KEY,
//          tours tour-0 .. tour-49) and one ServerHealth (server_id KEY), then prints "ready".
//   chunk: waits for a TourChunk reader, writes one chunk (environment KEY, tour "large") of BYTES
//          PatternBytes from a writer in PARTITION (default: the default partition), then prints "ready".
// Then it runs until its standard input closes.
#include <unistd.h>

#include <cstdio>
#include <exception>
#include <string>

#include "common/draco_codec.h"
#include "proto/bus.h"
#include "tests/proto/bus_testing.h"

namespace smnet::proto {
namespace {

// Tells the test that everything is written, then keeps the writers alive until the test is done.
void ReadyUntilStdinCloses() {
  std::printf("ready\n");
  std::fflush(stdout);
  char byte;
  while (read(0, &byte, 1) > 0) {
  }
}

void WriteState(Bus& bus, const std::string& key) {
  Writer<TourStatus> statuses(bus);
  for (uint32_t version = 0; version < 3; ++version) {
    for (int i = 0; i < 50; ++i) {
      TourStatus status;
      status.environment = key;
      status.tour = "tour-" + std::to_string(i);
      status.state = TourState::kReceiving;
      status.chunks_received = version;
      status.stamp_ns = NowNs();
      statuses.Write(status);
    }
  }
  Writer<ServerHealth> health(bus);
  ServerHealth message;
  message.server_id = key;
  message.version = "peer";
  message.started_ns = message.stamp_ns = NowNs();
  health.Write(message);
  ReadyUntilStdinCloses();
}

void WriteChunk(Bus& bus, const std::string& key, size_t bytes, const Partitions& partitions) {
  Writer<TourChunk> writer(bus, partitions);
  if (!writer.WaitForReaders(1, std::chrono::seconds(20))) throw Error("no TourChunk reader within 20 s");
  TourChunk chunk;
  chunk.environment = key;
  chunk.tour = "large";
  chunk.payload.resize(bytes);
  for (size_t i = 0; i < bytes; ++i) chunk.payload[i] = testing::PatternByte(i);
  chunk.crc32 = Crc32(chunk.payload.data(), chunk.payload.size());
  writer.Write(chunk);
  ReadyUntilStdinCloses();
}

}  // namespace
}  // namespace smnet::proto

int main(int argc, char** argv) {
  using namespace smnet::proto;
  const std::string mode = argc > 4 ? argv[4] : "";
  if (argc < 5 || (mode != "state" && mode != "chunk") || (mode == "chunk" && argc != 6 && argc != 7)) {
    std::fprintf(stderr, "usage: smnet_proto_peer DOMAIN CONFIG KEY state|chunk [BYTES [PARTITION]]\n");
    return 2;
  }
  try {
    BusOptions options;
    options.domain_id = std::stoi(argv[1]);
    options.config_file = argv[2];
    options.max_blocking_s = 5.0;
    Bus bus(options);
    if (mode == "state") {
      WriteState(bus, argv[3]);
    } else {
      WriteChunk(bus, argv[3], std::stoul(argv[5]), argc == 7 ? Partitions{argv[6]} : Partitions{});
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "smnet_proto_peer: %s\n", e.what());
    return 1;
  }
  return 0;
}
