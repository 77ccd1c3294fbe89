// What the `smnet` command line prints: tables of change reports, query replies and server status, the
// status as JSON, and a progress display that draws bars on a terminal and logs lines otherwise.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "client/status_client.h"
#include "proto/messages.h"

namespace smnet::client {

// A title line, then one row per object: uid, label, state, before and after centres (metres, tour_b's
// frame), displacement length and confidence.
std::string FormatReport(const proto::ChangeReport& report);
// One row per object: uid, label, state, where it is (or was last seen), in which tour, where it was
// before, the tour that changed it and when.
std::string FormatLocations(const proto::ObjectQueryReply& reply);
// The alive servers with their health, then every tour's state.
std::string FormatSnapshot(const ServerSnapshot& snapshot);
// {"schema": "smnet.status", "version": 1, "alive_servers", "servers": [...], "tours": [smnet.tour_status]}.
std::string SnapshotToJson(const ServerSnapshot& snapshot);

// A progress bar on stderr when it is a terminal (redrawn at most 10 times a second, a new line for each
// label), else a log line whenever the label changes, every 5 s and when the fraction reaches 1.
class ProgressDisplay {
 public:
  explicit ProgressDisplay(bool terminal) : terminal_(terminal) {}
  ~ProgressDisplay() { End(); }
  ProgressDisplay(const ProgressDisplay&) = delete;
  ProgressDisplay& operator=(const ProgressDisplay&) = delete;

  // Shows `label`, `fraction` (0 to 1) as a bar when it is known, and `detail`.
  void Show(const std::string& label, std::optional<double> fraction, const std::string& detail);
  // Ends the bar's line, so what is printed next starts on a line of its own.
  void End();

 private:
  bool terminal_;
  bool drawn_ = false;
  std::string last_label_;
  bool completed_ = false;
  std::chrono::steady_clock::time_point last_shown_;
};

}  // namespace smnet::client
