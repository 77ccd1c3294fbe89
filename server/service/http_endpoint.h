// The server's HTTP endpoint for monitoring (docs/server.md, "Metrics"): GET /metrics in the Prometheus
// text format and GET /health for load balancers and container health checks; other requests get 404 or 400.
// cpp-httplib behind a pimpl.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>

#include "common/options.h"

namespace smnet::service {

struct HttpOptions {
  // Address to bind: loopback by default, so that only the host can read the metrics (they name
  // environments); "0.0.0.0" serves every interface.
  std::string address = "127.0.0.1";
  // TCP port, 1 to 65535; 0 serves no HTTP at all (the default: smnet speaks DDS).
  int port = 0;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};
void ReadOptions(const OptionsNode& node, HttpOptions* options);

// The answer to a GET.
struct HttpReply {
  int status = 200;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
};
// Answers a GET from its query parameters (name to value); an exception it throws is a 500.
using HttpHandler = std::function<HttpReply(const std::map<std::string, std::string>& query)>;

class HttpEndpoint {
 public:
  // Binds options.address:port and serves on a thread of its own: /metrics answers metrics() as
  // text/plain; version=0.0.4, /health answers 200 "ok" while healthy() holds and 503 otherwise, and each
  // path of `routes` (exact paths) its handler. Throws OptionsError for bad options (port 0 included),
  // Error naming the address and port when it cannot bind.
  HttpEndpoint(const HttpOptions& options, std::function<std::string()> metrics, std::function<bool()> healthy,
               std::map<std::string, HttpHandler> routes = {});
  // Stops serving and joins the thread.
  ~HttpEndpoint();
  HttpEndpoint(const HttpEndpoint&) = delete;
  HttpEndpoint& operator=(const HttpEndpoint&) = delete;

  // The port it serves on.
  int port() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace smnet::service
