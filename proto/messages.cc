#include "proto/messages.h"

#include <chrono>

namespace smnet::proto {

uint64_t NowNs() {
  const auto since_epoch = std::chrono::system_clock::now().time_since_epoch();
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(since_epoch).count());
}

const char* TourStateName(TourState state) {
  switch (state) {
    case TourState::kReceiving:
      return "receiving";
    case TourState::kQueued:
      return "queued";
    case TourState::kDetecting:
      return "detecting";
    case TourState::kMatching:
      return "matching";
    case TourState::kDone:
      return "done";
    case TourState::kFailed:
      return "failed";
    case TourState::kBusy:
      return "busy";
  }
  return "unknown";
}

}  // namespace smnet::proto
