#include "server/detect/detector_trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include "common/error.h"
#include "common/file_io.h"
#include "common/options.h"
#include "common/random.h"
#include "server/detect/cpu_allocator.h"
#include "server/detect/detection_metrics.h"
#include "server/detect/detector_model.h"
#include "server/detect/votenet_loss.h"
#include "server/torch_io/cpu_threads.h"
#include "server/torch_io/model_archive.h"

namespace smnet::detect {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

// The seed of stream `index` of `seed` (SplitMix64 of seed + golden * index).
uint64_t Mix(uint64_t seed, uint64_t index) { return Mix64(seed + kGoldenGamma * index); }

// One crop to draw per epoch: a box to centre on, or a window centre.
struct Sample {
  size_t scene = 0;
  size_t anchor = 0;
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
};

std::vector<Sample> MakeSamples(const std::vector<LabeledScene>& scenes, const DetectorTrainerOptions& options) {
  std::vector<Sample> samples;
  int64_t empty_boxes = 0;
  for (size_t s = 0; s < scenes.size(); ++s) {
    const LabeledScene& scene = scenes[s];
    if (options.crops == "object_centred") {
      // A box without a point of its own (a sensor dropped its every pixel, or a fused mesh lost it) is no
      // crop centre: a jittered, rotated crop around it may hold no point at all.
      for (size_t b = 0; b < scene.boxes.size(); ++b) {
        const Box3& box = scene.boxes[b].box;
        const bool has_points = std::any_of(scene.cloud.positions.begin(), scene.cloud.positions.end(),
                                            [&](const Eigen::Vector3f& p) {
                                              return box.Contains(p.cast<double>(), options.crop.instance_margin);
                                            });
        if (has_points) {
          samples.push_back({s, b, box.center.head<2>()});
        } else {
          ++empty_boxes;
        }
      }
      continue;
    }
    // Sliding crops: window centres on a grid of half the crop size, kept when they hold enough points
    // within the crop's height and its inscribed circle, which stays inside the crop at any yaw and flip.
    if (scene.cloud.empty()) continue;
    Eigen::Vector2f lo = scene.cloud.positions[0].head<2>(), hi = lo;
    for (const Eigen::Vector3f& p : scene.cloud.positions) {
      lo = lo.cwiseMin(p.head<2>());
      hi = hi.cwiseMax(p.head<2>());
    }
    const Eigen::Vector2d step = 0.5 * options.crop.size.head<2>();
    const double radius = step.minCoeff();
    for (double y = lo.y() + step.y(); y < hi.y() + step.y(); y += step.y()) {
      for (double x = lo.x() + step.x(); x < hi.x() + step.x(); x += step.x()) {
        int64_t count = 0;
        for (const Eigen::Vector3f& p : scene.cloud.positions) {
          const double height = p.z() - scene.floor_z;
          count += (p.head<2>().cast<double>() - Eigen::Vector2d(x, y)).norm() <= radius && height >= 0.0 &&
                   height <= options.crop.size.z();
        }
        if (count >= options.val_detector.min_window_points) samples.push_back({s, 0, Eigen::Vector2d(x, y)});
      }
    }
  }
  if (empty_boxes > 0) spdlog::warn("detector training: {} labelled boxes hold no point; they centre no crop", empty_boxes);
  return samples;
}

std::vector<size_t> EpochOrder(size_t n, uint64_t seed, int epoch) {
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = i;
  std::mt19937_64 rng(Mix(seed, 1000003 + static_cast<uint64_t>(epoch)));
  std::shuffle(order.begin(), order.end(), rng);
  return order;
}

struct Batch {
  int64_t step = 0;
  torch::Tensor points;
  std::vector<CropLabels> labels;
};

// Builds the batches of steps [first, last) on a thread of its own, a few ahead of the optimiser; each crop
// depends only on (seed, epoch, position), so the batches are the same however a run was interrupted.
class BatchProducer {
 public:
  BatchProducer(const std::vector<LabeledScene>& scenes, const std::vector<Sample>& samples,
                const DetectorTrainerOptions& options, int64_t first, int64_t last)
      : scenes_(scenes), samples_(samples), options_(options), next_(first), last_(last) {
    thread_ = std::thread([this] { Run(); });
  }
  ~BatchProducer() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }

  Batch Next() {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return !queue_.empty() || error_; });
    if (error_ && queue_.empty()) std::rethrow_exception(error_);
    Batch batch = std::move(queue_.front());
    queue_.pop_front();
    cv_.notify_all();
    return batch;
  }

 private:
  void Run() {
    try {
      const int64_t per_epoch = static_cast<int64_t>(samples_.size()) / options_.batch_size;
      int cached_epoch = -1;
      std::vector<size_t> order;
      for (int64_t step = next_; step < last_; ++step) {
        const int epoch = static_cast<int>(step / per_epoch);
        if (epoch != cached_epoch) {
          order = EpochOrder(samples_.size(), options_.seed, epoch);
          cached_epoch = epoch;
        }
        Batch batch = Make(step, epoch, order, per_epoch);
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock, [this] { return queue_.size() < 3 || stop_; });
        if (stop_) return;
        queue_.push_back(std::move(batch));
        cv_.notify_all();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
      cv_.notify_all();
    }
  }

  Batch Make(int64_t step, int epoch, const std::vector<size_t>& order, int64_t per_epoch) const {
    Batch batch;
    batch.step = step;
    const int64_t n = options_.crop.num_points;
    batch.points = torch::empty({options_.batch_size, n, kCropColumns}, torch::kFloat);
    const int64_t offset = (step % per_epoch) * options_.batch_size;
    for (int i = 0; i < options_.batch_size; ++i) {
      const size_t position = static_cast<size_t>(offset + i);
      const Sample& sample = samples_[order[position]];
      const LabeledScene& scene = scenes_[sample.scene];
      std::mt19937_64 rng(Mix(Mix(options_.seed, static_cast<uint64_t>(epoch)), position));
      const TrainingCrop crop =
          options_.crops == "object_centred"
              ? MakeObjectCentredCrop(scene.cloud, scene.floor_z, scene.boxes, sample.anchor, options_.crop, &rng)
              : MakeWindowCrop(scene.cloud, scene.floor_z, scene.boxes, sample.center, options_.crop, &rng);
      std::copy(crop.points.begin(), crop.points.end(), batch.points[i].data_ptr<float>());
      CropLabels labels;
      for (const LabeledBox& box : crop.boxes) {
        labels.boxes.push_back(box.box);
        labels.classes.push_back(box.label);
      }
      labels.point_instance = crop.point_instance;
      batch.labels.push_back(std::move(labels));
    }
    return batch;
  }

  const std::vector<LabeledScene>& scenes_;
  const std::vector<Sample>& samples_;
  const DetectorTrainerOptions& options_;
  int64_t next_;
  int64_t last_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Batch> queue_;
  std::exception_ptr error_;
  bool stop_ = false;
  std::thread thread_;
};

double LearningRate(const DetectorTrainerOptions& options, int64_t step, int64_t total_steps) {
  if (step < options.warmup_steps) return options.learning_rate * static_cast<double>(step + 1) / options.warmup_steps;
  const double t = static_cast<double>(step - options.warmup_steps) /
                   static_cast<double>(std::max<int64_t>(1, total_steps - options.warmup_steps));
  const double floor = options.learning_rate * options.final_lr_fraction;
  return floor + 0.5 * (options.learning_rate - floor) * (1.0 + std::cos(kPi * std::min(1.0, t)));
}

std::vector<std::array<double, 3>> MeanSizes(const std::vector<LabeledScene>& scenes, int num_classes) {
  std::vector<std::array<double, 3>> sums(static_cast<size_t>(num_classes), {0.0, 0.0, 0.0});
  std::vector<int64_t> counts(static_cast<size_t>(num_classes), 0);
  for (const LabeledScene& scene : scenes) {
    for (const LabeledBox& box : scene.boxes) {
      for (int c = 0; c < 3; ++c) sums[static_cast<size_t>(box.label)][static_cast<size_t>(c)] += box.box.size[c];
      ++counts[static_cast<size_t>(box.label)];
    }
  }
  for (size_t k = 0; k < sums.size(); ++k) {
    for (double& s : sums[k]) s = counts[k] > 0 ? s / static_cast<double>(counts[k]) : 1.0;
  }
  return sums;
}

void CheckScenes(const std::vector<LabeledScene>& scenes, int num_classes, const char* split) {
  for (const LabeledScene& scene : scenes) {
    for (const LabeledBox& box : scene.boxes) {
      if (box.label < 0 || box.label >= num_classes) {
        throw InputError(std::string(split) + " scene " + scene.id + ": label " + std::to_string(box.label) +
                         " is not one of the " + std::to_string(num_classes) + " classes");
      }
    }
  }
}

// mAP@0.25 and mAP@0.5 of `detector` over the first options.val_scenes of `val`.
std::pair<double, double> Validate(const DetectorModel& model, const std::vector<LabeledScene>& val,
                                   const DetectorTrainerOptions& options) {
  const Detector detector(model, options.val_detector);
  DetectionEvalOptions eval;
  eval.num_classes = static_cast<int>(model.class_names.size());
  eval.iou_thresholds = {0.25, 0.5};
  DetectionEvaluator evaluator(eval);
  const size_t count = std::min(val.size(), static_cast<size_t>(options.val_scenes));
  for (size_t i = 0; i < count; ++i) {
    std::vector<GroundTruthBox> truth;
    for (const LabeledBox& box : val[i].boxes) truth.push_back({box.box, box.label});
    evaluator.AddScene(detector.Detect(val[i].cloud), truth);
  }
  const DetectionEvalSummary summary = evaluator.Summarize();
  return {summary.thresholds[0].mean_average_precision, summary.thresholds[1].mean_average_precision};
}

// The CSV log: a header, then one row per logging interval and one per validation. On resume the rows
// after the checkpoint's step are dropped, so that the file never repeats a step.
class CsvLog {
 public:
  CsvLog(const std::string& path, const std::vector<std::string>& loss_names, int64_t keep_until_step) : path_(path) {
    std::ostringstream header;
    header << "kind,epoch,step,lr,seconds";
    for (const std::string& name : loss_names) header << "," << name;
    header << ",val_map25,val_map50";
    std::string kept = header.str() + "\n";
    if (keep_until_step >= 0 && fs::exists(path)) {
      std::istringstream old(ReadFileToString(path));
      std::string line;
      std::getline(old, line);
      while (std::getline(old, line)) {
        std::istringstream fields(line);
        std::string kind, epoch, step;
        std::getline(fields, kind, ',');
        std::getline(fields, epoch, ',');
        std::getline(fields, step, ',');
        if (!step.empty() && std::stoll(step) <= keep_until_step) kept += line + "\n";
      }
    }
    WriteFileAtomically(path, kept);
    num_losses_ = loss_names.size();
  }

  void Train(int epoch, int64_t step, double lr, double seconds, const std::vector<double>& losses) {
    std::ostringstream row;
    row << std::setprecision(6) << "train," << epoch << "," << step << "," << lr << "," << seconds;
    for (double v : losses) row << "," << v;
    row << ",,";
    Append(row.str());
  }

  void Val(int epoch, int64_t step, double seconds, double map25, double map50) {
    std::ostringstream row;
    row << std::setprecision(6) << "val," << epoch << "," << step << ",," << seconds;
    for (size_t i = 0; i < num_losses_; ++i) row << ",";
    row << "," << map25 << "," << map50;
    Append(row.str());
  }

 private:
  void Append(const std::string& row) {
    std::ofstream out(path_, std::ios::app);
    out << row << "\n";
    out.flush();
    if (!out) throw Error("cannot append to " + path_);
  }

  std::string path_;
  size_t num_losses_ = 0;
};

void SaveCheckpoint(const DetectorModel& model, torch::optim::Adam& optimizer, int64_t step, double train_seconds,
                    const std::string& path) {
  torch::serialize::OutputArchive archive;
  torch::serialize::OutputArchive model_archive, optimizer_archive;
  WriteDetectorModel(model, &model_archive);
  optimizer.save(optimizer_archive);
  archive.write("model", model_archive);
  archive.write("optimizer", optimizer_archive);
  archive.write("step", c10::IValue(step));
  archive.write("train_seconds", c10::IValue(train_seconds));
  torch_io::SaveArchive(archive, path);
}

}  // namespace

DetectorTrainerOptions::DetectorTrainerOptions() {
  val_detector.score_threshold = 0.05;
  val_detector.nms = NmsOptions{0.25, true};
}

void DetectorTrainerOptions::Check() const {
  model.Check();
  loss.Check();
  crop.Check();
  if (crops != "object_centred" && crops != "sliding") {
    throw OptionsError("DetectorTrainerOptions.crops must be object_centred or sliding, got '" + crops + "'");
  }
  CheckOptionRange("DetectorTrainerOptions", "epochs", epochs, 1, 100000);
  CheckOptionRange("DetectorTrainerOptions", "max_steps", max_steps, int64_t{0}, int64_t{1} << 40);
  CheckOptionRange("DetectorTrainerOptions", "batch_size", batch_size, 1, 1024);
  CheckOptionRange("DetectorTrainerOptions", "learning_rate", learning_rate, 1e-8, 1.0);
  CheckOptionRange("DetectorTrainerOptions", "weight_decay", weight_decay, 0.0, 1.0);
  CheckOptionRange("DetectorTrainerOptions", "warmup_steps", warmup_steps, 0, 1000000);
  CheckOptionRange("DetectorTrainerOptions", "final_lr_fraction", final_lr_fraction, 0.0, 1.0);
  CheckOptionRange("DetectorTrainerOptions", "checkpoint_seconds", checkpoint_seconds, 1.0, 1e6);
  CheckOptionRange("DetectorTrainerOptions", "log_every_steps", log_every_steps, 1, 1000000);
  CheckOptionRange("DetectorTrainerOptions", "val_scenes", val_scenes, 0, 1000000);
  val_detector.Check();
  if (freeze_backbone && init_model.empty()) {
    throw OptionsError("DetectorTrainerOptions.freeze_backbone needs init_model: a random backbone cannot stay fixed");
  }
  CheckOptionRange("DetectorTrainerOptions", "threads", threads, 0, 1024);
  CheckOptionRange("DetectorTrainerOptions", "stop_after_steps", stop_after_steps, int64_t{0}, int64_t{1} << 40);
  if (crop.num_points < model.sa[0].num_centroids) {
    throw OptionsError("DetectorTrainerOptions.crop.num_points (" + std::to_string(crop.num_points) +
                       ") is below the model's sa1.num_centroids (" + std::to_string(model.sa[0].num_centroids) + ")");
  }
}

void ReadOptions(const OptionsNode& root, DetectorTrainerOptions* options) {
  if (root.Has("model")) ReadOptions(root.Child("model"), &options->model);
  if (root.Has("loss")) {
    const OptionsNode node = root.Child("loss");
    ReadOptions(node, &options->loss);
    node.CheckNoUnknownKeys();
  }
  if (root.Has("crop")) {
    const OptionsNode node = root.Child("crop");
    ReadOptions(node, &options->crop);
    node.CheckNoUnknownKeys();
  }
  if (root.Has("val_detector")) ReadOptions(root.Child("val_detector"), &options->val_detector);
  if (root.Has("training")) {
    const OptionsNode node = root.Child("training");
    node.Get("crops", &options->crops);
    node.Get("mean_sizes_from_data", &options->mean_sizes_from_data);
    node.Get("epochs", &options->epochs);
    node.Get("max_steps", &options->max_steps);
    node.Get("batch_size", &options->batch_size);
    node.Get("learning_rate", &options->learning_rate);
    node.Get("weight_decay", &options->weight_decay);
    node.Get("warmup_steps", &options->warmup_steps);
    node.Get("final_lr_fraction", &options->final_lr_fraction);
    node.Get("checkpoint_seconds", &options->checkpoint_seconds);
    node.Get("log_every_steps", &options->log_every_steps);
    node.Get("val_scenes", &options->val_scenes);
    node.Get("init_model", &options->init_model);
    node.Get("freeze_backbone", &options->freeze_backbone);
    node.Get("device", &options->device);
    node.Get("threads", &options->threads);
    node.Get("stop_after_steps", &options->stop_after_steps);
    int64_t seed = static_cast<int64_t>(options->seed);
    node.Get("seed", &seed);
    options->seed = static_cast<uint64_t>(seed);
    node.CheckNoUnknownKeys();
  }
}

std::string DetectorTrainingSummary::BriefReport() const {
  std::ostringstream out;
  out << std::setprecision(4) << "detector training: " << steps << " of " << total_steps << " steps, " << epochs_done << " epochs, "
      << train_seconds / 60.0 << " min of training";
  if (resumed_at_step >= 0) out << " (resumed at step " << resumed_at_step << ")";
  out << ", val mAP@0.25 " << val_map25 << ", mAP@0.5 " << val_map50;
  out << (finished ? ", model " + model_path : ", stopped early: run again to resume");
  return out.str();
}

DetectorTrainingSummary TrainDetector(const std::vector<LabeledScene>& train, const std::vector<LabeledScene>& val,
                                      const std::vector<std::string>& class_names,
                                      const DetectorTrainerOptions& given, const std::string& out_dir) {
  given.Check();
  DetectorTrainerOptions options = given;
  const int num_classes = static_cast<int>(class_names.size());
  if (num_classes == 0) throw InputError("detector training: no class names");
  CheckScenes(train, num_classes, "train");
  CheckScenes(val, num_classes, "val");
  InstallCachingCpuAllocator();
  torch_io::SetCpuThreads(options.threads);
  const torch::Device device = ParseDevice(options.device);
  DetectorModel initial;
  if (!options.init_model.empty()) {
    initial = LoadDetectorModel(options.init_model, device);
    if (initial.class_names != class_names) {
      throw InputError(options.init_model + ": its classes are not the data's (configs/categories.yaml)");
    }
    VoteNetOptions without_sizes = initial.net->options();
    without_sizes.mean_sizes = options.model.mean_sizes;
    if (VoteNetOptionsToYaml(without_sizes) != VoteNetOptionsToYaml(options.model)) {
      throw OptionsError("DetectorTrainerOptions.init_model " + options.init_model +
                         " was built with other model options than DetectorTrainerOptions.model");
    }
    options.model = initial.net->options();
  } else if (options.mean_sizes_from_data) {
    options.model.mean_sizes = MeanSizes(train, num_classes);
  }
  if (options.model.NumClasses() != num_classes) {
    throw OptionsError("DetectorTrainerOptions.model.mean_sizes has " + std::to_string(options.model.NumClasses()) +
                       " classes, the data " + std::to_string(num_classes));
  }
  fs::create_directories(out_dir);
  const std::string checkpoint_path = (fs::path(out_dir) / "checkpoint.pt").string();
  const std::string model_path = (fs::path(out_dir) / "model.pt").string();

  const std::vector<Sample> samples = MakeSamples(train, options);
  const int64_t per_epoch = static_cast<int64_t>(samples.size()) / options.batch_size;
  if (per_epoch == 0) {
    throw InputError("detector training: " + std::to_string(samples.size()) + " crops, fewer than one batch of " +
                     std::to_string(options.batch_size));
  }
  const int64_t total_steps = options.max_steps > 0 ? options.max_steps : per_epoch * options.epochs;

  torch::manual_seed(options.seed);
  DetectorModel model = initial;
  if (!model.net) {
    model.class_names = class_names;
    model.net = VoteNet(options.model);
    model.net->to(device);
  }
  DetectorTrainingSummary summary;
  int64_t step = 0;
  double train_seconds = 0.0;
  torch::serialize::InputArchive archive, optimizer_archive;
  const bool resume = fs::exists(checkpoint_path);
  if (resume) {
    torch_io::LoadArchive(checkpoint_path, &archive);
    constexpr const char* kWhat = "detector training checkpoint";
    torch::serialize::InputArchive model_archive;
    torch_io::ReadArchive(&archive, "model", kWhat, checkpoint_path, &model_archive);
    torch_io::ReadArchive(&archive, "optimizer", kWhat, checkpoint_path, &optimizer_archive);
    step = torch_io::ReadInt(&archive, "step", kWhat, checkpoint_path);
    train_seconds = torch_io::ReadDouble(&archive, "train_seconds", kWhat, checkpoint_path);
    DetectorModel restored = ReadDetectorModel(&model_archive, device, checkpoint_path);
    if (VoteNetOptionsToYaml(restored.net->options()) != VoteNetOptionsToYaml(options.model) ||
        restored.class_names != class_names) {
      throw InputError(checkpoint_path + ": was trained with other model options or classes; remove it or use them");
    }
    model = restored;
    summary.resumed_at_step = step;
    spdlog::info("resuming detector training from {} at step {} of {}", checkpoint_path, step, total_steps);
  }
  if (options.freeze_backbone) model.net->FreezeBackbone();
  torch::optim::Adam optimizer(model.net->TrainableParameters(),
                               torch::optim::AdamOptions(options.learning_rate).weight_decay(options.weight_decay));
  if (resume) optimizer.load(optimizer_archive);
  spdlog::info("detector training: {} train scenes, {} {} crops, {} steps per epoch of batch {}, {} steps, device {}",
               train.size(), samples.size(), options.crops, per_epoch, options.batch_size, total_steps, device.str());
  if (!options.init_model.empty()) {
    spdlog::info("detector training starts from {}{}", options.init_model,
                 options.freeze_backbone ? ", its backbone fixed" : "");
  }

  const std::vector<std::string>& loss_names = VoteNetLosses::Names();
  const size_t total_index =
      static_cast<size_t>(std::find(loss_names.begin(), loss_names.end(), "total") - loss_names.begin());
  const int64_t first_step = step;
  CsvLog log((fs::path(out_dir) / "log.csv").string(), loss_names, summary.resumed_at_step);

  summary.val_map25 = summary.val_map50 = std::numeric_limits<double>::quiet_NaN();
  const double resumed_seconds = train_seconds;
  auto last_checkpoint = std::chrono::steady_clock::now();
  std::vector<double> loss_sums(loss_names.size(), 0.0);
  int logged = 0;
  {
    BatchProducer producer(train, samples, options, step, total_steps);
    const int64_t stop_at =
        options.stop_after_steps > 0 ? std::min(total_steps, step + options.stop_after_steps) : total_steps;
    while (step < stop_at) {
      const auto step_start = std::chrono::steady_clock::now();
      Batch batch = producer.Next();
      SMNET_CHECK(batch.step == step);
      const double lr = LearningRate(options, step, total_steps);
      for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
      model.net->train();
      const VoteNetOutput output = model.net->forward(batch.points.to(device));
      const VoteNetTargets targets = MakeVoteNetTargets(batch.labels, device);
      const VoteNetLosses losses = ComputeVoteNetLoss(output, targets, model.net->mean_sizes(), options.loss);
      const double total = losses.total.item<double>();
      if (!std::isfinite(total)) throw Error("detector training: the loss is not finite at step " + std::to_string(step));
      optimizer.zero_grad();
      losses.total.backward();
      optimizer.step();
      ++step;
      train_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - step_start).count();
      const std::vector<std::pair<std::string, double>> values = losses.Values();
      for (size_t i = 0; i < values.size(); ++i) loss_sums[i] += values[i].second;
      const int epoch = static_cast<int>((step - 1) / per_epoch);
      if (++logged == options.log_every_steps || step % per_epoch == 0 || step == total_steps) {
        for (double& v : loss_sums) v /= logged;
        log.Train(epoch, step, lr, train_seconds, loss_sums);
        spdlog::info("step {}/{} epoch {} lr {:.2e} loss {:.3f} ({:.2f} s/step)", step, total_steps, epoch, lr,
                     loss_sums[total_index], (train_seconds - resumed_seconds) / static_cast<double>(step - first_step));
        std::fill(loss_sums.begin(), loss_sums.end(), 0.0);
        logged = 0;
      }
      const bool epoch_end = step % per_epoch == 0 || step == total_steps;
      if (epoch_end) {
        model.net->eval();
        if (options.val_scenes > 0 && !val.empty()) {
          const auto val_start = std::chrono::steady_clock::now();
          std::tie(summary.val_map25, summary.val_map50) = Validate(model, val, options);
          const double val_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - val_start).count();
          log.Val(epoch, step, train_seconds, summary.val_map25, summary.val_map50);
          spdlog::info("epoch {} val mAP@0.25 {:.4f} mAP@0.5 {:.4f} ({:.0f} s)", epoch, summary.val_map25,
                       summary.val_map50, val_seconds);
        }
      }
      if (epoch_end || step == stop_at || std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint).count() >=
                           options.checkpoint_seconds) {
        SaveCheckpoint(model, optimizer, step, train_seconds, checkpoint_path);
        last_checkpoint = std::chrono::steady_clock::now();
      }
    }
  }
  summary.steps = step;
  summary.total_steps = total_steps;
  summary.finished = step == total_steps;
  if (summary.finished) {
    model.net->eval();
    SaveDetectorModel(model, model_path);
  }
  summary.epochs_done = static_cast<int>(step / per_epoch);
  summary.train_seconds = train_seconds;
  summary.model_path = model_path;
  return summary;
}

}  // namespace smnet::detect
