// smnet-detect: runs the detector over one tour cloud (.ply or framed Draco .drc) and writes its
// detections, with descriptors, as a smnet.detections JSON file (docs/formats.md).
#include <filesystem>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "common/draco_codec.h"
#include "common/error.h"
#include "common/logging.h"
#include "common/options.h"
#include "common/ply_io.h"
#include "server/detect/detection_io.h"
#include "server/detect/detector.h"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using namespace smnet;
  CLI::App app{"smnet-detect: 3D object detection over a whole tour cloud"};
  std::string cloud_path, model_path, out_path, config = "configs/detector.yaml", section = "detector";
  std::string log_level = "info";
  double threshold = -1.0;
  std::string descriptor;
  app.add_option("CLOUD", cloud_path, "tour cloud, .ply or .drc (z up, metres)")->required()->check(CLI::ExistingFile);
  app.add_option("--model", model_path, "detector model file (models/detector-*.pt)")->required()->check(CLI::ExistingFile);
  app.add_option("--out", out_path, "detections JSON to write")->required();
  app.add_option("--config", config, "detector options file")->check(CLI::ExistingFile);
  app.add_option("--section", section, "section of the options file (detector or val_detector)");
  app.add_option("--threshold", threshold, "override the score threshold")->check(CLI::Range(0.0, 1.0));
  app.add_option("--descriptor", descriptor, "override the descriptor source")->check(CLI::IsMember({"seeds", "proposal", "none"}));
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");
  CLI11_PARSE(app, argc, argv);
  try {
    InitLogging(log_level);
    detect::DetectorOptions options;
    detect::ReadOptions(OptionsNode::LoadFile(config).Child(section), &options);
    if (threshold >= 0.0) options.score_threshold = threshold;
    if (!descriptor.empty()) options.descriptor = descriptor;
    options.Check();
    const std::string ext = fs::path(cloud_path).extension().string();
    PointCloud cloud;
    if (ext == ".ply") {
      cloud = ReadPly(cloud_path);
    } else if (ext == ".drc") {
      cloud = ReadDrc(cloud_path, DecodeLimits{});
    } else {
      throw InputError(cloud_path + ": expected a .ply or .drc file");
    }
    const detect::Detector detector(model_path, options);
    detect::DetectionSummary summary;
    detect::DetectionSet set;
    set.classes = detector.class_names();
    set.scenes.push_back({fs::path(cloud_path).stem().string(), detector.Detect(cloud, &summary)});
    detect::WriteDetectionSet(out_path, set);
    spdlog::info("{}", summary.BriefReport());
    spdlog::info("wrote {} detections to {}", set.scenes[0].detections.size(), out_path);
    return 0;
  } catch (const InputError& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const OptionsError& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
