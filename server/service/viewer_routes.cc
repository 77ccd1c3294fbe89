#include "server/service/viewer_routes.h"

#include <algorithm>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/file_io.h"
#include "common/ids.h"
#include "common/json_reader.h"
#include "common/object_state.h"
#include "proto/message_json.h"
#include "server/service/tour_store.h"

namespace smnet::service {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Query = std::map<std::string, std::string>;

HttpReply Json(const json& value, int status = 200) { return HttpReply{status, "application/json", value.dump()}; }
HttpReply Problem(int status, const std::string& message) { return Json(json{{"error", message}}, status); }

// The environment named by ?env=, or the reply that refuses the request.
struct EnvParameter {
  std::string name;
  std::optional<HttpReply> refusal;
};

EnvParameter ReadEnv(const Query& query, const Service& service) {
  const auto found = query.find("env");
  if (found == query.end()) return {"", Problem(400, "missing parameter env")};
  if (!IsValidName(found->second)) return {"", Problem(400, "env '" + found->second + "' is not a valid environment name")};
  const std::vector<std::string> known = service.Health().environments;
  if (std::find(known.begin(), known.end(), found->second) == known.end()) {
    return {"", Problem(404, "unknown environment '" + found->second + "'")};
  }
  return {found->second, std::nullopt};
}

std::optional<proto::ChangeReport> LatestReport(const Service& service, const std::string& env) {
  for (const proto::ChangeReport& report : service.LatestReports()) {
    if (report.environment == env) return report;
  }
  return std::nullopt;
}

json QueryReplyJson(const proto::ObjectQueryReply& reply) {
  json objects = json::array();
  for (const proto::ObjectLocation& o : reply.objects) {
    json object{{"uid", o.uid},       {"label", o.label},         {"state", ObjectStateName(o.state)},
                {"present", o.present}, {"now", BoxToJsonValue(o.now)},   {"now_tour", o.now_tour},
                {"changed_tour", o.changed_tour}};
    if (o.has_was) {
      object["was"] = BoxToJsonValue(o.was);
      object["was_tour"] = o.was_tour;
    }
    objects.push_back(std::move(object));
  }
  return json{{"ok", reply.ok}, {"error", reply.error}, {"objects", objects}};
}

// The viewer's static files, read once: a missing one is an error at start, not a blank page later.
struct StaticFile {
  std::string path;
  std::string content_type;
};

}  // namespace

void ViewerOptions::Check() const {
  if (viewer_dir.empty()) throw OptionsError("ViewerOptions.viewer_dir must not be empty");
  CheckOptionRange("ViewerOptions", "max_points", max_points, 1000, 20'000'000);
  CheckOptionRange("ViewerOptions", "cached_environments", cached_environments, 1, 1024);
}

void ReadOptions(const OptionsNode& node, ViewerOptions* options) {
  node.Get("enabled", &options->enabled);
  node.Get("viewer_dir", &options->viewer_dir);
  node.Get("max_points", &options->max_points);
  node.Get("cached_environments", &options->cached_environments);
}

std::map<std::string, HttpHandler> ViewerRoutes(const Service& service, const std::string& data_dir,
                                                const ViewerOptions& options, ViewerPoints* points) {
  options.Check();
  std::map<std::string, HttpHandler> routes;
  // JavaScript goes as "application/javascript; charset=utf-8", a type cpp-httplib does not compress: it
  // compresses text/* with Brotli's slowest setting, which took 1 s of the page's first 2.6 s for three.js.
  const std::string js = "application/javascript; charset=utf-8";
  const std::map<std::string, StaticFile> files = {
      {"/", {"index.html", "text/html; charset=utf-8"}},
      {"/viewer.js", {"viewer.js", js}},
      {"/three.module.js", {"node_modules/three/build/three.module.js", js}},
      {"/three.core.js", {"node_modules/three/build/three.core.js", js}},
      {"/OrbitControls.js", {"node_modules/three/examples/jsm/controls/OrbitControls.js", js}},
  };
  for (const auto& [route, file] : files) {
    const fs::path path = fs::path(options.viewer_dir) / file.path;
    std::error_code error;
    if (!fs::is_regular_file(path, error)) {
      throw InputError(path.string() + ": missing, so the viewer cannot be served (scripts/install-deps.sh installs "
                       "three.js into viewer/node_modules with npm)");
    }
    const HttpReply reply{200, file.content_type, ReadFileToString(path.string())};
    routes[route] = [reply](const Query&) { return reply; };
  }
  // Browsers ask for it; the page has none.
  routes["/favicon.ico"] = [](const Query&) { return HttpReply{204, "image/x-icon", ""}; };
  routes["/api/environments"] = [&service](const Query&) {
    return Json(json{{"environments", service.Health().environments}});
  };
  routes["/api/report"] = [&service](const Query& query) {
    const EnvParameter env = ReadEnv(query, service);
    if (env.refusal) return *env.refusal;
    const std::optional<proto::ChangeReport> report = LatestReport(service, env.name);
    if (!report) return Problem(404, "environment '" + env.name + "' has no change report yet");
    return HttpReply{200, "application/json", proto::ChangeReportToJson(*report, -1)};
  };
  routes["/api/tours"] = [&service, store = std::make_shared<TourStore>(data_dir)](const Query& query) {
    const EnvParameter env = ReadEnv(query, service);
    if (env.refusal) return *env.refusal;
    std::map<std::string, proto::TourStatus> statuses;
    for (const proto::TourStatus& status : service.Statuses()) {
      if (status.environment == env.name) statuses[status.tour] = status;
    }
    // In the order the service processes them.
    std::vector<std::pair<int64_t, json>> tours;
    for (const StoredTour& stored : store->Scan()) {
      if (stored.env.str() != env.name || !stored.commit) continue;
      const auto status = statuses.find(stored.tour.str());
      tours.emplace_back(stored.commit->order,
                         json{{"tour", stored.tour.str()},
                              {"order", stored.commit->order},
                              {"committed_ns", stored.commit->committed_ns},
                              {"state", status != statuses.end() ? proto::TourStateName(status->second.state) : "unknown"},
                              {"reason", status != statuses.end() ? status->second.reason : ""}});
    }
    std::sort(tours.begin(), tours.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    json list = json::array();
    for (auto& [order, tour] : tours) list.push_back(std::move(tour));
    return Json(json{{"tours", list}});
  };
  routes["/api/query"] = [&service](const Query& query) {
    const EnvParameter env = ReadEnv(query, service);
    if (env.refusal) return *env.refusal;
    const auto label = query.find("label");
    if (label == query.end() || label->second.empty()) return Problem(400, "missing parameter label");
    proto::ObjectQuery object_query;
    object_query.client = "viewer";
    object_query.environment = env.name;
    object_query.kind = proto::QueryKind::kLabel;
    object_query.label = label->second;
    return Json(QueryReplyJson(service.OnQuery(object_query)));
  };
  routes["/api/points"] = [&service, points](const Query& query) {
    const EnvParameter env = ReadEnv(query, service);
    if (env.refusal) return *env.refusal;
    const std::optional<proto::ChangeReport> report = LatestReport(service, env.name);
    if (!report) return Problem(404, "environment '" + env.name + "' has no processed tour yet");
    return points->Get(*report);
  };
  return routes;
}

}  // namespace smnet::service
