// smnet-train: trains the models smnet ships. `smnet-train detector` trains VoteNet on a dataset's train
// split (resuming from the output directory's checkpoint) and validates on its val split every epoch;
// `smnet-train matcher` trains a matcher (or fits H-M's metric) on the train split's object maps.
#include <algorithm>
#include <filesystem>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "common/error.h"
#include "common/logging.h"
#include "common/options.h"
#include "server/detect/detector_trainer.h"
#include "server/detect/tools/episode_scenes.h"
#include "server/match/hungarian_matchers.h"
#include "server/match/learned_matchers.h"
#include "server/match/tools/match_data.h"

namespace smnet::detect {
namespace {

struct DetectorArgs {
  std::string dataset;
  std::string out;
  std::vector<std::string> configs = {"configs/detector.yaml"};
  std::string categories = "configs/categories.yaml";
  std::string init_model;
  int max_train_episodes = 0;
  int max_val_episodes = 0;
  int epochs = 0;
  int64_t max_steps = -1;
  std::string device;
  int threads = -1;
  int64_t seed = -1;
  std::string crops;
  bool no_color = false;
  bool no_augment = false;
  bool no_schedule = false;
  int load_threads = 0;
};

int TrainDetectorCommand(const DetectorArgs& args) {
  DetectorTrainerOptions options;
  // Each file overrides the keys it sets in the ones before it.
  for (const std::string& config : args.configs) ReadOptions(OptionsNode::LoadFile(config), &options);
  // Command-line overrides, for fine-tuning, the appendix's ablations and short runs.
  if (!args.init_model.empty()) options.init_model = args.init_model;
  if (args.epochs > 0) options.epochs = args.epochs;
  if (args.max_steps >= 0) options.max_steps = args.max_steps;
  if (!args.device.empty()) options.device = args.device;
  if (args.threads >= 0) options.threads = args.threads;
  if (args.seed >= 0) options.seed = static_cast<uint64_t>(args.seed);
  if (!args.crops.empty()) options.crops = args.crops;
  if (args.no_color) options.model.use_color = false;
  if (args.no_augment) {
    options.crop.flip = false;
    options.crop.rotate = false;
  }
  if (args.no_schedule) {
    options.warmup_steps = 0;
    options.final_lr_fraction = 1.0;
  }
  options.Check();
  const std::vector<std::string> class_names = CatalogClassNames(args.categories);
  const sim::Dataset dataset(args.dataset);
  const std::vector<LabeledScene> train =
      LoadSplitScenes(dataset, sim::Split::kTrain, args.max_train_episodes, true, args.load_threads);
  const int val_episodes = args.max_val_episodes > 0 ? args.max_val_episodes : (options.val_scenes + 1) / 2;
  const std::vector<LabeledScene> val =
      options.val_scenes > 0 ? LoadSplitScenes(dataset, sim::Split::kVal, val_episodes, true, args.load_threads)
                             : std::vector<LabeledScene>{};
  const DetectorTrainingSummary summary = TrainDetector(train, val, class_names, options, args.out);
  spdlog::info("{}", summary.BriefReport());
  return 0;
}

struct MatcherArgs {
  std::string kind;
  std::string dataset;
  std::string maps;
  std::string out;
  std::vector<std::string> configs;
  int max_episodes = 0;
  int epochs = 0;
  int threads = 0;
  int64_t seed = -1;
};

int TrainMatcherCommand(const MatcherArgs& args) {
  // H-M's metric is the descriptors' covariance: nothing of a trainer's settings applies to it.
  if (args.kind == "mahalanobis" && (!args.configs.empty() || args.epochs > 0 || args.seed >= 0)) {
    throw OptionsError("--config, --epochs and --seed do not apply to --kind mahalanobis (a fitted covariance)");
  }
  const sim::Dataset dataset(args.dataset);
  const match::MatchData data =
      match::LoadMatchData(dataset, sim::Split::kTrain, ReadDetectionSet(args.maps), args.max_episodes, {});
  if (args.kind == "mahalanobis") {
    std::vector<std::vector<float>> descriptors;
    for (const match::MatchEpisode& e : data.episodes) {
      for (const Detection& d : e.a) descriptors.push_back(d.descriptor);
      for (const Detection& d : e.b) descriptors.push_back(d.descriptor);
    }
    match::MahalanobisMetric::Fit(descriptors, {}).Write(args.out);
    spdlog::info("fitted H-M's metric on {} descriptors of {} episodes into {}", descriptors.size(),
                 data.episodes.size(), args.out);
    return 0;
  }
  match::MatcherTrainerOptions options = match::MatcherTrainerOptions::ForKind(args.kind);
  // Each file's `matcher` section overrides the paper's settings in the keys it sets.
  for (const std::string& config : args.configs) {
    const OptionsNode root = OptionsNode::LoadFile(config);
    const OptionsNode section = root.Child("matcher");
    match::ReadOptions(section, &options);
    if (options.matcher.kind != args.kind) {
      throw OptionsError(section.Where("kind") + "'" + options.matcher.kind + "' contradicts --kind " + args.kind);
    }
  }
  // The descriptors are as long as the detector that made the maps says.
  size_t dim = 0;
  for (const match::MatchEpisode& e : data.episodes) {
    for (const Detection& d : e.a) dim = std::max(dim, d.descriptor.size());
  }
  if (dim == 0) throw InputError(args.maps + ": the object maps hold no descriptors");
  options.matcher.descriptor_dim = static_cast<int>(dim);
  options.matcher.net.descriptor_dim = static_cast<int>(dim);
  if (args.epochs > 0) options.epochs = args.epochs;
  options.threads = args.threads;
  if (args.seed >= 0) options.seed = static_cast<uint64_t>(args.seed);
  const match::MatcherTrainingSummary summary = match::TrainMatcher(data.episodes, options, args.out);
  spdlog::info("{} ({} episodes) -> {}", summary.BriefReport(), data.episodes.size(), args.out);
  return 0;
}

}  // namespace
}  // namespace smnet::detect

int main(int argc, char** argv) {
  using namespace smnet::detect;
  CLI::App app{"smnet-train: trains smnet's models on a generated dataset"};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");

  DetectorArgs detector;
  CLI::App* cmd = app.add_subcommand("detector", "train the VoteNet detector (resumes from OUT/checkpoint.pt)");
  cmd->add_option("--dataset", detector.dataset, "dataset directory (scripts/make-dataset.sh)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--out", detector.out, "output directory: checkpoint.pt, log.csv, model.pt")->required();
  cmd->add_option("--config", detector.configs, "detector options (model, loss, crop, training, val_detector); several files are read in order, each overriding the keys it sets")->check(CLI::ExistingFile);
  cmd->add_option("--init", detector.init_model, "override training.init_model: start from this detector model file")->check(CLI::ExistingFile);
  cmd->add_option("--categories", detector.categories, "class catalog")->check(CLI::ExistingFile);
  cmd->add_option("--max-train-episodes", detector.max_train_episodes, "use the first N train episodes (0: all)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-val-episodes", detector.max_val_episodes, "load the first N val episodes (0: enough for val_scenes)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--epochs", detector.epochs, "override training.epochs")->check(CLI::PositiveNumber);
  cmd->add_option("--max-steps", detector.max_steps, "override training.max_steps (0: epochs decide)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--device", detector.device, "override training.device (cpu, cuda, cuda:N)");
  cmd->add_option("--threads", detector.threads, "override training.threads (0: LibTorch's default)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--seed", detector.seed, "override training.seed")->check(CLI::NonNegativeNumber);
  cmd->add_option("--crops", detector.crops, "override training.crops")->check(CLI::IsMember({"object_centred", "sliding"}));
  cmd->add_flag("--no-color", detector.no_color, "drop rgb from the input (appendix ablation)");
  cmd->add_flag("--no-augment", detector.no_augment, "no flips or rotations (appendix ablation)");
  cmd->add_flag("--no-schedule", detector.no_schedule, "a constant learning rate: no warm-up, no decay (appendix ablation)");
  cmd->add_option("--load-threads", detector.load_threads, "threads reading episodes (0: all cores)")->check(CLI::NonNegativeNumber);

  MatcherArgs matcher;
  CLI::App* mcmd = app.add_subcommand("matcher", "train a matcher on the train split's object maps");
  mcmd->add_option("--kind", matcher.kind, "h1l, h2l, h3l, sinkhorn, smnet, or mahalanobis (H-M's metric, JSON)")
      ->required()
      ->check(CLI::IsMember({"h1l", "h2l", "h3l", "sinkhorn", "smnet", "mahalanobis"}));
  mcmd->add_option("--dataset", matcher.dataset, "dataset directory")->required()->check(CLI::ExistingDirectory);
  mcmd->add_option("--maps", matcher.maps, "the train split's object maps (smnet-detect --dataset)")->required()->check(CLI::ExistingFile);
  mcmd->add_option("--out", matcher.out, "model file to write")->required();
  mcmd->add_option("--config", matcher.configs, "a YAML file whose `matcher` section overrides the kind's settings (net sizes, epochs, learning rate); several are read in order")->check(CLI::ExistingFile);
  mcmd->add_option("--max-episodes", matcher.max_episodes, "the first N train episodes (0: all)")->check(CLI::NonNegativeNumber);
  mcmd->add_option("--epochs", matcher.epochs, "override the kind's epochs")->check(CLI::PositiveNumber);
  mcmd->add_option("--threads", matcher.threads, "LibTorch threads (0: its default)")->check(CLI::NonNegativeNumber);
  mcmd->add_option("--seed", matcher.seed, "seed (default 2024)")->check(CLI::NonNegativeNumber);

  CLI11_PARSE(app, argc, argv);
  return smnet::RunTool("smnet-train", log_level, [&] {
    if (cmd->parsed()) return TrainDetectorCommand(detector);
    if (mcmd->parsed()) return TrainMatcherCommand(matcher);
    return 1;
  });
}
