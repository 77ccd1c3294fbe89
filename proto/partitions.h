// The DDS partitions that separate smnet's traffic (docs/protocol.md, "Partitions"), so that DDS Security's
// access control can grant each client its own environments (deploy/make_pki.sh):
//
//   partition        topics                                   written by        read by
//   env.<E>          TourChunk, TourCommit                    clients of E      the server ("env.*")
//   env.<E>          TourStatus, ChangeReport                 the server        clients of E
//   env.<E> and      ObjectQuery (both partitions at once)    client C of E     the server ("env.*")
//     client.<C>
//   client.<C>       ObjectQueryReply                         the server        client C
//   (default "")     ServerHealth                             the server        everyone
//
// Environment and client names are IsValidName names, so they hold no partition wildcard ('*', '?', '[').
#pragma once

#include <string>
#include <vector>

namespace smnet::proto {

// A partition list as a writer or reader is created with; empty: DDS's default partition "".
using Partitions = std::vector<std::string>;

// "env.<environment>".
std::string EnvironmentPartition(const std::string& environment);
// "client.<client>".
std::string ClientPartition(const std::string& client);
// The pattern the server reads every environment's uploads and queries with.
inline constexpr const char* kEveryEnvironment = "env.*";

// True when `partition` is one of `writer_partitions` exactly (a pattern in them does not count: only the
// server may write with one, and it writes no upload).
bool HasPartition(const Partitions& writer_partitions, const std::string& partition);
// "[env.a, client.c]", or "[the default partition]", for log lines.
std::string DescribePartitions(const Partitions& partitions);

}  // namespace smnet::proto
