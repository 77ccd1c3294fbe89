// smnet-detect: runs the detector over one tour cloud (.ply or framed Draco .drc), or over every tour of a
// dataset split (the object maps the matchers train and are scored on), and writes the detections with
// their descriptors as a smnet.detections JSON file (docs/formats.md).
#include <chrono>
#include <filesystem>
#include <set>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "common/draco_codec.h"
#include "common/error.h"
#include "common/logging.h"
#include "common/options.h"
#include "common/ply_io.h"
#include "server/detect/detection_io.h"
#include "server/detect/detector.h"
#include "server/detect/tools/episode_scenes.h"

namespace {

// Detects both tours of every episode of `split` into `out_path`. Progress goes to `out_path`.partial every
// few episodes, so that a stopped run resumes from it, and the partial file is removed once `out_path` is
// written: a finished output is never resumed, so a run with other options detects every tour again.
// With `gt_boxes` the "detections" are the ground-truth boxes of the objects each tour observed, with the
// detector's descriptors of those boxes (the GTbox oracle of the matcher's evaluation).
void DetectDataset(const smnet::detect::Detector& detector, const std::string& dataset_dir, const std::string& split_name,
                   int max_episodes, bool gt_boxes, const std::string& out_path) {
  using namespace smnet;
  namespace fs = std::filesystem;
  detect::DetectionSet set;
  set.classes = detector.class_names();
  std::set<std::string> done;
  const std::string partial_path = out_path + ".partial";
  if (fs::exists(partial_path)) {
    set = detect::ReadDetectionSet(partial_path);
    if (set.classes != detector.class_names()) throw InputError(partial_path + ": written with another model's classes");
    for (const detect::DetectionScene& scene : set.scenes) done.insert(scene.id);
    spdlog::info("resuming {}: {} tours already detected", partial_path, done.size());
  }
  const sim::Dataset dataset(dataset_dir);
  std::vector<sim::ManifestEntry> entries = dataset.Episodes(sim::ParseSplit(split_name));
  if (max_episodes > 0 && entries.size() > static_cast<size_t>(max_episodes)) entries.resize(static_cast<size_t>(max_episodes));
  double seconds = 0.0;
  int detected = 0;
  for (size_t i = 0; i < entries.size(); ++i) {
    if (done.count(entries[i].id + "/a") && done.count(entries[i].id + "/b")) continue;
    for (const detect::LabeledScene& scene : detect::EpisodeScenes(dataset.Load(entries[i].id))) {
      if (done.count(scene.id)) continue;
      const auto start = std::chrono::steady_clock::now();
      std::vector<detect::Detection> detections;
      if (gt_boxes) {
        std::vector<Box3> boxes;
        for (const detect::LabeledBox& box : scene.boxes) boxes.push_back(box.box);
        const std::vector<std::vector<float>> descriptors = detector.DescribeBoxes(scene.cloud, boxes);
        for (size_t k = 0; k < boxes.size(); ++k) {
          detect::Detection d;
          d.box = boxes[k];
          d.label = scene.boxes[k].label;
          d.score = 1.0;
          d.descriptor = descriptors[k];
          detections.push_back(std::move(d));
        }
      } else {
        detections = detector.Detect(scene.cloud);
      }
      set.scenes.push_back({scene.id, std::move(detections)});
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      ++detected;
    }
    if (detected > 0 && detected % 16 == 0) detect::WriteDetectionSet(partial_path, set);
    spdlog::info("{}/{} episodes of {}, {:.1f} s per tour", i + 1, entries.size(), split_name,
                 detected > 0 ? seconds / detected : 0.0);
  }
  detect::WriteDetectionSet(out_path, set);
  fs::remove(partial_path);
  spdlog::info("wrote {} tours to {}", set.scenes.size(), out_path);
}

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using namespace smnet;
  CLI::App app{"smnet-detect: 3D object detection over a whole tour cloud"};
  std::string cloud_path, model_path, out_path, config = "configs/detector.yaml", section = "detector";
  std::string log_level = "info";
  double threshold = -1.0;
  std::string descriptor;
  std::string dataset, split = "train";
  int max_episodes = 0;
  bool gt_boxes = false;
  CLI::Option* cloud_option =
      app.add_option("CLOUD", cloud_path, "tour cloud, .ply or .drc (z up, metres)")->check(CLI::ExistingFile);
  app.add_option("--dataset", dataset, "detect every tour of a dataset split instead (resumes a partial --out)")
      ->check(CLI::ExistingDirectory)
      ->excludes(cloud_option);
  app.add_option("--split", split, "the split for --dataset")->check(CLI::IsMember({"train", "val", "test"}));
  app.add_flag("--gt-boxes", gt_boxes, "with --dataset: the ground-truth boxes with their descriptors (GTbox oracle)");
  app.add_option("--max-episodes", max_episodes, "the first N episodes of the split (0: all)")->check(CLI::NonNegativeNumber);
  app.add_option("--model", model_path, "detector model file (models/detector-*.pt)")->required()->check(CLI::ExistingFile);
  app.add_option("--out", out_path, "detections JSON to write")->required();
  app.add_option("--config", config, "detector options file")->check(CLI::ExistingFile);
  app.add_option("--section", section, "section of the options file (detector or val_detector)");
  app.add_option("--threshold", threshold, "override the score threshold")->check(CLI::Range(0.0, 1.0));
  app.add_option("--descriptor", descriptor, "override the descriptor source")->check(CLI::IsMember({"seeds", "proposal", "none"}));
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");
  CLI11_PARSE(app, argc, argv);
  return RunTool("smnet-detect", log_level, [&] {
    detect::DetectorOptions options;
    detect::ReadOptions(OptionsNode::LoadFile(config).Child(section), &options);
    if (threshold >= 0.0) options.score_threshold = threshold;
    if (!descriptor.empty()) options.descriptor = descriptor;
    options.Check();
    const detect::Detector detector(model_path, options);
    if (!dataset.empty()) {
      DetectDataset(detector, dataset, split, max_episodes, gt_boxes, out_path);
      return 0;
    }
    if (cloud_path.empty()) throw InputError("give a CLOUD or --dataset");
    const std::string ext = fs::path(cloud_path).extension().string();
    PointCloud cloud;
    if (ext == ".ply") {
      cloud = ReadPly(cloud_path);
    } else if (ext == ".drc") {
      cloud = ReadDrc(cloud_path, DecodeLimits{});
    } else {
      throw InputError(cloud_path + ": expected a .ply or .drc file");
    }
    detect::DetectionSummary summary;
    detect::DetectionSet set;
    set.classes = detector.class_names();
    set.scenes.push_back({fs::path(cloud_path).stem().string(), detector.Detect(cloud, &summary)});
    detect::WriteDetectionSet(out_path, set);
    spdlog::info("{}", summary.BriefReport());
    spdlog::info("wrote {} detections to {}", set.scenes[0].detections.size(), out_path);
    return 0;
  });
}
