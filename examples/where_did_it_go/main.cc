// An smnet client in a few lines: upload a point cloud (a PLY, or a framed Draco .drc; world frame, metres,
// z up) as a tour of an environment, wait for the server's change report, print it, then ask where the
// objects of one label are.
//
//   where_did_it_go ENVIRONMENT TOUR CLOUD LABEL [DOMAIN [CYCLONEDDS_XML]]
//
// Exit status: 0 when the tour was processed and the query answered, 1 when the server failed the tour or
// refused the query, 2 for bad arguments or when no server answered.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "client/query_client.h"
#include "client/tour_source.h"
#include "client/tour_uploader.h"
#include "common/object_state.h"
#include "proto/bus.h"

namespace {

void PrintBox(const char* what, const smnet::Box3& box) {
  std::printf("    %s (%.2f, %.2f, %.2f) m\n", what, box.center.x(), box.center.y(), box.center.z());
}

int Run(int argc, char** argv) {
  if (argc < 5 || argc > 7) {
    std::fprintf(stderr, "usage: %s ENVIRONMENT TOUR CLOUD LABEL [DOMAIN [CYCLONEDDS_XML]]\n", argv[0]);
    return 2;
  }
  smnet::proto::BusOptions bus_options;
  bus_options.domain_id = argc > 5 ? std::atoi(argv[5]) : 0;
  bus_options.config_file = argc > 6 ? argv[6] : SMNET_CYCLONEDDS_CONFIG;
  smnet::proto::Bus bus(bus_options);

  smnet::client::TourUploaderOptions upload;
  upload.environment = argv[1];
  upload.tour = argv[2];
  const smnet::client::TourSource source = smnet::client::ResolveTourSource(argv[3]);
  if (source.HasFrames()) {
    std::fprintf(stderr, "%s is RGB-D frames; give a .ply or .drc cloud (smnet upload takes frames)\n", argv[3]);
    return 2;
  }
  smnet::client::TourUploader uploader(bus, upload);
  uploader.AddPoints(smnet::client::ReadSourceCloud(source));
  const smnet::client::UploadResult result = uploader.Finish();
  if (result.state != smnet::proto::TourState::kDone) {
    std::fprintf(stderr, "the server failed the tour: %s\n", result.reason.c_str());
    return 1;
  }
  if (result.report) {
    const smnet::proto::ChangeReport& report = *result.report;
    std::printf("%s: %s -> %s, %zu objects\n", report.environment.c_str(),
                report.tour_a.empty() ? "(first tour)" : report.tour_a.c_str(), report.tour_b.c_str(),
                report.objects.size());
    for (const smnet::proto::ObjectChange& object : report.objects) {
      std::printf("  #%llu %s: %s\n", static_cast<unsigned long long>(object.uid), object.label.c_str(),
                  smnet::ObjectStateName(object.state));
    }
  }

  smnet::client::QueryClient queries(bus);
  const smnet::proto::ObjectQueryReply reply =
      queries.Query(smnet::client::LabelQuery(upload.environment, argv[4]), std::chrono::seconds(10));
  if (!reply.ok) {
    std::fprintf(stderr, "the server refused the query: %s\n", reply.error.c_str());
    return 1;
  }
  std::printf("where is %s: %zu objects\n", argv[4], reply.objects.size());
  for (const smnet::proto::ObjectLocation& object : reply.objects) {
    std::printf("  #%llu %s, %s\n", static_cast<unsigned long long>(object.uid), smnet::ObjectStateName(object.state),
                object.present ? "present" : "removed");
    PrintBox(("now, in " + object.now_tour).c_str(), object.now);
    if (object.has_was) PrintBox(("was, in " + object.was_tour).c_str(), object.was);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "where_did_it_go: %s\n", e.what());
    return 2;
  }
}
