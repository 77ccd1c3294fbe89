#include "server/detect/detector.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>

#include <spdlog/spdlog.h>
#include <tbb/task_arena.h>
#include <torch/torch.h>

#include "common/error.h"
#include "common/options.h"
#include "common/random.h"
#include "server/detect/cpu_allocator.h"
#include "server/detect/dense_kernels.h"
#include "server/detect/detector_model.h"
#include "server/detect/training_crops.h"
#include "server/detect/votenet_decode.h"

namespace smnet::detect {
namespace {

// One sliding window: its centre (x, y) and the z of its bottom face, metres, tour frame.
struct Window {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double bottom_z = 0.0;
  int64_t num_points = 0;
};

// Window centres along one axis covering [lo, hi]: the first window starts at lo, the last ends at or past hi.
std::vector<double> AxisStarts(double lo, double hi, double size, double stride) {
  const int count = std::max(1, static_cast<int>(std::ceil((hi - lo - size) / stride - 1e-9)) + 1);
  std::vector<double> starts(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) starts[static_cast<size_t>(i)] = lo + i * stride;
  return starts;
}

// The non-empty windows over `cloud`, with their point counts (row-major over z, y, x).
std::vector<Window> PlanWindows(const PointCloud& cloud, double floor_z, const DetectorOptions& options,
                                int* planned) {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f hi = -lo;
  for (const Eigen::Vector3f& p : cloud.positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d size = options.window_size, stride = options.window_stride;
  const std::vector<double> xs = AxisStarts(lo.x(), hi.x(), size.x(), stride.x());
  const std::vector<double> ys = AxisStarts(lo.y(), hi.y(), size.y(), stride.y());
  const std::vector<double> zs = AxisStarts(floor_z, std::max<double>(hi.z(), floor_z), size.z(), stride.z());
  std::vector<Window> windows;
  for (double z : zs) {
    for (double y : ys) {
      for (double x : xs) windows.push_back({Eigen::Vector2d(x + 0.5 * size.x(), y + 0.5 * size.y()), z, 0});
    }
  }
  *planned = static_cast<int>(windows.size());
  // Count the points of every window; a window holding too few is not worth a forward pass.
  for (const Eigen::Vector3f& p : cloud.positions) {
    for (Window& w : windows) {
      if (std::abs(p.x() - w.center.x()) <= 0.5 * size.x() && std::abs(p.y() - w.center.y()) <= 0.5 * size.y() &&
          p.z() >= w.bottom_z && p.z() <= w.bottom_z + size.z()) {
        ++w.num_points;
      }
    }
  }
  windows.erase(std::remove_if(windows.begin(), windows.end(),
                               [&](const Window& w) { return w.num_points < options.min_window_points; }),
                windows.end());
  return windows;
}

DescriptorSource ParseDescriptorSource(const std::string& name) {
  if (name == "seeds") return DescriptorSource::kSeeds;
  if (name == "proposal") return DescriptorSource::kProposal;
  return DescriptorSource::kNone;
}

// Mirrors the x (view bit 0) and y (view bit 1) columns of a window crop: test-time augmentation.
void MirrorCrop(int view, TrainingCrop* crop) {
  for (size_t r = 0; r < crop->size(); ++r) {
    float* row = crop->points.data() + r * kCropColumns;
    if ((view & 1) != 0) row[0] = -row[0];
    if ((view & 2) != 0) row[1] = -row[1];
  }
}

// Maps a box found in a mirrored view of a window back to the window's frame.
void UnmirrorBox(int view, Box3* box) {
  if ((view & 1) != 0) {
    box->center.x() = -box->center.x();
    box->yaw = M_PI - box->yaw;
  }
  if ((view & 2) != 0) {
    box->center.y() = -box->center.y();
    box->yaw = -box->yaw;
  }
  box->yaw = WrapAngle(box->yaw);
}

// The sampling seed of window `index`: its own stream of the detector's seed.
uint64_t WindowSeed(uint64_t seed, size_t index) { return Mix64(seed + kGoldenGamma * index); }

void CheckCloud(const PointCloud& cloud) {
  cloud.CheckConsistent();
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (!cloud.positions[i].allFinite()) throw InputError("detector input: point " + std::to_string(i) + " is not finite");
  }
}

// The lean engine on a CPU without AVX2 runs its portable kernel, several times slower than LibTorch.
void WarnWithoutFastKernels(const DetectorOptions& options) {
  if (options.engine == "lean" && SupportedDenseKernels().back() == DenseKernel::kPortable) {
    spdlog::warn("detector: this CPU has no AVX2 + FMA, so the lean engine runs its portable kernel; "
                 "engine: torch is faster here");
  }
}

}  // namespace

void DetectorOptions::Check() const {
  for (int c = 0; c < 3; ++c) {
    const char* axis = c == 0 ? "x" : c == 1 ? "y" : "z";
    CheckOptionRange("DetectorOptions", (std::string("window_size.") + axis).c_str(), window_size[c], 0.1, 100.0);
    CheckOptionRange("DetectorOptions", (std::string("window_stride.") + axis).c_str(), window_stride[c], 0.05,
                     window_size[c]);
  }
  CheckOptionRange("DetectorOptions", "window_points", window_points, 16, 1000000);
  CheckOptionRange("DetectorOptions", "min_window_points", min_window_points, 1, 100000000);
  CheckOptionRange("DetectorOptions", "proposal_margin", proposal_margin, 0.0,
                   0.5 * std::min(window_size.x() - window_stride.x(), window_size.y() - window_stride.y()));
  if (mirror_views != 1 && mirror_views != 2 && mirror_views != 4) {
    throw OptionsError("DetectorOptions.mirror_views must be 1, 2 or 4, got " + std::to_string(mirror_views));
  }
  CheckOptionRange("DetectorOptions", "num_proposals", num_proposals, 0, 4096);
  CheckOptionRange("DetectorOptions", "batch_size", batch_size, 1, 256);
  CheckOptionRange("DetectorOptions", "score_threshold", score_threshold, 0.0, 1.0);
  nms.Check();
  CheckOptionRange("DetectorOptions", "fusion_iou", fusion_iou, 0.0, 1.0);
  scan.Check();
  for (const std::string& name : floor_classes) {
    if (name.empty()) throw OptionsError("DetectorOptions.floor_classes: an empty class name");
  }
  CheckOptionRange("DetectorOptions", "max_rest_gap", max_rest_gap, 0.0, 10.0);
  if (descriptor != "seeds" && descriptor != "proposal" && descriptor != "none") {
    throw OptionsError("DetectorOptions.descriptor must be seeds, proposal or none, got '" + descriptor + "'");
  }
  if (engine != "torch" && engine != "lean") {
    throw OptionsError("DetectorOptions.engine must be torch or lean, got '" + engine + "'");
  }
  if (engine == "lean" && device != "cpu") {
    throw OptionsError("DetectorOptions.engine lean runs on the CPU only, but device is '" + device + "'");
  }
  CheckOptionRange("DetectorOptions", "threads", threads, 0, 1024);
}

void ReadOptions(const OptionsNode& node, DetectorOptions* options) {
  for (const char* key : {"window_size", "window_stride"}) {
    if (!node.Has(key)) continue;
    std::vector<double> v;
    node.Get(key, &v);
    if (v.size() != 3) throw OptionsError(node.Where(key) + "expected three numbers (x, y, z)");
    (std::string(key) == "window_size" ? options->window_size : options->window_stride) = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  node.Get("window_points", &options->window_points);
  node.Get("min_window_points", &options->min_window_points);
  node.Get("proposal_margin", &options->proposal_margin);
  node.Get("num_proposals", &options->num_proposals);
  node.Get("mirror_views", &options->mirror_views);
  node.Get("batch_size", &options->batch_size);
  node.Get("score_threshold", &options->score_threshold);
  if (node.Has("nms")) ReadOptions(node.Child("nms"), &options->nms);
  node.Get("fusion_iou", &options->fusion_iou);
  if (node.Has("scan")) ReadOptions(node.Child("scan"), &options->scan);
  node.Get("floor_classes", &options->floor_classes);
  node.Get("max_rest_gap", &options->max_rest_gap);
  node.Get("descriptor", &options->descriptor);
  node.Get("engine", &options->engine);
  node.Get("device", &options->device);
  node.Get("threads", &options->threads);
  int64_t seed = static_cast<int64_t>(options->seed);
  node.Get("seed", &seed);
  options->seed = static_cast<uint64_t>(seed);
  node.CheckNoUnknownKeys();
  options->Check();
}

std::string DetectionSummary::BriefReport() const {
  std::ostringstream out;
  out.precision(3);
  out << "detector: " << input_points << " points, " << windows_run << " of " << windows_planned
      << " windows run, " << proposals << " proposals, " << above_threshold << " above threshold, "
      << detections + dropped_floating << " after NMS, " << dropped_floating << " dropped as resting on nothing, "
      << seconds << " s; " << scan.BriefReport();
  return out.str();
}

struct Detector::Impl {
  DetectorModel model;
  DetectorOptions options;
  torch::Device device{torch::kCPU};
  // The lean engine's folded weights when options.engine is "lean".
  std::unique_ptr<LeanVoteNet> lean;
  // The lean engine's threads when options.threads is set (otherwise TBB's default arena, every core).
  std::unique_ptr<tbb::task_arena> arena;
  // Per model class: whether its objects stand on the floor (options.floor_classes).
  std::vector<bool> on_floor;

  // Resolves options.floor_classes against the model's classes; throws OptionsError naming an unknown one.
  void ResolveFloorClasses() {
    on_floor.assign(model.class_names.size(), false);
    for (const std::string& name : options.floor_classes) {
      const auto it = std::find(model.class_names.begin(), model.class_names.end(), name);
      if (it == model.class_names.end()) {
        std::string known;
        for (const std::string& c : model.class_names) known += (known.empty() ? "" : ", ") + c;
        throw OptionsError("DetectorOptions.floor_classes: '" + name + "' is not a class of the model (" + known + ")");
      }
      on_floor[static_cast<size_t>(it - model.class_names.begin())] = true;
    }
  }

  bool OnFloor(int label) const {
    return label >= 0 && static_cast<size_t>(label) < on_floor.size() && on_floor[static_cast<size_t>(label)];
  }

  // Window crops of `cloud`: points in each window's frame (origin at its centre and bottom), sampled.
  std::vector<TrainingCrop> MakeCrops(const PointCloud& cloud, const std::vector<Window>& windows,
                                      const std::vector<size_t>& which) const {
    CropOptions crop;
    crop.size = options.window_size;
    crop.num_points = options.window_points;
    crop.flip = false;
    crop.rotate = false;
    std::vector<TrainingCrop> crops(which.size());
    at::parallel_for(0, static_cast<int64_t>(which.size()), 1, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) {
        const Window& w = windows[which[static_cast<size_t>(i)]];
        std::mt19937_64 rng(WindowSeed(options.seed, which[static_cast<size_t>(i)]));
        crops[static_cast<size_t>(i)] = MakeWindowCrop(cloud, w.bottom_z, {}, w.center, crop, &rng);
      }
    });
    return crops;
  }

  VoteNetOutput Forward(const std::vector<TrainingCrop>& crops) const {
    const int64_t n = options.window_points;
    torch::Tensor input = torch::empty({static_cast<int64_t>(crops.size()), n, kCropColumns}, torch::kFloat);
    for (size_t i = 0; i < crops.size(); ++i) {
      std::copy(crops[i].points.begin(), crops[i].points.end(), input[static_cast<int64_t>(i)].data_ptr<float>());
    }
    if (lean) {
      if (!arena) return LeanForward(*lean, input, model.net->mean_sizes());
      VoteNetOutput out;
      arena->execute([&] { out = LeanForward(*lean, input, model.net->mean_sizes()); });
      return out;
    }
    VoteNet net = model.net;  // a holder sharing the weights: forward is not const
    return net->forward(input.to(device));
  }

  // Runs `fn(i, view, output, b)` for every window which[i] and each of its `views` mirrored views
  // (see MirrorCrop), with the view's network output at batch row b; about batch_size views per pass.
  void RunWindows(const PointCloud& cloud, const std::vector<Window>& windows, const std::vector<size_t>& which,
                  int views, const std::function<void(size_t, int, const VoteNetOutput&, int64_t)>& fn,
                  const std::function<void(double)>& progress) const {
    torch::NoGradGuard no_grad;
    const size_t batch = static_cast<size_t>(std::max(1, options.batch_size / views));
    for (size_t start = 0; start < which.size(); start += batch) {
      const std::vector<size_t> part(which.begin() + static_cast<std::ptrdiff_t>(start),
                                     which.begin() + static_cast<std::ptrdiff_t>(std::min(start + batch, which.size())));
      const std::vector<TrainingCrop> crops = MakeCrops(cloud, windows, part);
      std::vector<TrainingCrop> viewed;
      viewed.reserve(crops.size() * static_cast<size_t>(views));
      for (const TrainingCrop& crop : crops) {
        for (int view = 0; view < views; ++view) {
          viewed.push_back(crop);
          MirrorCrop(view, &viewed.back());
        }
      }
      const VoteNetOutput output = Forward(viewed);
      for (size_t i = 0; i < part.size(); ++i) {
        for (int view = 0; view < views; ++view) {
          fn(start + i, view, output, static_cast<int64_t>(i) * views + view);
        }
      }
      if (progress) progress(static_cast<double>(start + part.size()) / static_cast<double>(which.size()));
    }
  }
};

Detector::Detector(const std::string& model_path, const DetectorOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  InstallCachingCpuAllocator();
  impl_->options = options;
  impl_->device = ParseDevice(options.device);
  if (options.threads > 0) torch::set_num_threads(options.threads);
  impl_->model = LoadDetectorModel(model_path, impl_->device);
  if (options.num_proposals > 0) impl_->model = WithNumProposals(impl_->model, options.num_proposals);
  impl_->ResolveFloorClasses();
  if (options.engine == "lean") impl_->lean = std::make_unique<LeanVoteNet>(MakeLeanVoteNet(impl_->model.net));
  if (options.threads > 0) impl_->arena = std::make_unique<tbb::task_arena>(options.threads);
  WarnWithoutFastKernels(options);
}

Detector::Detector(const DetectorModel& model, const DetectorOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  SMNET_CHECK(model.net);
  InstallCachingCpuAllocator();
  impl_->options = options;
  impl_->model = options.num_proposals > 0 ? WithNumProposals(model, options.num_proposals) : model;
  impl_->device = model.net->parameters().front().device();
  impl_->ResolveFloorClasses();
  if (options.engine == "lean") {
    if (!impl_->device.is_cpu()) {
      throw OptionsError("DetectorOptions.engine lean runs on the CPU only, the model is on " + impl_->device.str());
    }
    impl_->lean = std::make_unique<LeanVoteNet>(MakeLeanVoteNet(impl_->model.net));
  }
  if (options.threads > 0) impl_->arena = std::make_unique<tbb::task_arena>(options.threads);
  WarnWithoutFastKernels(options);
}

Detector::~Detector() = default;
Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;

const std::vector<std::string>& Detector::class_names() const { return impl_->model.class_names; }
const DetectorOptions& Detector::options() const { return impl_->options; }

int Detector::descriptor_dim() const {
  switch (ParseDescriptorSource(impl_->options.descriptor)) {
    case DescriptorSource::kSeeds: return impl_->model.net->options().SeedFeatureDim();
    case DescriptorSource::kProposal: return impl_->model.net->options().proposal_mlp.back();
    case DescriptorSource::kNone: return 0;
  }
  return 0;
}

std::vector<Detection> Detector::Detect(const PointCloud& cloud, DetectionSummary* summary,
                                        const std::function<void(double)>& progress) const {
  const auto start = std::chrono::steady_clock::now();
  CheckCloud(cloud);
  DetectionSummary stats;
  stats.input_points = static_cast<int64_t>(cloud.size());
  std::vector<Detection> kept;
  if (!cloud.empty()) {
    const DetectorOptions& options = impl_->options;
    stats.scan = PrepareScan(cloud, options.scan, options.seed);
    const PreparedScan& scan = stats.scan;
    const std::vector<Window> windows = PlanWindows(scan.cloud, scan.floor_z, options, &stats.windows_planned);
    stats.windows_run = static_cast<int>(windows.size());
    std::vector<size_t> all(windows.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = i;
    const DescriptorSource source = ParseDescriptorSource(options.descriptor);
    const torch::Tensor mean_sizes = impl_->model.net->mean_sizes();
    impl_->RunWindows(
        scan.cloud, windows, all, options.mirror_views,
        [&](size_t i, int view, const VoteNetOutput& output, int64_t b) {
          const Window& w = windows[all[i]];
          for (Detection& d : DecodeProposals(output, mean_sizes, b, source)) {
            ++stats.proposals;
            if (d.score < options.score_threshold) continue;
            UnmirrorBox(view, &d.box);
            if (std::abs(d.box.center.x()) > 0.5 * options.window_size.x() - options.proposal_margin ||
                std::abs(d.box.center.y()) > 0.5 * options.window_size.y() - options.proposal_margin) {
              continue;
            }
            d.box.center += Eigen::Vector3d(w.center.x(), w.center.y(), w.bottom_z);
            kept.push_back(std::move(d));
          }
        },
        progress);
    stats.above_threshold = static_cast<int>(kept.size());
    std::vector<Box3> boxes;
    std::vector<double> scores;
    std::vector<int> labels;
    for (const Detection& d : kept) {
      boxes.push_back(d.box);
      scores.push_back(d.score);
      labels.push_back(d.label);
    }
    const std::vector<size_t> survivors = NonMaxSuppression3D(boxes, scores, options.nms, &labels);
    std::vector<Detection> result;
    result.reserve(survivors.size());
    for (size_t i : survivors) result.push_back(std::move(kept[i]));
    if (options.fusion_iou > 0.0) {
      const std::vector<std::vector<size_t>> groups =
          FusionGroups(boxes, survivors, options.fusion_iou, options.nms.class_aware ? &labels : nullptr);
      for (size_t r = 0; r < result.size(); ++r) result[r].box = FuseBoxes(boxes, scores, groups[r]);
    }
    kept.clear();
    for (Detection& d : result) {
      if (!RestsOnSupport(scan.cloud, scan.floor_z, d.box, impl_->OnFloor(d.label), options.max_rest_gap)) {
        ++stats.dropped_floating;
        continue;
      }
      d.box = ToScanFrame(scan, d.box);
      kept.push_back(std::move(d));
    }
    stats.scan.cloud = PointCloud();
  }
  stats.detections = static_cast<int>(kept.size());
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (summary != nullptr) *summary = stats;
  return kept;
}

std::vector<std::vector<float>> Detector::DescribeBoxes(const PointCloud& cloud, const std::vector<Box3>& boxes) const {
  CheckCloud(cloud);
  for (size_t i = 0; i < boxes.size(); ++i) {
    if (!boxes[i].IsValid()) throw InputError("DescribeBoxes: box " + std::to_string(i) + " is not a valid box");
  }
  const int dim = impl_->model.net->options().SeedFeatureDim();
  std::vector<std::vector<float>> descriptors(boxes.size(), std::vector<float>(static_cast<size_t>(dim), 0.0f));
  if (boxes.empty() || cloud.empty()) return descriptors;
  const DetectorOptions& options = impl_->options;
  const PreparedScan scan = PrepareScan(cloud, options.scan, options.seed);
  int planned = 0;
  const std::vector<Window> windows = PlanWindows(scan.cloud, scan.floor_z, options, &planned);
  if (windows.empty()) return descriptors;
  std::vector<Box3> levelled(boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) levelled[i] = ToLevelledFrame(scan, boxes[i]);
  // The window nearest each box's centre (bird's eye, then vertically).
  std::vector<size_t> nearest(boxes.size());
  std::vector<size_t> which;
  for (size_t i = 0; i < boxes.size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (size_t w = 0; w < windows.size(); ++w) {
      const double dz = levelled[i].center.z() - (windows[w].bottom_z + 0.5 * options.window_size.z());
      const double d = (levelled[i].center.head<2>() - windows[w].center).squaredNorm() + 1e-3 * dz * dz;
      if (d < best) {
        best = d;
        nearest[i] = w;
      }
    }
    which.push_back(nearest[i]);
  }
  std::sort(which.begin(), which.end());
  which.erase(std::unique(which.begin(), which.end()), which.end());
  impl_->RunWindows(
      scan.cloud, windows, which, 1,
      [&](size_t i, int, const VoteNetOutput& output, int64_t b) {
        const Window& w = windows[which[i]];
        const torch::Tensor xyz = output.seed_xyz[b].to(torch::kCPU, torch::kDouble).contiguous();
        const torch::Tensor features = output.seed_features[b].t().to(torch::kCPU, torch::kFloat).contiguous();
        const int64_t num_seeds = xyz.size(0);
        const double* p = xyz.data_ptr<double>();
        const float* f = features.data_ptr<float>();
        const Eigen::Vector3d offset(w.center.x(), w.center.y(), w.bottom_z);
        for (size_t k = 0; k < boxes.size(); ++k) {
          if (nearest[k] != which[i]) continue;
          std::vector<std::pair<double, int64_t>> by_distance;
          std::vector<int64_t> inside;
          for (int64_t s = 0; s < num_seeds; ++s) {
            const Eigen::Vector3d q = Eigen::Vector3d(p[3 * s], p[3 * s + 1], p[3 * s + 2]) + offset;
            if (levelled[k].Contains(q)) inside.push_back(s);
            by_distance.emplace_back((q - levelled[k].center).squaredNorm(), s);
          }
          if (inside.empty()) {
            const size_t take = std::min<size_t>(8, by_distance.size());
            std::partial_sort(by_distance.begin(), by_distance.begin() + static_cast<std::ptrdiff_t>(take), by_distance.end());
            for (size_t j = 0; j < take; ++j) inside.push_back(by_distance[j].second);
          }
          std::vector<float>& out = descriptors[k];
          for (int64_t s : inside) {
            for (int c = 0; c < dim; ++c) out[static_cast<size_t>(c)] += f[s * dim + c];
          }
          for (float& v : out) v /= static_cast<float>(inside.size());
        }
      },
      nullptr);
  return descriptors;
}

}  // namespace smnet::detect
