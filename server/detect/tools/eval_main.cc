// smnet-eval: scores smnet's stages. `smnet-eval detect` gives per-class AP at 3D IoU 0.25 and 0.5, mAP
// and Object Map Quality, either of a model on a dataset split or of two JSON files (docs/formats.md).
#include <chrono>
#include <filesystem>
#include <fstream>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "common/error.h"
#include "common/file_io.h"
#include "common/logging.h"
#include "common/options.h"
#include "server/detect/detection_io.h"
#include "server/detect/detector.h"
#include "server/detect/tools/episode_scenes.h"

namespace smnet::detect {
namespace {

struct DetectArgs {
  std::string pred, gt;
  std::string dataset, split = "test", model;
  std::string config = "configs/detector.yaml", section = "val_detector";
  std::string categories = "configs/categories.yaml";
  int max_episodes = 0;
  std::string save_pred, save_gt, report;
};

int EvalDetect(const DetectArgs& args) {
  DetectionSet predictions;
  TruthSet truth;
  if (!args.pred.empty() || !args.gt.empty()) {
    if (args.pred.empty() || args.gt.empty()) throw InputError("smnet-eval detect: --pred and --gt go together");
    predictions = ReadDetectionSet(args.pred);
    truth = ReadTruthSet(args.gt);
  } else {
    if (args.dataset.empty() || args.model.empty()) {
      throw InputError("smnet-eval detect: give --pred and --gt, or --dataset and --model");
    }
    DetectorOptions options;
    ReadOptions(OptionsNode::LoadFile(args.config).Child(args.section), &options);
    const Detector detector(args.model, options);
    const std::vector<std::string> catalog = CatalogClassNames(args.categories);
    if (catalog != detector.class_names()) {
      throw InputError(args.model + ": its classes are not those of " + args.categories);
    }
    const sim::Dataset dataset(args.dataset);
    const sim::Split split = sim::ParseSplit(args.split);
    const std::vector<sim::ManifestEntry> entries = dataset.Episodes(split);
    const size_t count = args.max_episodes > 0 ? std::min(entries.size(), static_cast<size_t>(args.max_episodes))
                                               : entries.size();
    predictions.classes = detector.class_names();
    std::vector<LabeledScene> all;
    double seconds = 0.0;
    int64_t points = 0;
    for (size_t i = 0; i < count; ++i) {
      for (LabeledScene& scene : EpisodeScenes(dataset.Load(entries[i].id))) {
        DetectionSummary summary;
        predictions.scenes.push_back({scene.id, detector.Detect(scene.cloud, &summary)});
        seconds += summary.seconds;
        points += summary.input_points;
        scene.cloud = PointCloud();
        all.push_back(std::move(scene));
      }
      spdlog::info("{}/{} episodes, {:.1f} s per tour", i + 1, count, seconds / static_cast<double>(all.size()));
    }
    truth = ToTruthSet(all, detector.class_names());
    spdlog::info("detected {} tours ({} points) in {:.1f} s", all.size(), points, seconds);
  }
  if (!args.save_pred.empty()) WriteDetectionSet(args.save_pred, predictions);
  if (!args.save_gt.empty()) WriteTruthSet(args.save_gt, truth);
  DetectionEvalOptions eval;
  eval.num_classes = static_cast<int>(truth.classes.size());
  const DetectionEvalSummary summary = EvaluateFiles(predictions, truth, eval);
  const std::string report = summary.BriefReport(truth.classes);
  std::printf("%s\n", report.c_str());
  if (!args.report.empty()) WriteFileAtomically(args.report, report + "\n");
  return 0;
}

}  // namespace
}  // namespace smnet::detect

int main(int argc, char** argv) {
  using namespace smnet::detect;
  CLI::App app{"smnet-eval: metrics of smnet's stages"};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");
  DetectArgs args;
  CLI::App* cmd = app.add_subcommand("detect", "AP@0.25/0.5, mAP and OMQ of detections");
  cmd->add_option("--pred", args.pred, "smnet.detections JSON")->check(CLI::ExistingFile);
  cmd->add_option("--gt", args.gt, "smnet.boxes JSON")->check(CLI::ExistingFile);
  cmd->add_option("--dataset", args.dataset, "dataset directory")->check(CLI::ExistingDirectory);
  cmd->add_option("--split", args.split, "train, val or test")->check(CLI::IsMember({"train", "val", "test"}));
  cmd->add_option("--model", args.model, "detector model file")->check(CLI::ExistingFile);
  cmd->add_option("--config", args.config, "detector options file")->check(CLI::ExistingFile);
  cmd->add_option("--section", args.section, "its section: val_detector (mAP protocol) or detector (product)");
  cmd->add_option("--categories", args.categories, "class catalog")->check(CLI::ExistingFile);
  cmd->add_option("--max-episodes", args.max_episodes, "score the first N episodes (0: all)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--save-pred", args.save_pred, "write the detections as JSON");
  cmd->add_option("--save-gt", args.save_gt, "write the ground truth as JSON");
  cmd->add_option("--report", args.report, "write the report to this file too");
  CLI11_PARSE(app, argc, argv);
  try {
    smnet::InitLogging(log_level);
    if (cmd->parsed()) return EvalDetect(args);
  } catch (const smnet::InputError& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const smnet::OptionsError& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 1;
}
