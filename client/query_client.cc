#include "client/query_client.h"

#include <unistd.h>

#include <atomic>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "client/bus_errors.h"
#include "common/error.h"
#include "common/ids.h"

namespace smnet::client {
namespace {

using Clock = std::chrono::steady_clock;

Clock::duration Seconds(double seconds) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

// "smnet-<host>-<pid>-<n>", with characters a name may not hold replaced and the host cut to fit 64.
std::string DefaultClientId() {
  static std::atomic<int> instances{0};
  char host[256] = {};
  if (gethostname(host, sizeof(host) - 1) != 0) host[0] = '\0';
  std::string name(host);
  for (char& c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '-' || c == '.';
    if (!ok) c = '-';
  }
  const std::string suffix = "-" + std::to_string(getpid()) + "-" + std::to_string(++instances);
  const size_t room = 64 - 6 - suffix.size();
  if (name.size() > room) name.resize(room);
  return "smnet-" + (name.empty() ? std::string("host") : name) + suffix;
}

std::string Describe(const proto::ObjectQuery& query) {
  switch (query.kind) {
    case proto::QueryKind::kLabel:
      return "label '" + query.label + "' in " + query.environment;
    case proto::QueryKind::kUid:
      return "uid " + std::to_string(query.uid) + " in " + query.environment;
    case proto::QueryKind::kChangesSince:
      return "changes since tour '" + query.since_tour + "' in " + query.environment;
  }
  return query.environment;
}

}  // namespace

void QueryClientOptions::Check() const {
  if (!client_id.empty() && !IsValidName(client_id)) {
    throw OptionsError("QueryClientOptions.client_id = '" + client_id +
                       "': must be empty or 1-64 characters of [A-Za-z0-9_.-], not starting with '.'");
  }
  CheckOptionRange("QueryClientOptions", "server_timeout_s", server_timeout_s, 0.001, 3600.0);
  CheckOptionRange("QueryClientOptions", "resend_interval_s", resend_interval_s, 0.001, 3600.0);
}

void ReadOptions(const OptionsNode& node, QueryClientOptions* options) {
  node.Get("client_id", &options->client_id);
  node.Get("server_timeout_s", &options->server_timeout_s);
  node.Get("resend_interval_s", &options->resend_interval_s);
}

proto::ObjectQuery LabelQuery(const std::string& environment, const std::string& label) {
  proto::ObjectQuery query;
  query.environment = environment;
  query.kind = proto::QueryKind::kLabel;
  query.label = label;
  return query;
}

proto::ObjectQuery UidQuery(const std::string& environment, uint64_t uid) {
  proto::ObjectQuery query;
  query.environment = environment;
  query.kind = proto::QueryKind::kUid;
  query.uid = uid;
  return query;
}

proto::ObjectQuery ChangesSinceQuery(const std::string& environment, const std::string& since_tour) {
  proto::ObjectQuery query;
  query.environment = environment;
  query.kind = proto::QueryKind::kChangesSince;
  query.since_tour = since_tour;
  return query;
}

struct QueryClient::Impl {
  // A query waiting for its reply.
  struct Waiting {
    proto::ObjectQuery query;
    std::promise<proto::ObjectQueryReply> promise;
    Clock::time_point deadline;
    Clock::time_point resend_at;
    double timeout_s = 0.0;
  };

  Impl(proto::Bus& b, const QueryClientOptions& o)
      : bus(b),
        options(o),
        client_id(o.client_id.empty() ? DefaultClientId() : o.client_id),
        reader(b, {proto::ClientPartition(client_id)}),
        health(b) {}

  // Writes `query` with the writer of its environment, in that environment's and this client's
  // partitions (proto/partitions.h); a new writer first waits up to server_timeout_s for the server.
  void Write(const proto::ObjectQuery& query) {
    std::lock_guard<std::mutex> guard(writer_mutex);
    auto found = writers.find(query.environment);
    if (found == writers.end()) {
      CheckName(query.environment, "environment");
      auto writer = std::make_unique<proto::Writer<proto::ObjectQuery>>(
          bus, proto::Partitions{proto::EnvironmentPartition(query.environment), proto::ClientPartition(client_id)});
      if (!writer->WaitForReaders(1, std::chrono::ceil<std::chrono::milliseconds>(Seconds(options.server_timeout_s)))) {
        throw NoServerError(bus.options(), options.server_timeout_s);
      }
      found = writers.emplace(query.environment, std::move(writer)).first;
    }
    found->second->Write(query);
  }

  // Takes replies, fulfils the waiting queries they answer, re-sends unanswered ones and fails expired ones.
  void Run() {
    while (!stop) {
      for (proto::ObjectQueryReply& reply : reader.Take(std::chrono::milliseconds(50), 64)) {
        if (reply.client != client_id) continue;
        std::lock_guard<std::mutex> guard(mutex);
        const auto found = waiting.find(reply.correlation_id);
        if (found == waiting.end()) continue;  // a duplicate of an answered query, or one that expired
        found->second.promise.set_value(std::move(reply));
        waiting.erase(found);
      }
      std::vector<proto::ObjectQuery> resend;
      {
        std::lock_guard<std::mutex> guard(mutex);
        const Clock::time_point now = Clock::now();
        for (auto it = waiting.begin(); it != waiting.end();) {
          Waiting& w = it->second;
          if (now >= w.deadline) {
            w.promise.set_exception(std::make_exception_ptr(
                Error("no reply from the smnet server on " + DescribeBus(bus.options()) + " within " +
                      FormatSeconds(w.timeout_s) + " to the query of " + Describe(w.query))));
            it = waiting.erase(it);
            continue;
          }
          if (now >= w.resend_at) {
            w.resend_at = now + Seconds(options.resend_interval_s);
            resend.push_back(w.query);
          }
          ++it;
        }
      }
      for (const proto::ObjectQuery& query : resend) {
        try {
          Write(query);
        } catch (const Error&) {
          // The deadline fails the query if no write gets through.
        }
      }
    }
  }

  std::future<proto::ObjectQueryReply> Send(proto::ObjectQuery query, std::chrono::milliseconds timeout) {
    query.client = client_id;
    Waiting w;
    std::future<proto::ObjectQueryReply> future = w.promise.get_future();
    {
      std::lock_guard<std::mutex> guard(mutex);
      query.correlation_id = ++last_correlation_id;
      const Clock::time_point now = Clock::now();
      w.query = query;
      w.deadline = now + timeout;
      w.resend_at = now + Seconds(options.resend_interval_s);
      w.timeout_s = std::chrono::duration<double>(timeout).count();
      waiting.emplace(query.correlation_id, std::move(w));
    }
    try {
      Write(query);
    } catch (...) {
      std::lock_guard<std::mutex> guard(mutex);
      waiting.erase(query.correlation_id);
      throw;
    }
    return future;
  }

  proto::Bus& bus;
  const QueryClientOptions options;
  const std::string client_id;
  std::mutex writer_mutex;
  std::map<std::string, std::unique_ptr<proto::Writer<proto::ObjectQuery>>> writers;  // By environment.
  proto::Reader<proto::ObjectQueryReply> reader;
  proto::Reader<proto::ServerHealth> health;
  std::mutex mutex;
  uint64_t last_correlation_id = 0;
  std::map<uint64_t, Waiting> waiting;
  std::atomic<bool> stop{false};
  std::thread thread;
};

QueryClient::QueryClient(proto::Bus& bus, const QueryClientOptions& options) {
  options.Check();
  impl_ = std::make_unique<Impl>(bus, options);
  const Clock::time_point deadline = Clock::now() + Seconds(options.server_timeout_s);
  const auto left = [&] {
    return std::max(std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now()), std::chrono::milliseconds(0));
  };
  // The server's reply writer for this client appears at its first query; a live server is one whose
  // health writer is alive.
  if (!impl_->health.WaitForWriters(1, left())) throw NoServerError(bus.options(), options.server_timeout_s);
  impl_->thread = std::thread([this] { impl_->Run(); });
}

QueryClient::~QueryClient() {
  impl_->stop = true;
  impl_->thread.join();
  for (auto& [id, w] : impl_->waiting) {
    w.promise.set_exception(std::make_exception_ptr(Error("the query of " + Describe(w.query) +
                                                          " was abandoned: its QueryClient was destroyed")));
  }
}

proto::ObjectQueryReply QueryClient::Query(proto::ObjectQuery query, std::chrono::milliseconds timeout) {
  return QueryAsync(std::move(query), timeout).get();
}

std::future<proto::ObjectQueryReply> QueryClient::QueryAsync(proto::ObjectQuery query,
                                                             std::chrono::milliseconds timeout) {
  return impl_->Send(std::move(query), timeout);
}

const std::string& QueryClient::client_id() const { return impl_->client_id; }

}  // namespace smnet::client
