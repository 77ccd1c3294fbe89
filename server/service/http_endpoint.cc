#include "server/service/http_endpoint.h"

#include <httplib.h>
#include <sys/socket.h>

#include <atomic>
#include <chrono>
#include <thread>

#include <spdlog/spdlog.h>

#include "common/error.h"

namespace smnet::service {

void HttpOptions::Check() const {
  if (address.empty()) throw OptionsError("HttpOptions.address must not be empty (127.0.0.1 serves loopback only)");
  CheckOptionRange("HttpOptions", "port", port, 0, 65535);
}

void ReadOptions(const OptionsNode& node, HttpOptions* options) {
  node.Get("address", &options->address);
  node.Get("port", &options->port);
}

struct HttpEndpoint::Impl {
  httplib::Server server;
  std::thread thread;
  // Set once listen_after_bind has returned.
  std::atomic<bool> done{false};
  int port = 0;
};

HttpEndpoint::HttpEndpoint(const HttpOptions& options, std::function<std::string()> metrics, std::function<bool()> healthy,
                           std::map<std::string, HttpHandler> routes)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  if (options.port == 0) throw OptionsError("HttpEndpoint: HttpOptions.port is 0, which serves no HTTP");
  httplib::Server& server = impl_->server;
  server.Get("/metrics", [metrics](const httplib::Request&, httplib::Response& response) {
    response.set_content(metrics(), "text/plain; version=0.0.4; charset=utf-8");
  });
  server.Get("/health", [healthy](const httplib::Request&, httplib::Response& response) {
    const bool ok = healthy();
    response.status = ok ? 200 : 503;
    response.set_content(ok ? "ok\n" : "unavailable\n", "text/plain; charset=utf-8");
  });
  for (auto& [path, handler] : routes) {
    // The path as a regular expression that matches only itself (httplib's patterns are regexes).
    std::string pattern;
    for (const char c : path) {
      if (std::string("\\^$.|?*+()[]{}").find(c) != std::string::npos) pattern += '\\';
      pattern += c;
    }
    server.Get(pattern, [handler = std::move(handler)](const httplib::Request& request, httplib::Response& response) {
      std::map<std::string, std::string> query;
      for (const auto& [key, value] : request.params) query.emplace(key, value);
      const HttpReply reply = handler(query);
      response.status = reply.status;
      response.set_content(reply.body, reply.content_type.c_str());
    });
  }
  // A handler that throws answers 500 rather than ending the server.
  server.set_exception_handler([](const httplib::Request& request, httplib::Response& response, std::exception_ptr error) {
    std::string what = "unknown error";
    try {
      std::rethrow_exception(error);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    spdlog::error("http {} {}: {}", request.method, request.path, what);
    response.status = 500;
    response.set_content("internal error\n", "text/plain; charset=utf-8");
  });
  // SO_REUSEADDR but not httplib's default SO_REUSEPORT, so that a port another process serves is an error
  // here instead of two servers sharing it.
  server.set_socket_options([](int socket) {
    const int yes = 1;
    ::setsockopt(socket, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  // Reads stay short: nothing smnet serves takes a body.
  server.set_payload_max_length(4096);
  server.set_read_timeout(5, 0);
  if (!server.bind_to_port(options.address.c_str(), options.port)) {
    throw Error("cannot serve HTTP on " + options.address + ":" + std::to_string(options.port) +
                " (in use, or not an address of this host)");
  }
  impl_->port = options.port;
  impl_->thread = std::thread([this] {
    impl_->server.listen_after_bind();
    impl_->done = true;
  });
  spdlog::info("serving /metrics and /health on http://{}:{}", options.address, options.port);
}

HttpEndpoint::~HttpEndpoint() {
  // stop() does nothing before the thread has started listening, so it is repeated until the thread is out.
  while (impl_->thread.joinable() && !impl_->done) {
    impl_->server.stop();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (impl_->thread.joinable()) impl_->thread.join();
}

int HttpEndpoint::port() const { return impl_->port; }

}  // namespace smnet::service
