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
#include "server/match/alignment.h"
#include "server/match/change_states.h"
#include "server/match/matching.h"
#include "server/service/service_options.h"

namespace smnet::service {

// The two learned stages as the service calls them; tests substitute doubles.
class TourStages {
 public:
  virtual ~TourStages() = default;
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

// The object map of detections (uids unassigned); labels by `class_names`.
ObjectMap DetectionsToMap(const EnvId& env, const TourId& tour, const std::vector<detect::Detection>& detections,
                          const std::vector<std::string>& class_names);

struct MatchedTour {
  // Tour B's objects with their uids.
  ObjectMap map;
  proto::ChangeReport report;
  // The estimated transform from A's frame to B's (identity when not aligned or no A).
  Yaw3d b_from_a;
};

// The outcome of tour B (`detections_b`, uids unassigned) given the environment's previous done tour A
// (`map_a` with uids; nullptr for a first tour, whose objects are all added). A matched object of B keeps
// its A uid; every other object of B gets the next uid after `max_uid`. Pairs are unchanged or moved by
// their displacement after alignment; A objects left unmatched are removed. `align_structure`, when set,
// aligns the two tours from their clouds, refining the objects' alignment (match::DetectChanges). Throws
// InputError when the matcher rejects the maps.
MatchedTour MatchTour(const ObjectMap* map_a, const ObjectMap& detections_b, const TourStages& stages,
                      const match::AlignmentOptions& alignment, const match::ChangeOptions& change, uint64_t max_uid,
                      uint64_t stamp_ns, const match::StructureAligner& align_structure = {});

}  // namespace smnet::service
