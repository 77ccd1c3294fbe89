// The detector's model file: VoteNet's weights, the options that built it and the class names, in one
// LibTorch archive. Torch-including; the server sees only server/detect/detector.h.
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "server/detect/votenet_model.h"

namespace smnet::detect {

struct DetectorModel {
  VoteNet net{nullptr};
  // One name per semantic class, in class-index order (configs/categories.yaml category_names).
  std::vector<std::string> class_names;
};

// The `model` options section that rebuilds `options` exactly (VoteNet ReadOptions syntax).
std::string VoteNetOptionsToYaml(const VoteNetOptions& options);

// Writes weights, options and class names (temporary file, fsync, rename). Throws Error on IO failure.
void SaveDetectorModel(const DetectorModel& model, const std::string& path);
// Reads a model file onto `device`, in eval mode. Throws InputError naming the file when it is missing,
// not a detector model, of another version, or its weights do not fit its options.
DetectorModel LoadDetectorModel(const std::string& path, const torch::Device& device);

// The archive form, for checkpoints that embed a model next to optimiser state.
void WriteDetectorModel(const DetectorModel& model, torch::serialize::OutputArchive* archive);
DetectorModel ReadDetectorModel(torch::serialize::InputArchive* archive, const torch::Device& device,
                                const std::string& source);

// A copy of `model` that picks `num_proposals` vote clusters per input (VoteNetOptions.num_proposals)
// with the same weights: the proposal count is a sampling size, not a learned shape.
DetectorModel WithNumProposals(const DetectorModel& model, int num_proposals);

// Parses a device string ("cpu", "cuda", "cuda:1"), InputError naming it when LibTorch rejects it or
// has no such device.
torch::Device ParseDevice(const std::string& name);

}  // namespace smnet::detect
