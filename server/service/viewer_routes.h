// The change viewer's HTTP routes (docs/server.md, "Viewer"): the page and its scripts from viewer/, and a
// read-only JSON and binary API over what the service holds. All GET; boxes and points are in the frame of
// the environment's latest tour (tour_b of its latest report), metres, z up.
//
//   path                          answer
//   /                             viewer/index.html
//   /viewer.js                    viewer/viewer.js
//   /three.module.js              three.js (npm: viewer/node_modules/three/build/three.module.js), and the
//   /three.core.js, /OrbitControls.js  two modules it and the page import
//   /api/environments             {"environments": [names]}
//   /api/report?env=E             E's latest change report (proto/message_json.h), 404 before one
//   /api/tours?env=E              {"tours": [{"tour", "state", "reason", "stamp_ns"}]}, E's tours as they stand
//   /api/query?env=E&label=L      the label query's reply, as `smnet query E L` asks it
//   /api/points?env=E             E's latest tour's points, at most ViewerOptions::max_points of them, in
//                                 the binary form of server/service/viewer_points.h
//
// A bad or missing parameter is a 400 naming it, an unknown environment a 404.
#pragma once

#include <map>
#include <memory>
#include <string>

#include "server/service/http_endpoint.h"
#include "server/service/service.h"
#include "server/service/viewer_points.h"

namespace smnet::service {

struct ViewerOptions {
  // Whether the HTTP endpoint serves the viewer beside /metrics and /health.
  bool enabled = true;
  // The folder of index.html, viewer.js and node_modules/ (relative paths from the working directory).
  std::string viewer_dir = "viewer";
  // Most points /api/points sends; a denser tour is thinned by a stride, so the page stays fast.
  int max_points = 500000;
  // Environments whose encoded points are kept (15 bytes a point, 7.5 MB each at max_points), the most
  // recently asked for or reported; the server warms this many at start.
  int cached_environments = 8;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};
void ReadOptions(const OptionsNode& node, ViewerOptions* options);

// The routes above over `service`, the data directory it keeps at `data_dir` and the points of its tours
// (made with options.max_points and cached_environments); the service and `points` must outlive them. Throws InputError when
// viewer_dir lacks a file the page needs.
std::map<std::string, HttpHandler> ViewerRoutes(const Service& service, const std::string& data_dir,
                                                const ViewerOptions& options, ViewerPoints* points);

}  // namespace smnet::service
