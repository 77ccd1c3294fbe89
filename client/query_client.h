// Asking the server about an environment's objects (docs/protocol.md, "Queries"): where an object of a
// label or uid is and was, and what changed since a tour. Each query carries this client's name and an
// increasing correlation id; a background thread matches the replies, which every client receives, to
// the queries waiting for them.
#pragma once

#include <chrono>
#include <cstdint>
#include <future>
#include <memory>
#include <string>

#include "common/options.h"
#include "proto/bus.h"
#include "proto/messages.h"

namespace smnet::client {

struct QueryClientOptions {
  // This client's name in queries, unique among the deployment's clients; empty: "smnet-<host>-<pid>-<n>".
  // Replies come in its partition "client.<client_id>"; under DDS Security it must be the name the
  // client's permissions were made for (deploy/make_pki.sh).
  std::string client_id;
  // How long the constructor waits for a live server, and the first query of each environment for the
  // server's query reader, seconds.
  double server_timeout_s = 10.0;
  // A query without a reply after this long is sent again (same correlation id), seconds: replies are
  // not kept for readers that join late, so one written before the server's writer matched this client
  // would be lost.
  double resend_interval_s = 1.0;

  // Throws OptionsError naming the field that is out of range or not a valid name.
  void Check() const;
};
void ReadOptions(const OptionsNode& node, QueryClientOptions* options);

// The three kinds of query; `environment` and the argument must be valid (they are checked by the server).
proto::ObjectQuery LabelQuery(const std::string& environment, const std::string& label);
proto::ObjectQuery UidQuery(const std::string& environment, uint64_t uid);
proto::ObjectQuery ChangesSinceQuery(const std::string& environment, const std::string& since_tour);

class QueryClient {
 public:
  // Makes the writer, the reader and the reply thread and waits for the server; throws Error "no smnet
  // server on DDS domain N (...) answered within T s" when none answers. The bus must outlive the client.
  QueryClient(proto::Bus& bus, const QueryClientOptions& options = {});
  // Stops the thread; queries still waiting fail with an Error.
  ~QueryClient();
  QueryClient(const QueryClient&) = delete;
  QueryClient& operator=(const QueryClient&) = delete;

  // Sends `query` with this client's id and the next correlation id and waits up to `timeout` for its
  // reply. A reply with ok == false (unknown environment, uid or label) is returned as it is; throws Error
  // naming the bus when no reply comes in time.
  proto::ObjectQueryReply Query(proto::ObjectQuery query, std::chrono::milliseconds timeout);
  // As Query without blocking: the future holds the reply, or the Error when none came within `timeout`.
  // Safe to call from several threads.
  std::future<proto::ObjectQueryReply> QueryAsync(proto::ObjectQuery query, std::chrono::milliseconds timeout);

  const std::string& client_id() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace smnet::client
