// What happens to a committed tour: detection over its whole cloud, then matching against the
// environment's previous tour, tour alignment, change states and identities (uids that follow an object
// through a chain of matches).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/object_map.h"
#include "common/point_cloud.h"
#include "common/rigid_transform.h"
#include "proto/messages.h"
#include "server/detect/detection.h"
#include "server/match/change_states.h"
#include "server/match/tour_geometry.h"
#include "server/match/matching.h"
#include "server/service/service_options.h"

namespace smnet::service {

// Detection of one tour's cloud while its chunks arrive (detect::DetectionStream behind the model stages).
// Add may run on one thread while RunReady runs on another; one RunReady or Finish at a time.
class TourStream {
 public:
  virtual ~TourStream() = default;
  // Adds the decoded points of chunk `index` (replacing a chunk of that index).
  virtual void Add(uint32_t index, std::shared_ptr<const PointCloud> points) = 0;
  // Does some of the work that is ready (a few windows); false when none is, until the next Add.
  virtual bool RunReady() = 0;
  // Points added so far.
  virtual int64_t points() const = 0;
  // The detections of the chunks in index order, as TourStages::Detect gives them for that cloud;
  // `progress` as there. The stream is spent after it.
  virtual std::vector<detect::Detection> Finish(const std::function<void(double)>& progress) = 0;
};

// The two learned stages as the service calls them; tests substitute doubles.
class TourStages {
 public:
  virtual ~TourStages() = default;
  // A stream that detects a tour while its chunks arrive, or null when these stages cannot (then Detect
  // runs once the tour is committed). The stream may use these stages until it is destroyed.
  virtual std::unique_ptr<TourStream> StartStream() { return nullptr; }
  // Detections of a whole tour cloud (tour frame), each with its descriptor; `progress` gets the fraction
  // of the work done and may throw to abandon it.
  virtual std::vector<detect::Detection> Detect(const PointCloud& cloud,
                                                const std::function<void(double)>& progress) = 0;
  // The names of Detection::label's classes.
  virtual const std::vector<std::string>& class_names() const = 0;
  virtual match::MatchResult Match(const std::vector<detect::Detection>& a,
                                   const std::vector<detect::Detection>& b) const = 0;
};

// The stages of the models `options` names: the detector (with its options file and section, and
// detector_threads) and the matcher ("h-l2" or a learned matcher's model file). Throws InputError or
// OptionsError naming the bad file.
std::unique_ptr<TourStages> MakeModelStages(const ServiceOptions& options);

// "file-name crc32" of each model `options` names, for the health topic.
std::vector<std::string> ModelVersions(const ServiceOptions& options);

// The object map of detections (uids unassigned), candidates (detect::Detection::candidate) in its
// candidates; labels by `class_names`. Throws InputError for a label that is not one of them.
ObjectMap DetectionsToMap(const EnvId& env, const TourId& tour, const std::vector<detect::Detection>& detections,
                          const std::vector<std::string>& class_names);
// The detections of an object map (a stored one), then its candidates marked as such; labels by their index
// in `class_names`. Throws InputError for a label that is not one of them (a map written by another
// detector).
std::vector<detect::Detection> MapToDetections(const ObjectMap& map, const std::vector<std::string>& class_names);

struct MatchedTour {
  // Tour B's objects with their uids.
  ObjectMap map;
  proto::ChangeReport report;
  // What decided each report object's state, and the detection score its confidence was read at
  // (match::ObjectChange::score), in report order.
  std::vector<match::ChangeBasis> bases;
  std::vector<double> scores;
  // The estimated transform from A's frame to B's (identity when not aligned or no A).
  Yaw3d b_from_a;
};

// The outcome of tour `tour_b` of `env` whose detector found `detections_b`, given the environment's
// previous done tour A (`map_a` with uids; nullptr for a first tour, whose objects are all added): the
// change step (match::DetectChanges) on the tours' geometries (nullptr when a cloud is unknown: then the
// tours are not aligned). An object of B keeps the uid of the A object it was paired with; every other
// object of B gets the next uid after `max_uid`. Objects of A that B did not detect but are still there, or
// whose place B never saw, are carried into B's map at their place in B's frame. `detections_b` may hold
// candidates, and `map_a` its own: one that completes a pair (match::DetectChanges, step 6) becomes an
// object of the report and of B's map; B's others stay candidates of B's map. Report confidences are
// the change step's calibrated ones. `class_names` name the detector's labels and `reidentify` is the
// matcher (TourStages::Match). Throws InputError when the matcher rejects the maps or a label is unknown.
MatchedTour MatchTour(const ObjectMap* map_a, const EnvId& env, const TourId& tour_b,
                      const std::vector<detect::Detection>& detections_b, const std::vector<std::string>& class_names,
                      const match::Reidentifier& reidentify, const match::ChangeStepOptions& step,
                      const match::TourGeometry* geometry_a, const match::TourGeometry* geometry_b, uint64_t max_uid,
                      uint64_t stamp_ns);

}  // namespace smnet::service
