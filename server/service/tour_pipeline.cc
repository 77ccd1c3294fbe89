#include "server/service/tour_pipeline.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "common/draco_codec.h"
#include "common/error.h"
#include "common/file_io.h"
#include "server/detect/detector.h"
#include "server/match/learned_matchers.h"

namespace smnet::service {
namespace {

class ModelStages : public TourStages {
 public:
  ModelStages(detect::Detector detector, std::unique_ptr<match::Matcher> matcher)
      : detector_(std::move(detector)), matcher_(std::move(matcher)) {}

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

std::vector<detect::Detection> MapToDetections(const ObjectMap& map, const std::vector<std::string>& class_names) {
  std::vector<detect::Detection> detections;
  detections.reserve(map.objects.size());
  for (const MapObject& object : map.objects) {
    detect::Detection d;
    d.box = object.box;
    const auto it = std::find(class_names.begin(), class_names.end(), object.label);
    d.label = it == class_names.end() ? 0 : static_cast<int>(it - class_names.begin());
    d.score = object.score;
    d.descriptor = object.descriptor;
    detections.push_back(std::move(d));
  }
  return detections;
}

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
    map.objects.push_back(std::move(object));
  }
  map.Check();
  return map;
}

MatchedTour MatchTour(const ObjectMap* map_a, const ObjectMap& detections_b, const TourStages& stages,
                      const match::AlignmentOptions& alignment, const match::ChangeOptions& change, uint64_t max_uid,
                      uint64_t stamp_ns, const match::StructureAligner& align_structure) {
  MatchedTour out;
  out.map = detections_b;
  proto::ChangeReport& report = out.report;
  report.environment = detections_b.env.str();
  report.tour_b = detections_b.tour.str();
  report.stamp_ns = stamp_ns;
  uint64_t next_uid = max_uid;

  const std::vector<match::Detection> objects_b = MapToDetections(detections_b, stages.class_names());
  std::vector<match::Detection> objects_a;
  match::MatchResult match;
  if (map_a != nullptr) {
    report.tour_a = map_a->tour.str();
    objects_a = MapToDetections(*map_a, stages.class_names());
    match = stages.Match(objects_a, objects_b);
  } else {
    match = match::MakeMatchResult(Eigen::MatrixXd::Zero(0, static_cast<Eigen::Index>(objects_b.size())), {});
  }
  const match::TourChanges detected =
      match::DetectChanges(objects_a, objects_b, match, alignment, change, map_a ? align_structure : nullptr);
  if (detected.aligned_by_structure) spdlog::info("{}: aligned on the static structure", report.tour_b);
  report.aligned = map_a != nullptr && detected.alignment.ok;
  out.b_from_a = detected.alignment.b_from_a;
  report.b_from_a_yaw = out.b_from_a.yaw;
  report.b_from_a_translation = out.b_from_a.translation;

  for (const match::ObjectChange& c : detected.changes) {
    proto::ObjectChange o;
    o.state = c.state;
    if (c.index_a >= 0) {
      const MapObject& a = map_a->objects[static_cast<size_t>(c.index_a)];
      o.uid = a.uid.value();
      o.label = a.label;
      o.has_before = true;
      o.before = out.b_from_a.Apply(a.box);
      o.confidence = a.score;
    }
    if (c.index_b >= 0) {
      MapObject& b = out.map.objects[static_cast<size_t>(c.index_b)];
      if (o.uid == 0) o.uid = ++next_uid;
      b.uid = ObjectUid(o.uid);
      o.label = b.label;
      o.has_after = true;
      o.after = b.box;
      o.confidence = b.score;
    }
    o.displacement = c.displacement;
    report.objects.push_back(std::move(o));
  }
  return out;
}

}  // namespace smnet::service
