// The 3D object detector of the server (paper 4.1): VoteNet run over a whole tour cloud in sliding
// 4 x 4 x 3 m windows, proposals thresholded and merged by 3D NMS, each detection with its descriptor.
// LibTorch stays behind a pimpl so that the server includes this header without it.
//
// Frames and units: the cloud and the detections are in the tour's frame, metres, z up (gravity).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/box3.h"
#include "common/nms.h"
#include "common/point_cloud.h"
#include "server/detect/detection.h"
#include "server/detect/scan_preparation.h"

namespace smnet {
class OptionsNode;
}  // namespace smnet

namespace smnet::detect {

struct DetectorModel;

// How a cloud that arrives in parts is detected while it arrives (DetectionStream).
struct StreamOptions {
  // The floor is estimated once this many points have arrived and kept for the windows run early, unless
  // the whole cloud's floor lies more than floor_tolerance (metres) from it somewhere over the cloud's
  // extent: then Finish runs every window again in the whole cloud's frame.
  int64_t frame_points = 300000;
  double floor_tolerance = 0.02;
  // A window runs early once no point has arrived in its preparation cells (or within their margins) for
  // this many points: a walked tour has moved on. Lower runs windows sooner and more of them again.
  int64_t settle_points = 300000;

  void Check() const;
};

struct DetectorOptions {
  // Window extent along x, y and z (up), metres (paper: 4 x 3 x 4 with y up), and the stride between
  // window origins, metres (paper: 2 / 1.5 / 2 with y up). Windows lie on a lattice anchored at the
  // levelled frame's origin in x and y (x = k stride.x) and at the floor in z, so that a window's place
  // does not depend on the rest of the cloud; the fewest lattice windows whose kept regions (see
  // proposal_margin) cover the cloud run.
  Eigen::Vector3d window_size{4.0, 4.0, 3.0};
  Eigen::Vector3d window_stride{2.0, 2.0, 1.5};
  // Points fed to the network per window (resampled with replacement when a window holds fewer), and the
  // fewest points that make a window worth running; emptier windows are skipped.
  int window_points = 20000;
  int min_window_points = 500;
  // A window keeps the proposals centred at least this far inside its x and y edges, metres; the others
  // see only part of their object and a neighbouring window covers them. At most half of size - stride,
  // so that the kept regions still cover the plane.
  double proposal_margin = 0.0;
  // Vote clusters (proposals) per window, 0 for the model's own count (VoteNetOptions.num_proposals).
  int num_proposals = 0;
  // Views of each window run and merged before NMS: 1 (as is), 2 (also mirrored in x) or 4 (also
  // mirrored in y and in both); test-time augmentation at the cost of that many forward passes.
  int mirror_views = 1;
  // Window views per forward pass.
  int batch_size = 4;
  // Keep proposals with objectness probability at least this (paper: 0.99), then greedy 3D NMS of the
  // rest (paper: rotated-box IoU 0.05, across classes).
  double score_threshold = 0.99;
  NmsOptions nms{0.05, false};
  // Weighted box fusion after NMS: each detection's box becomes the score-weighted mean of the
  // above-threshold proposals (and those of fusion_min_score) whose 3D IoU with it is at least this (of its
  // label when nms.class_aware), averaging out the noise of single proposals; its score, label and
  // descriptor stay. 0 keeps NMS's boxes.
  double fusion_iou = 0.0;
  // Proposals scoring at least this, when it is below score_threshold, join the fusion too (never NMS or
  // the detections themselves): more of the votes for an object average its box. 1 keeps only the
  // above-threshold ones. At 0.5 the change step gets 1.6-1.7 points more objects right with fewer
  // phantoms on two fresh homes val splits (models/matchers.md); it costs the NMS of the extra proposals.
  double fusion_min_score = 1.0;
  // Detections scoring at least this but below score_threshold come back too, marked as candidates
  // (Detection::candidate): never objects, only what may complete a moved object's pair in the change step
  // (match::ChangeOptions::pair_candidates). At least min(score_threshold, fusion_min_score), since they
  // come from the proposals the fusion keeps; 1 gives none. At 0.5 the change step gets 0.2-0.6 points
  // more objects right offline on two fresh homes val splits, and 0-2 more of about 300 objects per split
  // through the server (models/matchers.md); it runs no more windows, only the NMS of those proposals.
  double candidate_min_score = 1.0;
  // How a cloud from any tool is brought to the training data's form first: floor plane, levelling,
  // isolated points, height limits and voxels (scan_preparation.h).
  ScanPreparationOptions scan;
  // Boxes rest where objects rest. A box of a class in `floor_classes` (names of the model's classes)
  // whose bottom is more than max_rest_gap above or below the floor is dropped; any other box is dropped
  // when no point of the cloud lies under its footprint from max_rest_gap below its bottom to half of
  // that above it (metres; RestsOnSupport in scan_preparation.h).
  std::vector<std::string> floor_classes;
  double max_rest_gap = 0.3;
  // "seeds" (paper 4.1), "proposal" (paper appendix) or "none".
  std::string descriptor = "seeds";
  // The forward pass: "torch" (LibTorch's operators, any device, the training and reference path) or "lean"
  // (lean_votenet.h: batch norm folded, fused AVX2 kernels, CPU only; same outputs within float rounding,
  // about 3x the windows per second on 2 cores, measured by detector_bench).
  std::string engine = "torch";
  // LibTorch device ("cpu", "cuda", "cuda:0") and the threads on CPU: LibTorch's intra-op threads, OpenBLAS's
  // (torch_io::SetCpuThreads, process-wide) and the lean engine's (a TBB arena of that many), so that they
  // share the cores by configuration; 0: every core.
  std::string device = "cpu";
  int threads = 0;
  // Seed of the per-window point sampling (each lattice window its own stream), so that a cloud's
  // detections are repeatable.
  uint64_t seed = 2024;
  StreamOptions stream;

  void Check() const;
};

// Reads the `detector` section of configs/detector.yaml: the fields above, window_size and window_stride
// as lists of three numbers, nms as a mapping of iou_threshold and class_aware, scan as a mapping.
void ReadOptions(const OptionsNode& node, DetectorOptions* options);

// What one Detect call did, for logs and benchmarks.
struct DetectionSummary {
  int64_t input_points = 0;
  int windows_planned = 0;
  int windows_run = 0;      // non-empty windows
  int windows_reused = 0;   // of those, run early by a DetectionStream on the points they hold now
  int proposals = 0;        // over all windows, before the threshold
  int above_threshold = 0;  // after the threshold, before NMS (fusion's weaker proposals not counted)
  int detections = 0;
  int candidates = 0;       // below the threshold, kept as candidates (candidate_min_score)
  int dropped_floating = 0;  // kept by NMS, then dropped as resting on nothing
  PreparedScan scan;        // what the preparation did (its cloud released)
  double seconds = 0.0;     // wall time of the call
  // Of seconds, the floor's last checks and the preparation of the cells not prepared yet, before any window.
  double prepare_seconds = 0.0;

  std::string BriefReport() const;
};

class Detector {
 public:
  // Loads a model file (see detector_model.h). Throws InputError for a bad model file, OptionsError for
  // bad options.
  Detector(const std::string& model_path, const DetectorOptions& options);
  // Wraps a model already in memory (the trainer's validation), sharing its weights (a copy of them when
  // options.num_proposals is set).
  Detector(const DetectorModel& model, const DetectorOptions& options);
  ~Detector();
  Detector(Detector&&) noexcept;
  Detector& operator=(Detector&&) noexcept;

  const std::vector<std::string>& class_names() const;
  const DetectorOptions& options() const;
  // Length of each detection's descriptor (0 when options.descriptor is "none").
  int descriptor_dim() const;

  // Detections of a whole cloud, sorted by decreasing score. `progress`, when set, gets the fraction of
  // windows done. Throws InputError for an inconsistent cloud or a non-finite point. Calls (and
  // DetectionStreams) may run at once on one Detector: they only read it.
  std::vector<Detection> Detect(const PointCloud& cloud, DetectionSummary* summary = nullptr,
                                const std::function<void(double)>& progress = nullptr) const;

  // A descriptor for each of `boxes` (tour frame): the mean seed feature of the seeds inside the box, from
  // the window whose centre is nearest the box's (GTbox oracle). A box with no seed inside gets the mean
  // of the 8 seeds nearest its centre. Always seed features, whatever options.descriptor says.
  std::vector<std::vector<float>> DescribeBoxes(const PointCloud& cloud, const std::vector<Box3>& boxes) const;

 private:
  friend class DetectionStream;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Detection of a cloud that arrives in parts, such as a tour while it is uploaded. The parts' points are
// binned into preparation cells as they come; a window whose cells have had no new point for
// options.stream.settle_points points runs early, and Finish runs only the windows still open or whose
// points changed since. Finish's detections are Detect's on the parts in index order when the floor
// estimated from the first options.stream.frame_points points holds (within floor_tolerance: then its
// frame is kept), and Detect's exactly otherwise.
//
// Thread-safe: Add may be called while RunReady runs on another thread; one RunReady or Finish at a time.
// The Detector must outlive the stream.
class DetectionStream {
 public:
  explicit DetectionStream(const Detector& detector);
  ~DetectionStream();
  DetectionStream(const DetectionStream&) = delete;
  DetectionStream& operator=(const DetectionStream&) = delete;

  // Adds part `index` of the cloud (its points come after those of lower indices), replacing a part of
  // that index. Throws InputError for an inconsistent part or a non-finite point.
  void Add(uint32_t index, std::shared_ptr<const PointCloud> part);
  // Runs up to `max_windows` windows that are ready and have not run on the points they hold (a window
  // holding fewer than min_window_points is only noted); returns how many it ran or noted, 0 when none is
  // ready until the next Add.
  int RunReady(int max_windows);
  // The detections of the whole cloud (as Detector::Detect), reusing the windows run early whose points
  // have not changed. `progress` gets the fraction of the remaining windows done. Call it once: the
  // stream is spent after it.
  std::vector<Detection> Finish(DetectionSummary* summary = nullptr,
                                const std::function<void(double)>& progress = nullptr);
  // Points added so far, and windows RunReady has run.
  int64_t points() const;
  int windows_run_early() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace smnet::detect
