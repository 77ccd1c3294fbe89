#include "server/service/metrics.h"

#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <utility>

namespace smnet::service {
namespace {

using Clock = std::chrono::steady_clock;

// Upper bounds of the latency buckets, seconds: from a small chunk's intake to a long detection.
constexpr std::array<double, 14> kBuckets = {0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 300};

struct Histogram {
  std::array<uint64_t, kBuckets.size()> counts{};  // per bucket, not cumulative
  uint64_t count = 0;
  double sum = 0.0;

  void Observe(double seconds) {
    for (size_t i = 0; i < kBuckets.size(); ++i) {
      if (seconds <= kBuckets[i]) {
        ++counts[i];
        break;
      }
    }
    ++count;
    sum += seconds;
  }
};

// A label value with \, " and newline escaped, as the exposition format requires.
std::string Escape(const std::string& value) {
  std::string out;
  for (const char c : value) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

std::string Number(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.9g", value);
  return text;
}

// The resident set size from /proc/self/statm (its second field, in pages); 0 where it cannot be read.
double ResidentBytes() {
  std::ifstream statm("/proc/self/statm");
  long size = 0, resident = 0;
  if (!(statm >> size >> resident)) return 0.0;
  return static_cast<double>(resident) * static_cast<double>(::sysconf(_SC_PAGESIZE));
}

void Header(std::string* out, const char* name, const char* type, const char* help) {
  *out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n";
}

}  // namespace

struct ServiceMetrics::Impl {
  mutable std::mutex mutex;
  uint64_t chunks = 0;
  uint64_t bytes = 0;
  std::map<std::string, uint64_t> tours;        // by final state name
  std::map<std::string, Histogram> stages;      // by stage name
  // Each tour in progress: its last state and when it entered it.
  std::map<std::pair<std::string, std::string>, std::pair<proto::TourState, Clock::time_point>> current;
};

ServiceMetrics::ServiceMetrics() : impl_(std::make_unique<Impl>()) {
  for (const char* stage : {"decode", "queue", "detect", "match"}) impl_->stages[stage];
  for (const char* state : {"done", "failed", "busy"}) impl_->tours[state] = 0;
}
ServiceMetrics::~ServiceMetrics() = default;

void ServiceMetrics::ObserveChunk(size_t payload_bytes, double seconds) {
  std::lock_guard<std::mutex> guard(impl_->mutex);
  ++impl_->chunks;
  impl_->bytes += payload_bytes;
  impl_->stages["decode"].Observe(seconds);
}

void ServiceMetrics::ObserveStatus(const proto::TourStatus& status) {
  using proto::TourState;
  const Clock::time_point now = Clock::now();
  std::lock_guard<std::mutex> guard(impl_->mutex);
  const auto key = std::make_pair(status.environment, status.tour);
  const auto found = impl_->current.find(key);
  if (found != impl_->current.end() && found->second.first == status.state) return;  // progress within a state
  if (found != impl_->current.end()) {
    const auto [previous, since] = found->second;
    const double seconds = std::chrono::duration<double>(now - since).count();
    if (previous == TourState::kQueued && status.state == TourState::kDetecting) impl_->stages["queue"].Observe(seconds);
    if (previous == TourState::kDetecting && status.state == TourState::kMatching) impl_->stages["detect"].Observe(seconds);
    if (previous == TourState::kMatching && status.state == TourState::kDone) impl_->stages["match"].Observe(seconds);
  }
  if (proto::IsFinal(status.state)) {
    ++impl_->tours[proto::TourStateName(status.state)];
    if (found != impl_->current.end()) impl_->current.erase(found);
    return;
  }
  impl_->current[key] = {status.state, now};
}

std::string ServiceMetrics::Exposition(const proto::ServerHealth& health) const {
  std::string out;
  Header(&out, "smnet_build_info", "gauge", "The server's version.");
  out += "smnet_build_info{version=\"" + Escape(health.version) + "\"} 1\n";
  Header(&out, "smnet_model_info", "gauge", "One sample per loaded model (name version).");
  for (const std::string& model : health.models) out += "smnet_model_info{model=\"" + Escape(model) + "\"} 1\n";
  Header(&out, "smnet_start_time_seconds", "gauge", "When the server started, Unix time in seconds.");
  char start[32];
  std::snprintf(start, sizeof(start), "%.3f", static_cast<double>(health.started_ns) * 1e-9);
  out += std::string("smnet_start_time_seconds ") + start + "\n";
  Header(&out, "smnet_resident_memory_bytes", "gauge", "Resident set size of the server process, bytes.");
  out += "smnet_resident_memory_bytes " + Number(ResidentBytes()) + "\n";
  Header(&out, "smnet_environments", "gauge", "Environments the server holds.");
  out += "smnet_environments " + std::to_string(health.environments.size()) + "\n";
  Header(&out, "smnet_queue_depth", "gauge", "Committed tours waiting or in progress.");
  out += "smnet_queue_depth " + std::to_string(health.queue_depth) + "\n";
  Header(&out, "smnet_queue_capacity", "gauge", "Committed tours beyond which a commit is refused as busy.");
  out += "smnet_queue_capacity " + std::to_string(health.queue_capacity) + "\n";

  std::lock_guard<std::mutex> guard(impl_->mutex);
  Header(&out, "smnet_upload_chunks_total", "counter", "Tour chunks received.");
  out += "smnet_upload_chunks_total " + std::to_string(impl_->chunks) + "\n";
  Header(&out, "smnet_upload_bytes_total", "counter", "Payload bytes of the tour chunks received.");
  out += "smnet_upload_bytes_total " + std::to_string(impl_->bytes) + "\n";
  Header(&out, "smnet_tours_total", "counter", "Tours that reached a final state, by state.");
  for (const auto& [state, count] : impl_->tours) out += "smnet_tours_total{state=\"" + state + "\"} " + std::to_string(count) + "\n";
  Header(&out, "smnet_stage_seconds", "histogram",
         "Seconds per stage: decode (a chunk's intake), queue, detect and match (a tour's time in each state).");
  for (const auto& [stage, histogram] : impl_->stages) {
    uint64_t cumulative = 0;
    for (size_t i = 0; i < kBuckets.size(); ++i) {
      cumulative += histogram.counts[i];
      out += "smnet_stage_seconds_bucket{stage=\"" + stage + "\",le=\"" + Number(kBuckets[i]) + "\"} " + std::to_string(cumulative) + "\n";
    }
    out += "smnet_stage_seconds_bucket{stage=\"" + stage + "\",le=\"+Inf\"} " + std::to_string(histogram.count) + "\n";
    out += "smnet_stage_seconds_sum{stage=\"" + stage + "\"} " + Number(histogram.sum) + "\n";
    out += "smnet_stage_seconds_count{stage=\"" + stage + "\"} " + std::to_string(histogram.count) + "\n";
  }
  return out;
}

}  // namespace smnet::service
