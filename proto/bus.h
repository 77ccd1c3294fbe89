// A thin RAII layer over Cyclone DDS: a participant on one domain, and a typed writer and reader per
// message of proto/messages.h. Each message type has one topic and one QoS (proto/topics.h), and each
// writer and reader its partitions (proto/partitions.h); the DDS types and calls stay in proto/*.cc behind
// a pimpl, so this header includes no DDS header.
#pragma once

#include <chrono>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "common/options.h"
#include "proto/messages.h"
#include "proto/partitions.h"

namespace smnet::proto {

struct BusOptions {
  // DDS domain id, 0 to 229.
  int domain_id = 0;
  // Cyclone DDS XML configuration file (configs/cyclonedds.xml); empty: CYCLONEDDS_URI or Cyclone's
  // defaults.
  std::string config_file;
  // How long a reliable write may block waiting for readers to make room before it fails, seconds.
  // Multi-MiB samples need seconds (the 100 ms default times out).
  double max_blocking_s = 10.0;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};
void ReadOptions(const OptionsNode& node, BusOptions* options);

// One DDS participant. Writers and readers made from it must not outlive it. Buses of one process on
// the same domain share that domain, so they must name the same config_file.
class Bus {
 public:
  // Throws Error naming the domain and the configuration file when Cyclone DDS cannot start (an
  // InputError when the file cannot be read).
  explicit Bus(const BusOptions& options);
  ~Bus();
  Bus(const Bus&) = delete;
  Bus& operator=(const Bus&) = delete;

  const BusOptions& options() const;

  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// Publishes messages of type M (one of proto/messages.h) on M's topic, in `partitions` (a publisher of its
// own). One thread at a time may use a Writer; different Writers and Readers may be used from different
// threads.
template <typename M>
class Writer {
 public:
  // Throws Error naming the topic and partitions when DDS refuses them ("Not Allowed By Security" when
  // this participant's permissions do not grant them).
  explicit Writer(Bus& bus, const Partitions& partitions = {});
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Sends `message`; throws Error when DDS refuses it (for example a reliable write that timed out
  // after BusOptions::max_blocking_s).
  void Write(const M& message);
  // Readers of this topic discovered so far.
  int MatchedReaders() const;
  // Waits until at least `count` readers are matched; false on timeout.
  bool WaitForReaders(int count, std::chrono::milliseconds timeout) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A received message and the partitions its writer was created with. Under DDS Security a writer's
// partitions are ones its participant's signed permissions grant it, so they say who may have sent it.
template <typename M>
struct Received {
  M message;
  Partitions writer_partitions;
};

// Receives messages of type M on M's topic, from writers in `partitions` (a subscriber of its own;
// patterns such as "env.*" match every partition they fit). One thread at a time may use a Reader.
template <typename M>
class Reader {
 public:
  // Throws Error naming the topic and partitions when DDS refuses them.
  explicit Reader(Bus& bus, const Partitions& partitions = {});
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  // Takes up to `max_samples` received messages, waiting up to `timeout` for the first one; empty on
  // timeout.
  std::vector<M> Take(std::chrono::milliseconds timeout, size_t max_samples = 64);
  // Take, with each message's writer partitions, noted when the writer matched (so a writer that has
  // left since still vouches for the samples it sent; only the 4096 most recent writers are kept).
  std::vector<Received<M>> TakeReceived(std::chrono::milliseconds timeout, size_t max_samples = 64);
  // Writers of this topic discovered so far (alive ones: a writer whose liveliness lapsed is not counted).
  int MatchedWriters() const;
  // Waits until at least `count` writers are matched; false on timeout.
  bool WaitForWriters(int count, std::chrono::milliseconds timeout) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace smnet::proto
