#include "server/service/tour_pipeline.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <tuple>

#include "common/draco_codec.h"
#include "common/error.h"
#include "common/file_io.h"
#include "server/detect/detector.h"
#include "server/match/learned_matchers.h"

namespace smnet::service {
namespace {

// The detector's DetectionStream, a few windows per RunReady so that a worker can turn to a committed tour
// soon.
class ModelStream : public TourStream {
 public:
  explicit ModelStream(const detect::Detector& detector) : stream_(detector) {}

  void Add(uint32_t index, std::shared_ptr<const PointCloud> points) override { stream_.Add(index, std::move(points)); }
  bool RunReady() override { return stream_.RunReady(kWindowsPerRun) > 0; }
  int64_t points() const override { return stream_.points(); }
  std::vector<detect::Detection> Finish(const std::function<void(double)>& progress) override {
    detect::DetectionSummary summary;
    std::vector<detect::Detection> detections = stream_.Finish(&summary, progress);
    spdlog::info("{}; {} windows run while the tour arrived", summary.BriefReport(), stream_.windows_run_early());
    return detections;
  }

 private:
  // About a quarter of a second of the lean engine on two cores, so that a committed tour waits little.
  static constexpr int kWindowsPerRun = 8;
  detect::DetectionStream stream_;
};

class ModelStages : public TourStages {
 public:
  ModelStages(detect::Detector detector, std::unique_ptr<match::Matcher> matcher)
      : detector_(std::move(detector)), matcher_(std::move(matcher)) {}

  std::unique_ptr<TourStream> StartStream() override { return std::make_unique<ModelStream>(detector_); }

  std::vector<detect::Detection> Detect(const PointCloud& cloud,
                                        const std::function<void(double)>& progress) override {
    return detector_.Detect(cloud, nullptr, progress);
  }
  const std::vector<std::string>& class_names() const override { return detector_.class_names(); }
  match::MatchResult Match(const std::vector<detect::Detection>& a,
                           const std::vector<detect::Detection>& b) const override {
    return matcher_->Match(a, b);
  }

 private:
  detect::Detector detector_;
  std::unique_ptr<match::Matcher> matcher_;
};

}  // namespace

std::unique_ptr<TourStages> MakeModelStages(const ServiceOptions& options) {
  detect::DetectorOptions detector_options =
      LoadOptionsFile<detect::DetectorOptions>(options.detector_config, options.detector_section);
  if (options.detector_threads > 0) detector_options.threads = options.detector_threads;
  detect::Detector detector(options.detector_model, detector_options);
  return std::make_unique<ModelStages>(std::move(detector), match::MakeMatcher(options.matcher));
}

std::vector<std::string> ModelVersions(const ServiceOptions& options) {
  std::vector<std::string> versions;
  for (const std::string& path : {options.detector_model, options.matcher}) {
    if (!std::filesystem::is_regular_file(path)) {
      versions.push_back(path);
      continue;
    }
    const std::string bytes = ReadFileToString(path);
    char crc[16];
    std::snprintf(crc, sizeof(crc), "%08x", Crc32(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
    versions.push_back(std::filesystem::path(path).filename().string() + " " + crc);
  }
  return versions;
}

namespace {

// The detections of `objects` (an object map's objects or candidates), `where` naming the map in errors.
std::vector<detect::Detection> ObjectsToDetections(const std::vector<MapObject>& objects, bool candidates,
                                                   const std::string& where,
                                                   const std::vector<std::string>& class_names) {
  std::vector<detect::Detection> detections;
  detections.reserve(objects.size());
  for (const MapObject& object : objects) {
    const auto it = std::find(class_names.begin(), class_names.end(), object.label);
    if (it == class_names.end()) {
      throw InputError("object map of " + where + ": label '" + object.label + "' is not one of the detector's " +
                       std::to_string(class_names.size()) + " classes");
    }
    detect::Detection d;
    d.box = object.box;
    d.label = static_cast<int>(it - class_names.begin());
    d.score = object.score;
    d.descriptor = object.descriptor;
    if (!object.class_probabilities.empty() && object.class_probabilities.size() != class_names.size()) {
      throw InputError("object map of " + where + ": an object has " +
                       std::to_string(object.class_probabilities.size()) + " class probabilities for the detector's " +
                       std::to_string(class_names.size()) + " classes");
    }
    d.class_probabilities = object.class_probabilities;
    d.candidate = candidates;
    detections.push_back(std::move(d));
  }
  return detections;
}

// `detections` split into objects and candidates (Detection::candidate), each in its order.
std::pair<std::vector<detect::Detection>, std::vector<detect::Detection>> SplitCandidates(
    const std::vector<detect::Detection>& detections) {
  std::pair<std::vector<detect::Detection>, std::vector<detect::Detection>> split;
  for (const detect::Detection& d : detections) (d.candidate ? split.second : split.first).push_back(d);
  return split;
}

// The detections of an object map's objects and of its candidates (marked as such), each in its order.
std::pair<std::vector<detect::Detection>, std::vector<detect::Detection>> MapObjectsAndCandidates(
    const ObjectMap& map, const std::vector<std::string>& class_names) {
  const std::string where = map.env.str() + "/" + map.tour.str();
  return {ObjectsToDetections(map.objects, false, where, class_names),
          ObjectsToDetections(map.candidates, true, where, class_names)};
}

}  // namespace

std::vector<detect::Detection> MapToDetections(const ObjectMap& map, const std::vector<std::string>& class_names) {
  auto split = MapObjectsAndCandidates(map, class_names);
  for (detect::Detection& d : split.second) split.first.push_back(std::move(d));
  return std::move(split.first);
}

ObjectMap DetectionsToMap(const EnvId& env, const TourId& tour, const std::vector<detect::Detection>& detections,
                          const std::vector<std::string>& class_names) {
  ObjectMap map;
  map.env = env;
  map.tour = tour;
  map.descriptor_dim = detections.empty() ? 0 : static_cast<int>(detections.front().descriptor.size());
  for (const detect::Detection& d : detections) {
    if (d.label < 0 || d.label >= static_cast<int>(class_names.size())) {
      throw InputError("detection label " + std::to_string(d.label) + " is not one of the detector's " +
                       std::to_string(class_names.size()) + " classes");
    }
    MapObject object;
    object.box = d.box;
    object.label = class_names[static_cast<size_t>(d.label)];
    object.score = std::clamp(d.score, 0.0, 1.0);
    object.descriptor = d.descriptor;
    object.class_probabilities = d.class_probabilities;
    (d.candidate ? map.candidates : map.objects).push_back(std::move(object));
  }
  map.Check();
  return map;
}

MatchedTour MatchTour(const ObjectMap* map_a, const EnvId& env, const TourId& tour_b,
                      const std::vector<detect::Detection>& detections_b, const std::vector<std::string>& class_names,
                      const match::Reidentifier& reidentify, const match::ChangeStepOptions& step,
                      const match::TourGeometry* geometry_a, const match::TourGeometry* geometry_b, uint64_t max_uid,
                      uint64_t stamp_ns) {
  MatchedTour out;
  const auto [objects_b, candidates_b] = SplitCandidates(detections_b);
  out.map = DetectionsToMap(env, tour_b, detections_b, class_names);
  proto::ChangeReport& report = out.report;
  report.environment = env.str();
  report.tour_b = tour_b.str();
  report.stamp_ns = stamp_ns;
  uint64_t next_uid = max_uid;

  std::vector<match::Detection> objects_a, candidates_a;
  if (map_a != nullptr) {
    report.tour_a = map_a->tour.str();
    std::tie(objects_a, candidates_a) = MapObjectsAndCandidates(*map_a, class_names);
  }
  match::TourChanges detected;
  if (map_a != nullptr) {
    detected = match::DetectChanges(objects_a, objects_b, reidentify, geometry_a, geometry_b, step, candidates_a,
                                    candidates_b);
    spdlog::info("{}: {}", report.tour_b, detected.registration.BriefReport());
  } else {
    for (int j = 0; j < static_cast<int>(objects_b.size()); ++j) {
      match::ObjectChange c;
      c.index_b = j;
      c.state = ObjectState::kAdded;
      c.basis = match::ChangeBasis::kAppeared;
      c.score = objects_b[static_cast<size_t>(j)].score;
      c.confidence = 1.0;
      detected.changes.push_back(c);
    }
  }
  report.aligned = detected.aligned;
  out.b_from_a = detected.b_from_a;
  report.b_from_a_yaw = out.b_from_a.yaw;
  report.b_from_a_translation = out.b_from_a.translation;

  // Candidates of B that completed a pair become objects of B's map, after its detections; the others stay
  // candidates. A change names them past the detections (match::ObjectChange).
  const size_t num_a = objects_a.size(), num_b = objects_b.size();
  std::vector<int> object_of_candidate(candidates_b.size(), -1);
  for (const match::ObjectChange& c : detected.changes) {
    if (c.index_b < static_cast<int>(num_b)) continue;
    const size_t k = static_cast<size_t>(c.index_b) - num_b;
    object_of_candidate[k] = static_cast<int>(out.map.objects.size());
    out.map.objects.push_back(out.map.candidates[k]);
  }
  std::vector<MapObject> still_candidates;
  for (size_t k = 0; k < candidates_b.size(); ++k) {
    if (object_of_candidate[k] < 0) still_candidates.push_back(std::move(out.map.candidates[k]));
  }
  out.map.candidates = std::move(still_candidates);
  // Detections of B that the change step dropped leave B's map.
  std::vector<char> dropped(out.map.objects.size(), 0);
  for (const int j : detected.dropped_b) dropped[static_cast<size_t>(j)] = 1;
  for (const match::ObjectChange& c : detected.changes) {
    proto::ObjectChange o;
    o.state = c.state;
    o.confidence = c.confidence;
    o.displacement = c.displacement;
    if (c.index_a >= 0) {
      const size_t i = static_cast<size_t>(c.index_a);
      const MapObject& a = i < num_a ? map_a->objects[i] : map_a->candidates[i - num_a];
      o.uid = a.uid.value();
      o.label = a.label;
      if (detected.aligned) {
        o.has_before = true;
        o.before = out.b_from_a.Apply(a.box);
      }
      // An object the tour did not detect but that is still there, or whose place it never saw, stays in
      // the environment's map at its place in this tour's frame, so that its identity goes on.
      if (c.index_b < 0 && detected.aligned && c.state != ObjectState::kRemoved) {
        MapObject carried = a;
        carried.box = o.before;
        out.map.objects.push_back(std::move(carried));
        if (c.state == ObjectState::kUnchanged) {
          o.has_after = true;
          o.after = o.before;
        }
      }
    }
    if (c.index_b >= 0) {
      const size_t j = static_cast<size_t>(c.index_b);
      MapObject& b = out.map.objects[j < num_b ? j : static_cast<size_t>(object_of_candidate[j - num_b])];
      if (o.uid == 0) o.uid = ++next_uid;
      b.uid = ObjectUid(o.uid);
      o.label = b.label;
      o.has_after = true;
      o.after = b.box;
      // Missed by A's detector but there in A: it was in the same place before.
      if (c.index_a < 0 && c.basis == match::ChangeBasis::kStillThere) {
        o.has_before = true;
        o.before = b.box;
      }
    }
    report.objects.push_back(std::move(o));
    out.bases.push_back(c.basis);
    out.scores.push_back(c.score);
  }
  std::vector<MapObject> kept;
  for (size_t k = 0; k < out.map.objects.size(); ++k) {
    if (k >= dropped.size() || !dropped[k]) kept.push_back(std::move(out.map.objects[k]));
  }
  out.map.objects = std::move(kept);
  return out;
}

}  // namespace smnet::service
