#include "proto/partitions.h"

#include <algorithm>

namespace smnet::proto {

std::string EnvironmentPartition(const std::string& environment) { return "env." + environment; }

std::string ClientPartition(const std::string& client) { return "client." + client; }

bool HasPartition(const Partitions& writer_partitions, const std::string& partition) {
  return std::find(writer_partitions.begin(), writer_partitions.end(), partition) != writer_partitions.end();
}

std::string DescribePartitions(const Partitions& partitions) {
  if (partitions.empty()) return "[the default partition]";
  std::string text = "[";
  for (size_t i = 0; i < partitions.size(); ++i) text += (i > 0 ? ", " : "") + partitions[i];
  return text + "]";
}

}  // namespace smnet::proto
