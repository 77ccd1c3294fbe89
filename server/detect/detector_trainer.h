// Training of the detector (paper appendix): VoteNet on augmented 4 x 4 x 3 m crops of labelled tour
// clouds, Adam with warm-up and cosine decay, checkpoints every few minutes that a stopped run resumes
// from exactly, a CSV of the losses and of the per-epoch validation mAP. Torch-free header.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/point_cloud.h"
#include "server/detect/detector.h"
#include "server/detect/training_crops.h"
#include "server/detect/votenet_loss_options.h"
#include "server/detect/votenet_options.h"

namespace smnet {
class OptionsNode;
}  // namespace smnet

namespace smnet::detect {

// One tour cloud and its ground truth, as the trainer and the evaluation take them (tour frame, metres).
struct LabeledScene {
  std::string id;
  PointCloud cloud;
  double floor_z = 0.0;
  std::vector<LabeledBox> boxes;
};

struct DetectorTrainerOptions {
  VoteNetOptions model;
  VoteNetLossOptions loss;
  CropOptions crop;
  // "object_centred" (one crop per ground-truth box per epoch, the paper's choice) or "sliding" (one crop
  // per non-empty window of a stride-size/2 grid per epoch).
  std::string crops = "object_centred";
  // Replace model.mean_sizes by the mean box size of each class over the train scenes.
  bool mean_sizes_from_data = true;
  int epochs = 4;
  // When > 0, the schedule is exactly this many steps whatever `epochs` says (equal budgets for crops of
  // different counts, as in the appendix's ablations); validation also runs at its last step.
  int64_t max_steps = 0;
  int batch_size = 4;
  // Adam; the learning rate warms up linearly over warmup_steps, then decays along a cosine to
  // learning_rate * final_lr_fraction at the last step.
  double learning_rate = 2e-3;
  double weight_decay = 0.0;
  int warmup_steps = 100;
  double final_lr_fraction = 0.05;
  // Write the checkpoint after this many seconds of training since the last one, and at every epoch's end.
  double checkpoint_seconds = 300.0;
  // Average the losses over this many steps per CSV row.
  int log_every_steps = 20;
  // Validation after every epoch: sliding-window detection on at most this many val scenes (0: none),
  // with these options (a low threshold, so that the ranking behind AP sees every proposal).
  int val_scenes = 8;
  DetectorOptions val_detector;
  // Start from this detector model file's weights and mean sizes instead of random ones ("": from scratch),
  // with a fresh optimiser and schedule. Its classes must be the data's and its options `model`'s, mean
  // sizes aside (it keeps its own, which its size head was trained against).
  std::string init_model;
  // Train only the voting and proposal modules (VoteNetImpl::FreezeBackbone): the seed features, which are
  // the descriptors, stay init_model's, so matchers trained on its object maps stay valid. Needs init_model.
  bool freeze_backbone = false;
  std::string device = "cpu";
  int threads = 0;
  uint64_t seed = 2024;
  // Stop this run after this many steps (0: run to the end), checkpointing first; a later run resumes.
  // For time-boxed sessions and for tests of resumption.
  int64_t stop_after_steps = 0;

  DetectorTrainerOptions();
  void Check() const;
};

// Reads the sections model, loss, crop, training and val_detector of configs/detector.yaml over `options`
// (keys the file lacks keep their values). It does not Check() the whole, so that several files and
// command-line overrides can be layered first; TrainDetector checks on entry.
void ReadOptions(const OptionsNode& root, DetectorTrainerOptions* options);

struct DetectorTrainingSummary {
  int64_t steps = 0;             // steps done, over all runs
  int64_t total_steps = 0;       // steps of the whole schedule
  int64_t resumed_at_step = -1;  // -1 for a fresh run
  bool finished = false;         // the schedule is complete and model.pt written
  int epochs_done = 0;
  double train_seconds = 0.0;  // over all runs, excluding validation
  double val_map25 = 0.0;      // of the last validation (NaN when none ran)
  double val_map50 = 0.0;
  std::string model_path;

  std::string BriefReport() const;
};

// Trains on `train` (validating on `val`) into `out_dir`: checkpoint.pt (resumed from when present, with
// the same options; the resumed run gives the same weights as an uninterrupted one), log.csv, and at the
// end model.pt. `num_classes` and `class_names` name the labels of
// the boxes. Throws InputError when a scene's labels are out of range or no crop can be made, Error when the
// loss stops being finite.
DetectorTrainingSummary TrainDetector(const std::vector<LabeledScene>& train, const std::vector<LabeledScene>& val,
                                      const std::vector<std::string>& class_names,
                                      const DetectorTrainerOptions& options, const std::string& out_dir);

}  // namespace smnet::detect
