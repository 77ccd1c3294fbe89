// This process's memory as Linux reports it in /proc/self, for the benchmarks' memory counters.
#pragma once

#include <fstream>
#include <string>

namespace smnet::bench {

// The value of one "Key:  N kB" line of /proc/self/status, bytes; 0 when the key is missing.
inline double ProcessStatusBytes(const std::string& key) {
  std::ifstream status("/proc/self/status");
  std::string name;
  while (status >> name) {
    if (name == key + ":") {
      double kib = 0;
      status >> kib;
      return kib * 1024.0;
    }
    status.ignore(1 << 20, '\n');
  }
  return 0.0;
}

// Resident set size now, bytes.
inline double ResidentBytes() { return ProcessStatusBytes("VmRSS"); }

// The largest resident set size since the last ResetPeakResident (or the start), bytes.
inline double PeakResidentBytes() { return ProcessStatusBytes("VmHWM"); }

// Sets the peak resident size back to the current one (Linux 4.0+: "5" to /proc/self/clear_refs).
inline void ResetPeakResident() { std::ofstream("/proc/self/clear_refs") << "5"; }

}  // namespace smnet::bench
