#include "server/detect/detector.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>

#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>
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
#include "server/torch_io/cpu_threads.h"

namespace smnet::detect {
namespace {

// One lattice window: its lattice key, its centre (x, y) and the z of its bottom face, metres, levelled frame.
struct Window {
  int32_t kx = 0, ky = 0, kz = 0;
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double bottom_z = 0.0;
  int64_t num_points = 0;

  uint64_t Key() const {
    return (static_cast<uint64_t>(static_cast<uint32_t>(kx) & 0x1fffffu) << 42) |
           (static_cast<uint64_t>(static_cast<uint32_t>(ky) & 0x1fffffu) << 21) |
           (static_cast<uint64_t>(static_cast<uint32_t>(kz) & 0x1fffffu));
  }
};

// Prepared cells by key: what windows read.
using CellMap = std::map<CellKey, PreparedCell>;

Window MakeWindow(int32_t kx, int32_t ky, int32_t kz, double floor_z, const DetectorOptions& options) {
  const Eigen::Vector3d size = options.window_size, stride = options.window_stride;
  return {kx, ky, kz, Eigen::Vector2d(kx * stride.x() + 0.5 * size.x(), ky * stride.y() + 0.5 * size.y()),
          floor_z + kz * stride.z(), 0};
}

// The cells under window `w` (its extent taken half-open, so that a window on the cell grid reads no cell
// beyond its edge), in CellKey order.
std::vector<CellKey> WindowCells(const Window& w, const DetectorOptions& options) {
  const double cell = options.scan.cell_size;
  const Eigen::Vector2d half = 0.5 * options.window_size.head<2>();
  const auto first = [&](double v) { return static_cast<int32_t>(std::floor(v / cell)); };
  const auto last = [&](double v) { return static_cast<int32_t>(std::ceil(v / cell)) - 1; };
  std::vector<CellKey> keys;
  for (int32_t j = first(w.center.y() - half.y()); j <= last(w.center.y() + half.y()); ++j) {
    for (int32_t i = first(w.center.x() - half.x()); i <= last(w.center.x() + half.x()); ++i) keys.push_back({i, j});
  }
  return keys;
}

bool InWindow(const Eigen::Vector3f& p, const Window& w, const DetectorOptions& options) {
  return std::abs(p.x() - w.center.x()) <= 0.5 * options.window_size.x() &&
         std::abs(p.y() - w.center.y()) <= 0.5 * options.window_size.y() && p.z() >= w.bottom_z &&
         p.z() <= w.bottom_z + options.window_size.z();
}

// What window `w` reads: its cells' points in CellKey order (the crop keeps those inside the window).
PointCloud WindowCloud(const CellMap& cells, const Window& w, const DetectorOptions& options) {
  PointCloud cloud;
  for (const CellKey& key : WindowCells(w, options)) {
    if (const auto it = cells.find(key); it != cells.end()) cloud.Append(it->second.cloud);
  }
  return cloud;
}

int64_t CountWindowPoints(const CellMap& cells, const Window& w, const DetectorOptions& options) {
  int64_t count = 0;
  for (const CellKey& key : WindowCells(w, options)) {
    const auto it = cells.find(key);
    if (it == cells.end()) continue;
    for (const Eigen::Vector3f& p : it->second.cloud.positions) count += InWindow(p, w, options) ? 1 : 0;
  }
  return count;
}

// The lattice windows along one axis whose kept regions [k stride + margin, k stride + size - margin]
// cover [lo + margin, hi - margin], fewest first to last: from the last window starting at or before lo to
// the first ending at or past hi.
std::pair<int32_t, int32_t> LatticeRange(double lo, double hi, double size, double stride) {
  const int32_t first = static_cast<int32_t>(std::floor(lo / stride));
  const int32_t last = static_cast<int32_t>(std::ceil((hi - size) / stride));
  return {first, std::max(first, last)};
}

// The number of window rows from the floor up to `top` (levelled frame): the last row ends at or past it.
int32_t WindowRows(double floor_z, double top, const DetectorOptions& options) {
  const double height = std::max(top, floor_z) - floor_z;
  return std::max(1, static_cast<int>(std::ceil((height - options.window_size.z()) / options.window_stride.z() - 1e-9)) + 1);
}

// The lattice windows covering `cells` that hold at least min_window_points points, with their counts
// (row-major over z, y, x); `planned` gets the number of lattice windows before that cut.
std::vector<Window> PlanWindows(const CellMap& cells, double floor_z, const DetectorOptions& options, int* planned) {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f hi = -lo;
  for (const auto& [key, cell] : cells) {
    for (const Eigen::Vector3f& p : cell.cloud.positions) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  *planned = 0;
  if (!(lo.x() <= hi.x())) return {};
  const Eigen::Vector3d size = options.window_size, stride = options.window_stride;
  const auto [x0, x1] = LatticeRange(lo.x(), hi.x(), size.x(), stride.x());
  const auto [y0, y1] = LatticeRange(lo.y(), hi.y(), size.y(), stride.y());
  const int32_t rows = WindowRows(floor_z, hi.z(), options);
  std::vector<Window> windows;
  for (int32_t kz = 0; kz < rows; ++kz) {
    for (int32_t ky = y0; ky <= y1; ++ky) {
      for (int32_t kx = x0; kx <= x1; ++kx) windows.push_back(MakeWindow(kx, ky, kz, floor_z, options));
    }
  }
  *planned = static_cast<int>(windows.size());
  // A window holding too few points is not worth a forward pass.
  for (Window& w : windows) w.num_points = CountWindowPoints(cells, w, options);
  windows.erase(std::remove_if(windows.begin(), windows.end(),
                               [&](const Window& w) { return w.num_points < options.min_window_points; }),
                windows.end());
  return windows;
}

// Prepares cells `keys` of `scan_cells` into `cells`, in parallel.
void PrepareCells(const ScanCells& scan_cells, const std::vector<CellKey>& keys, const DetectorOptions& options,
                  CellMap* cells) {
  std::vector<PreparedCell> prepared(keys.size());
  tbb::parallel_for(size_t{0}, keys.size(), [&](size_t k) {
    prepared[k] = PrepareCell(scan_cells.Region(keys[k]), keys[k], scan_cells.frame(), options.scan);
  });
  for (PreparedCell& cell : prepared) {
    const CellKey key = cell.key;
    (*cells)[key] = std::move(cell);
  }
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

// The sampling seed of a lattice window: its own stream of the detector's seed.
uint64_t WindowSeed(uint64_t seed, const Window& w) { return Mix64(seed + kGoldenGamma * w.Key()); }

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

void StreamOptions::Check() const {
  CheckOptionRange("StreamOptions", "frame_points", frame_points, int64_t{1000}, int64_t{1} << 40);
  CheckOptionRange("StreamOptions", "floor_tolerance", floor_tolerance, 0.0, 1.0);
  CheckOptionRange("StreamOptions", "settle_points", settle_points, int64_t{0}, int64_t{1} << 40);
}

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
  CheckOptionRange("DetectorOptions", "fusion_min_score", fusion_min_score, 0.0, 1.0);
  CheckOptionRange("DetectorOptions", "candidate_min_score", candidate_min_score, 0.0, 1.0);
  if (candidate_min_score < std::min(score_threshold, fusion_min_score)) {
    throw OptionsError("DetectorOptions.candidate_min_score " + std::to_string(candidate_min_score) +
                       " is below both score_threshold and fusion_min_score: candidates come from the proposals "
                       "that the box fusion keeps");
  }
  scan.Check();
  stream.Check();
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
  node.Get("fusion_min_score", &options->fusion_min_score);
  node.Get("candidate_min_score", &options->candidate_min_score);
  if (node.Has("scan")) ReadOptions(node.Child("scan"), &options->scan);
  if (node.Has("stream")) {
    const OptionsNode stream = node.Child("stream");
    stream.Get("frame_points", &options->stream.frame_points);
    stream.Get("floor_tolerance", &options->stream.floor_tolerance);
    stream.Get("settle_points", &options->stream.settle_points);
    stream.CheckNoUnknownKeys();
  }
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
      << " windows run (" << windows_reused << " while the cloud arrived), " << proposals << " proposals, " << above_threshold << " above threshold, "
      << detections + candidates + dropped_floating << " after NMS, " << dropped_floating
      << " dropped as resting on nothing, " << candidates << " candidates, "
      << seconds << " s (" << prepare_seconds << " s preparing cells); " << scan.BriefReport();
  return out.str();
}

// What one window gave: its proposals above the threshold and inside its kept region (levelled frame),
// and how many it proposed.
struct WindowResult {
  std::vector<Detection> kept;
  int proposals = 0;
};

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

  // Window crops: each window's points (`cloud_of(i)` for windows[i]) in its frame (origin at its centre
  // and bottom), sampled with the window's own seed.
  std::vector<TrainingCrop> MakeCrops(const std::vector<Window>& windows,
                                      const std::function<PointCloud(size_t)>& cloud_of) const {
    CropOptions crop;
    crop.size = options.window_size;
    crop.num_points = options.window_points;
    crop.flip = false;
    crop.rotate = false;
    std::vector<TrainingCrop> crops(windows.size());
    tbb::parallel_for(size_t{0}, windows.size(), [&](size_t i) {
      const Window& w = windows[i];
      std::mt19937_64 rng(WindowSeed(options.seed, w));
      crops[i] = MakeWindowCrop(cloud_of(i), w.bottom_z, {}, w.center, crop, &rng);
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

  // Runs `fn(i, view, output, b)` for every window i and each of its `views` mirrored views (see
  // MirrorCrop), with the view's network output at batch row b; about batch_size views per pass.
  void RunWindows(const std::vector<Window>& windows, const std::function<PointCloud(size_t)>& cloud_of, int views,
                  const std::function<void(size_t, int, const VoteNetOutput&, int64_t)>& fn,
                  const std::function<void(double)>& progress) const {
    torch::NoGradGuard no_grad;
    const size_t batch = static_cast<size_t>(std::max(1, options.batch_size / views));
    for (size_t start = 0; start < windows.size(); start += batch) {
      const size_t end = std::min(start + batch, windows.size());
      const std::vector<Window> part(windows.begin() + static_cast<std::ptrdiff_t>(start),
                                     windows.begin() + static_cast<std::ptrdiff_t>(end));
      const std::vector<TrainingCrop> crops = MakeCrops(part, [&](size_t i) { return cloud_of(start + i); });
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
        for (int view = 0; view < views; ++view) fn(start + i, view, output, static_cast<int64_t>(i) * views + view);
      }
      if (progress) progress(static_cast<double>(end) / static_cast<double>(windows.size()));
    }
  }

  // The above-threshold proposals of each of `windows`, centred inside their window's kept region, in the
  // levelled frame, with the number of proposals before the threshold.
  std::vector<WindowResult> DetectWindows(const CellMap& cells, const std::vector<Window>& windows,
                                          const std::function<void(double)>& progress) const {
    std::vector<WindowResult> results(windows.size());
    const DescriptorSource source = ParseDescriptorSource(options.descriptor);
    const torch::Tensor mean_sizes = model.net->mean_sizes();
    RunWindows(
        windows, [&](size_t i) { return WindowCloud(cells, windows[i], options); }, options.mirror_views,
        [&](size_t i, int view, const VoteNetOutput& output, int64_t b) {
          const Window& w = windows[i];
          for (Detection& d : DecodeProposals(output, mean_sizes, b, source)) {
            ++results[i].proposals;
            if (d.score < std::min(options.score_threshold, options.fusion_min_score)) continue;
            UnmirrorBox(view, &d.box);
            if (std::abs(d.box.center.x()) > 0.5 * options.window_size.x() - options.proposal_margin ||
                std::abs(d.box.center.y()) > 0.5 * options.window_size.y() - options.proposal_margin) {
              continue;
            }
            d.box.center += Eigen::Vector3d(w.center.x(), w.center.y(), w.bottom_z);
            results[i].kept.push_back(std::move(d));
          }
        },
        progress);
    return results;
  }

  // The detections of a prepared scan from its windows' proposals (in window order): NMS, box fusion, the
  // rest check, and back to the scan's frame.
  std::vector<Detection> Merge(const PreparedScan& scan, const std::vector<const WindowResult*>& results,
                               DetectionSummary* stats) const {
    std::vector<Detection> kept;
    for (const WindowResult* r : results) {
      stats->proposals += r->proposals;
      kept.insert(kept.end(), r->kept.begin(), r->kept.end());
    }
    std::vector<Box3> boxes;
    std::vector<double> scores;
    std::vector<int> labels;
    for (const Detection& d : kept) {
      boxes.push_back(d.box);
      scores.push_back(d.score);
      labels.push_back(d.label);
      stats->above_threshold += d.score >= options.score_threshold ? 1 : 0;
    }
    // Greedy NMS takes the higher scores first, so a fusion-only proposal never suppresses a detection.
    std::vector<size_t> survivors;
    // Survivors between candidate_min_score and the threshold are candidates.
    const double lowest = std::min(options.score_threshold, options.candidate_min_score);
    for (const size_t i : NonMaxSuppression3D(boxes, scores, options.nms, &labels)) {
      if (scores[i] >= lowest) survivors.push_back(i);
    }
    std::vector<Detection> result;
    result.reserve(survivors.size());
    for (size_t i : survivors) {
      result.push_back(std::move(kept[i]));
      result.back().candidate = scores[i] < options.score_threshold;
    }
    if (options.fusion_iou > 0.0) {
      const std::vector<std::vector<size_t>> groups =
          FusionGroups(boxes, survivors, options.fusion_iou, options.nms.class_aware ? &labels : nullptr);
      for (size_t r = 0; r < result.size(); ++r) result[r].box = FuseBoxes(boxes, scores, groups[r]);
    }
    std::vector<Detection> resting;
    for (Detection& d : result) {
      if (!RestsOnSupport(scan.cloud, scan.frame.floor_z, d.box, OnFloor(d.label), options.max_rest_gap)) {
        ++stats->dropped_floating;
        continue;
      }
      d.box = ToScanFrame(scan.frame, d.box);
      resting.push_back(std::move(d));
    }
    return resting;
  }
};

Detector::Detector(const std::string& model_path, const DetectorOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  InstallCachingCpuAllocator();
  impl_->options = options;
  impl_->device = ParseDevice(options.device);
  torch_io::SetCpuThreads(options.threads);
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
  DetectionStream stream(*this);
  // The stream reads the caller's cloud in place: it ends before the call returns.
  stream.Add(0, std::shared_ptr<const PointCloud>(std::shared_ptr<const PointCloud>(), &cloud));
  return stream.Finish(summary, progress);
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
  const ScanFrame frame = EstimateScanFrame(cloud, options.scan, options.seed);
  ScanCells scan_cells(frame, options.scan);
  scan_cells.Add(0, cloud);
  CellMap cells;
  PrepareCells(scan_cells, scan_cells.Keys(), options, &cells);
  int planned = 0;
  const std::vector<Window> windows = PlanWindows(cells, frame.floor_z, options, &planned);
  if (windows.empty()) return descriptors;
  std::vector<Box3> levelled(boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) levelled[i] = ToLevelledFrame(frame, boxes[i]);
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
  std::vector<Window> run;
  for (size_t w : which) run.push_back(windows[w]);
  impl_->RunWindows(
      run, [&](size_t i) { return WindowCloud(cells, run[i], options); }, 1,
      [&](size_t i, int, const VoteNetOutput& output, int64_t b) {
        const Window& w = run[i];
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

// The stream's state. Cells carry a version that grows with every change of their region's points; a
// prepared cell and a window's result remember the versions they were made from, and are reused only
// while those still hold.
struct DetectionStream::Impl {
  const Detector::Impl& detector;
  const DetectorOptions& options;
  mutable std::mutex mutex;
  std::map<uint32_t, std::shared_ptr<const PointCloud>> parts;
  int64_t total_points = 0;
  // Points added so far, replaced parts included: the clock of settle_points.
  int64_t arrived = 0;
  // The frame the cells are binned in: the frame procedure's choice so far (FinalFrame), once frame_points
  // have arrived.
  std::optional<ScanFrame> frame;
  // The next prefix length the procedure checks, and whether a part inside a checked prefix was replaced
  // since (then Finish runs the procedure again from the start).
  int64_t next_check = 0;
  bool steps_stale = false;
  // HeadSpacing of the first `first` points, which every later step of the procedure measures again while
  // no part among them is replaced (ScanFrame::spacing).
  struct MeasuredSpacing {
    size_t first = 0;
    double spacing = 0.0;
  };
  mutable std::optional<MeasuredSpacing> head_spacing;
  // Grows with every Rebin, so that cells prepared in an older frame are not kept.
  uint64_t generation = 0;
  // The highest point added (scan frame), metres.
  double top_z = -std::numeric_limits<double>::infinity();
  std::unique_ptr<ScanCells> scan_cells;
  struct CellState {
    uint64_t version = 0;
    int64_t changed_at = 0;  // `arrived` at its last change
  };
  std::map<CellKey, CellState> cell_states;
  std::map<CellKey, std::pair<uint64_t, PreparedCell>> prepared;
  struct CachedWindow {
    std::vector<std::pair<CellKey, uint64_t>> versions;
    WindowResult result;
  };
  std::map<uint64_t, CachedWindow> windows;
  int windows_run_early = 0;

  explicit Impl(const Detector::Impl& d) : detector(d), options(d.options) {}

  void Touch(const std::vector<CellKey>& keys) {
    for (const CellKey& key : keys) {
      CellState& state = cell_states[key];
      ++state.version;
      state.changed_at = arrived;
    }
  }

  // Points in parts 0, 1, 2, ... up to the first missing index.
  int64_t Contiguous() const {
    int64_t count = 0;
    uint32_t expected = 0;
    for (const auto& [index, part] : parts) {
      if (index != expected++) break;
      count += static_cast<int64_t>(part->size());
    }
    return count;
  }

  // One step of the frame procedure: the frame of the first `count` points replaces `current` when there is
  // none or it moves the floor by more than floor_tolerance over those points.
  ScanFrame Step(const std::optional<ScanFrame>& current, int64_t count) const {
    std::vector<const PointCloud*> list;
    for (const auto& [index, part] : parts) list.push_back(part.get());
    const size_t first = std::min(static_cast<size_t>(count), kSpacingPoints);
    if (!head_spacing || head_spacing->first != first) head_spacing = MeasuredSpacing{first, HeadSpacing(list, first)};
    Eigen::Vector2d lo = Eigen::Vector2d::Zero(), hi = Eigen::Vector2d::Zero();
    const ScanFrame next = EstimateScanFrame(list, static_cast<size_t>(count), options.scan, options.seed, &lo, &hi,
                                             head_spacing->spacing);
    if (current && current->FloorGap(next, lo, hi) <= options.stream.floor_tolerance) return *current;
    return next;
  }

  // The frame procedure on the whole cloud (the frame Detect uses): the frame of the first frame_points
  // points, checked on the first 2, 4, ... times as many and at last on all of them, each check keeping
  // the frame unless the floor moved. A function of the cloud alone, so that a stream's windows and
  // Detect's are the same to the last bit, while the first points already fix the frame of most tours.
  ScanFrame FinalFrame() const {
    std::optional<ScanFrame> chosen;
    for (int64_t count = options.stream.frame_points; count < total_points; count *= 2) chosen = Step(chosen, count);
    return Step(chosen, total_points);
  }

  // Bins every part in `frame_value` anew: every cell and window result made before is dropped.
  void Rebin(const ScanFrame& frame_value) {
    frame = frame_value;
    ++generation;
    scan_cells = std::make_unique<ScanCells>(frame_value, options.scan);
    cell_states.clear();
    prepared.clear();
    windows.clear();
    for (const auto& [index, part] : parts) Touch(scan_cells->Add(index, *part));
  }

  uint64_t Version(const CellKey& key) const {
    const auto it = cell_states.find(key);
    return it == cell_states.end() ? 0 : it->second.version;
  }

  std::vector<std::pair<CellKey, uint64_t>> Versions(const Window& w) const {
    std::vector<std::pair<CellKey, uint64_t>> versions;
    for (const CellKey& key : WindowCells(w, options)) versions.emplace_back(key, Version(key));
    return versions;
  }

  bool Current(const CachedWindow& cached, const Window& w) const { return cached.versions == Versions(w); }

  // Whether no point has arrived in the cells of window `w` (or within their margins) for settle_points
  // points.
  bool Settled(const Window& w) const {
    for (const CellKey& key : WindowCells(w, options)) {
      const auto it = cell_states.find(key);
      if (it != cell_states.end() && arrived - it->second.changed_at < options.stream.settle_points) return false;
    }
    return true;
  }

  // The cells of `keys` not prepared at their current version, with that version.
  std::vector<std::pair<CellKey, uint64_t>> Stale(const std::vector<CellKey>& keys) const {
    std::vector<std::pair<CellKey, uint64_t>> stale;
    for (const CellKey& key : keys) {
      const uint64_t version = Version(key);
      if (version == 0) continue;  // no point near it
      const auto it = prepared.find(key);
      if (it == prepared.end() || it->second.first != version) stale.emplace_back(key, version);
    }
    return stale;
  }

  // Prepares `stale` cells (regions read under the lock, prepared without it) and keeps those still current.
  void Prepare(const std::vector<std::pair<CellKey, uint64_t>>& stale, std::unique_lock<std::mutex>& lock) {
    if (stale.empty()) return;
    std::vector<PointCloud> regions;
    for (const auto& [key, version] : stale) regions.push_back(scan_cells->Region(key));
    const ScanFrame frame_value = *frame;
    const uint64_t prepared_generation = generation;
    lock.unlock();
    std::vector<PreparedCell> cells(stale.size());
    tbb::parallel_for(size_t{0}, stale.size(), [&](size_t k) {
      cells[k] = PrepareCell(regions[k], stale[k].first, frame_value, options.scan);
    });
    lock.lock();
    if (generation != prepared_generation) return;
    for (size_t k = 0; k < stale.size(); ++k) {
      if (Version(stale[k].first) == stale[k].second) prepared[stale[k].first] = {stale[k].second, std::move(cells[k])};
    }
  }

  // The prepared cells of `keys` that are current: copies, or moved out when `take` (at Finish).
  CellMap Cells(const std::vector<CellKey>& keys, bool take = false) {
    CellMap cells;
    for (const CellKey& key : keys) {
      const auto it = prepared.find(key);
      if (it == prepared.end() || it->second.first != Version(key)) continue;
      cells.emplace(key, take ? std::move(it->second.second) : it->second.second);
      if (take) prepared.erase(it);
    }
    return cells;
  }
};

DetectionStream::DetectionStream(const Detector& detector) : impl_(std::make_unique<Impl>(*detector.impl_)) {}
DetectionStream::~DetectionStream() = default;

void DetectionStream::Add(uint32_t index, std::shared_ptr<const PointCloud> part) {
  SMNET_CHECK(part != nullptr);
  CheckCloud(*part);
  Impl& s = *impl_;
  std::lock_guard<std::mutex> guard(s.mutex);
  if (const auto it = s.parts.find(index); it != s.parts.end()) {
    s.total_points -= static_cast<int64_t>(it->second->size());
    s.steps_stale = true;
    s.head_spacing.reset();
  }
  s.total_points += static_cast<int64_t>(part->size());
  s.arrived += static_cast<int64_t>(part->size());
  s.parts[index] = part;
  if (!part->empty()) s.top_z = std::max(s.top_z, static_cast<double>(part->MaxBound().z()));
  // The steps of the frame procedure the points allow now, then one binning: the new part into the cells,
  // or every part anew when the frame changed (costing the windows run before).
  if (s.next_check == 0) s.next_check = s.options.stream.frame_points;
  std::optional<ScanFrame> chosen = s.frame;
  while (s.next_check < s.total_points && s.Contiguous() >= s.next_check) {
    chosen = s.Step(chosen, s.next_check);
    s.next_check *= 2;
  }
  if (chosen && (!s.frame || !(*chosen == *s.frame))) {
    if (!s.windows.empty()) {
      spdlog::info("detection stream: the floor moved at {} points; the windows run so far run again", s.total_points);
    }
    s.Rebin(*chosen);
  } else if (s.frame) {
    s.Touch(s.scan_cells->Add(index, *part));
  }
}

int DetectionStream::RunReady(int max_windows) {
  Impl& s = *impl_;
  std::unique_lock<std::mutex> lock(s.mutex);
  if (!s.frame || max_windows <= 0) return 0;
  // Work done while unlocked is kept only while the frame it was done in holds.
  const uint64_t generation = s.generation;
  // The lattice windows over the cells so far whose neighbourhood has settled and that have no current result.
  std::set<uint64_t> seen;
  std::vector<Window> ready;
  const Eigen::Vector3d size = s.options.window_size, stride = s.options.window_stride;
  const double cell = s.options.scan.cell_size;
  // Rows up to the ceiling cut or a little over the highest point so far, whichever is lower.
  const int32_t rows = WindowRows(
      s.frame->floor_z, std::min(s.frame->floor_z + s.options.scan.max_height, s.top_z + 0.5), s.options);
  for (const auto& [key, state] : s.cell_states) {
    const int32_t x0 = static_cast<int32_t>(std::floor((key.i * cell - size.x()) / stride.x())) + 1;
    const int32_t x1 = static_cast<int32_t>(std::floor((key.i + 1) * cell / stride.x()));
    const int32_t y0 = static_cast<int32_t>(std::floor((key.j * cell - size.y()) / stride.y())) + 1;
    const int32_t y1 = static_cast<int32_t>(std::floor((key.j + 1) * cell / stride.y()));
    for (int32_t kz = 0; kz < rows; ++kz) {
      for (int32_t ky = y0; ky <= y1; ++ky) {
        for (int32_t kx = x0; kx <= x1; ++kx) {
          const Window w = MakeWindow(kx, ky, kz, s.frame->floor_z, s.options);
          if (!seen.insert(w.Key()).second || !s.Settled(w)) continue;
          const auto cached = s.windows.find(w.Key());
          if (cached != s.windows.end() && s.Current(cached->second, w)) continue;
          ready.push_back(w);
        }
      }
    }
  }
  if (ready.empty()) return 0;
  // The windows that settled first go first (the walk left them longest ago), and only their cells are
  // prepared now.
  const auto last_change = [&](const Window& w) {
    int64_t latest = 0;
    for (const CellKey& key : WindowCells(w, s.options)) {
      const auto it = s.cell_states.find(key);
      if (it != s.cell_states.end()) latest = std::max(latest, it->second.changed_at);
    }
    return latest;
  };
  std::stable_sort(ready.begin(), ready.end(),
                   [&](const Window& a, const Window& b) { return last_change(a) < last_change(b); });
  if (static_cast<int>(ready.size()) > max_windows) ready.resize(static_cast<size_t>(max_windows));
  std::set<CellKey> needed;
  for (const Window& w : ready) {
    for (const CellKey& c : WindowCells(w, s.options)) needed.insert(c);
  }
  s.Prepare(s.Stale(std::vector<CellKey>(needed.begin(), needed.end())), lock);
  if (s.generation != generation) return 0;  // rebinned meanwhile: no cell has settled in the new frame
  // Of the ready windows whose cells are prepared, those holding too few points are recorded as empty.
  std::vector<Window> run;
  std::vector<std::vector<std::pair<CellKey, uint64_t>>> versions;
  CellMap cells;
  for (Window& w : ready) {
    const std::vector<CellKey> keys = WindowCells(w, s.options);
    if (!s.Stale(keys).empty()) continue;
    CellMap window_cells = s.Cells(keys);
    w.num_points = CountWindowPoints(window_cells, w, s.options);
    if (w.num_points < s.options.min_window_points) {
      s.windows[w.Key()] = {s.Versions(w), WindowResult()};
      continue;
    }
    run.push_back(w);
    versions.push_back(s.Versions(w));
    cells.insert(window_cells.begin(), window_cells.end());
  }
  const int settled = static_cast<int>(ready.size());
  if (run.empty()) return settled;
  lock.unlock();
  std::vector<WindowResult> results = s.detector.DetectWindows(cells, run, nullptr);
  lock.lock();
  for (size_t k = 0; k < run.size() && s.generation == generation; ++k) {
    if (s.Versions(run[k]) == versions[k]) s.windows[run[k].Key()] = {versions[k], std::move(results[k])};
  }
  s.windows_run_early += static_cast<int>(run.size());
  return settled;
}

std::vector<Detection> DetectionStream::Finish(DetectionSummary* summary, const std::function<void(double)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  Impl& s = *impl_;
  std::unique_lock<std::mutex> lock(s.mutex);
  DetectionSummary stats;
  stats.input_points = s.total_points;
  std::vector<Detection> detections;
  if (s.total_points > 0) {
    // The frame procedure's last steps (all of it again when a checked part was replaced).
    ScanFrame final_frame;
    if (s.steps_stale) {
      final_frame = s.FinalFrame();
    } else {
      std::optional<ScanFrame> chosen = s.frame;
      for (; s.next_check < s.total_points; s.next_check *= 2) chosen = s.Step(chosen, s.next_check);
      final_frame = s.Step(chosen, s.total_points);
    }
    if (!s.frame || !(final_frame == *s.frame)) {
      if (!s.windows.empty()) spdlog::info("detection stream: the whole cloud moved the floor; every window runs again");
      s.Rebin(final_frame);
    }
    const std::vector<CellKey> keys = s.scan_cells->Keys();
    const ScanFrame frame = *s.frame;
    s.Prepare(s.Stale(keys), lock);
    const CellMap cells = s.Cells(keys, true);
    s.scan_cells.reset();  // the stream is done: its raw regions go
    s.frame.reset();
    std::vector<const PreparedCell*> order;
    for (const auto& [key, cell] : cells) order.push_back(&cell);
    stats.scan = MergeCells(order, frame, s.total_points);
    stats.prepare_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::vector<Window> windows = PlanWindows(cells, frame.floor_z, s.options, &stats.windows_planned);
    stats.windows_run = static_cast<int>(windows.size());
    std::vector<Window> run;
    for (const Window& w : windows) {
      const auto cached = s.windows.find(w.Key());
      if (cached != s.windows.end() && s.Current(cached->second, w)) {
        ++stats.windows_reused;
      } else {
        run.push_back(w);
      }
    }
    lock.unlock();
    std::vector<WindowResult> results = s.detector.DetectWindows(cells, run, progress);
    lock.lock();
    std::vector<const WindowResult*> in_order;
    size_t next = 0;
    for (const Window& w : windows) {
      const auto cached = s.windows.find(w.Key());
      const bool reused = next == run.size() || run[next].Key() != w.Key();
      in_order.push_back(reused ? &cached->second.result : &results[next++]);
    }
    detections = s.detector.Merge(stats.scan, in_order, &stats);
    stats.scan.cloud = PointCloud();
  }
  stats.candidates = static_cast<int>(
      std::count_if(detections.begin(), detections.end(), [](const Detection& d) { return d.candidate; }));
  stats.detections = static_cast<int>(detections.size()) - stats.candidates;
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (summary != nullptr) *summary = stats;
  return detections;
}

int64_t DetectionStream::points() const {
  std::lock_guard<std::mutex> guard(impl_->mutex);
  return impl_->total_points;
}

int DetectionStream::windows_run_early() const {
  std::lock_guard<std::mutex> guard(impl_->mutex);
  return impl_->windows_run_early;
}

}  // namespace smnet::detect
