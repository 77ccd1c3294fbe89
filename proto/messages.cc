#include "proto/messages.h"

#include <chrono>
#include <cstdio>

namespace smnet::proto {

uint64_t NowNs() {
  const auto since_epoch = std::chrono::system_clock::now().time_since_epoch();
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(since_epoch).count());
}

std::string UploadIdText(uint64_t upload) {
  char text[24];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(upload));
  return text;
}

std::string RefusalPrefix(uint64_t upload) { return "refused upload " + UploadIdText(upload) + ": "; }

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
