// The bus between two processes (this one and smnet_proto_peer) over loopback with configs/cyclonedds.xml:
// a 4 MiB chunk, late joiners of a TRANSIENT_LOCAL topic, and the liveliness lease of ServerHealth.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "common/draco_codec.h"
#include "proto/bus.h"
#include "tests/proto/bus_testing.h"

extern char** environ;

namespace smnet::proto {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;
using testing::TestBusOptions;
using testing::UniqueName;

// smnet_proto_peer on this test's domain, connected to this process by its standard input and output.
class Peer {
 public:
  Peer(const std::string& key, const std::vector<std::string>& mode) {
    int to_peer[2];
    int from_peer[2];
    EXPECT_EQ(pipe2(to_peer, O_CLOEXEC), 0);
    EXPECT_EQ(pipe2(from_peer, O_CLOEXEC), 0);
    std::vector<std::string> args = {SMNET_PROTO_PEER, std::to_string(TestBusOptions().domain_id),
                                     testing::kConfigFile, key};
    args.insert(args.end(), mode.begin(), mode.end());
    std::vector<char*> argv;
    for (std::string& arg : args) argv.push_back(arg.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, to_peer[0], 0);
    posix_spawn_file_actions_adddup2(&actions, from_peer[1], 1);
    EXPECT_EQ(posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ), 0) << argv[0];
    posix_spawn_file_actions_destroy(&actions);
    close(to_peer[0]);
    close(from_peer[1]);
    stdin_fd_ = to_peer[1];
    stdout_fd_ = from_peer[0];
  }

  ~Peer() {
    if (stdin_fd_ >= 0) close(stdin_fd_);
    close(stdout_fd_);
    Kill();
  }

  // True once the peer has printed the line `line`; false when it exits or `timeout` passes first.
  bool WaitForLine(const std::string& line, milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (output_.find(line + "\n") == std::string::npos) {
      const auto left = std::chrono::duration_cast<milliseconds>(deadline - std::chrono::steady_clock::now());
      pollfd fd = {stdout_fd_, POLLIN, 0};
      if (left.count() <= 0 || poll(&fd, 1, static_cast<int>(left.count())) <= 0) return false;
      char buffer[256];
      const ssize_t n = read(stdout_fd_, buffer, sizeof(buffer));
      if (n <= 0) return false;
      output_.append(buffer, static_cast<size_t>(n));
    }
    return true;
  }

  // Closes the peer's standard input and waits for it to exit, deleting its writers as it goes.
  void Finish() {
    close(stdin_fd_);
    stdin_fd_ = -1;
    if (pid_ > 0) waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }

  // Ends the peer at once, as a crash would: it sends nothing more, not even the deletion of its writers.
  void Kill() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }

 private:
  pid_t pid_ = -1;
  int stdin_fd_ = -1;
  int stdout_fd_ = -1;
  std::string output_;
};

TEST(BusCrossProcessTest, FourMiBChunkArrivesIntact) {
  Bus bus(TestBusOptions());
  Reader<TourChunk> reader(bus);
  const std::string key = UniqueName("large");
  constexpr size_t kBytes = size_t{4} << 20;
  Peer peer(key, {"chunk", std::to_string(kBytes)});
  const std::vector<TourChunk> taken = reader.Take(seconds(20), 1);
  ASSERT_EQ(taken.size(), 1u);
  const TourChunk& chunk = taken[0];
  EXPECT_EQ(chunk.environment, key);
  ASSERT_EQ(chunk.payload.size(), kBytes);
  EXPECT_EQ(chunk.crc32, Crc32(chunk.payload.data(), chunk.payload.size()));
  size_t mismatches = 0;
  for (size_t i = 0; i < kBytes; ++i) mismatches += chunk.payload[i] != testing::PatternByte(i);
  EXPECT_EQ(mismatches, 0u);
}

TEST(BusCrossProcessTest, ASampleKeepsItsWriterPartitionsAfterTheWriterHasLeft) {
  Bus bus(TestBusOptions());
  Reader<TourChunk> reader(bus, {kEveryEnvironment});
  const std::string key = UniqueName("left");
  Peer peer(key, {"chunk", "4096", EnvironmentPartition(key)});
  ASSERT_TRUE(peer.WaitForLine("ready", seconds(20)));
  peer.Finish();
  // The writer's deletion reaches this reader a moment after the peer exits.
  const auto deadline = std::chrono::steady_clock::now() + seconds(5);
  while (reader.MatchedWriters() > 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  ASSERT_EQ(reader.MatchedWriters(), 0);
  const std::vector<Received<TourChunk>> taken = reader.TakeReceived(seconds(5), 1);
  ASSERT_EQ(taken.size(), 1u);
  EXPECT_EQ(taken[0].message.environment, key);
  EXPECT_EQ(taken[0].writer_partitions, Partitions{EnvironmentPartition(key)});
}

TEST(BusCrossProcessTest, LateReaderGetsTheLatestSampleOfEachOf50Instances) {
  const std::string key = UniqueName("late");
  Peer peer(key, {"state"});
  ASSERT_TRUE(peer.WaitForLine("ready", seconds(10)));
  Bus bus(TestBusOptions());
  Reader<TourStatus> reader(bus);
  std::map<std::string, std::vector<uint32_t>> versions_by_tour;
  size_t received = 0;
  const auto deadline = std::chrono::steady_clock::now() + seconds(10);
  while (received < 50 && std::chrono::steady_clock::now() < deadline) {
    for (const TourStatus& status : reader.Take(milliseconds(500), 256)) {
      if (status.environment != key) continue;
      versions_by_tour[status.tour].push_back(status.chunks_received);
      ++received;
    }
  }
  // A little longer, to see that no earlier version of any instance follows.
  for (const TourStatus& status : reader.Take(milliseconds(200), 256)) received += status.environment == key;
  EXPECT_EQ(received, 50u);
  ASSERT_EQ(versions_by_tour.size(), 50u);
  for (const auto& [tour, versions] : versions_by_tour) {
    EXPECT_EQ(versions, std::vector<uint32_t>{2}) << tour;
  }
}

TEST(BusCrossProcessTest, HealthWriterStopsCountingWithinItsLeaseOfACrash) {
  const std::string key = UniqueName("health");
  Peer peer(key, {"state"});
  ASSERT_TRUE(peer.WaitForLine("ready", seconds(10)));
  Bus bus(TestBusOptions());
  Reader<ServerHealth> reader(bus);
  ASSERT_TRUE(reader.WaitForWriters(1, seconds(5)));
  const std::vector<ServerHealth> taken = reader.Take(seconds(5));
  ASSERT_EQ(taken.size(), 1u);
  EXPECT_EQ(taken[0].server_id, key);
  peer.Kill();
  // The 5 s liveliness lease ends it; without it the 10 s participant lease of discovery would.
  const auto killed = std::chrono::steady_clock::now();
  while (reader.MatchedWriters() > 0 && std::chrono::steady_clock::now() - killed < seconds(8)) {
    std::this_thread::sleep_for(milliseconds(50));
  }
  EXPECT_EQ(reader.MatchedWriters(), 0) << "still counted 8 s after the crash";
}

}  // namespace
}  // namespace smnet::proto
