// The file layer of smnet's LibTorch files (detector models, training checkpoints, matcher models): whole
// archives written crash-safe and read with an InputError naming the file, and the kind and version
// header every model file starts with. Torch-including; only the LibTorch libraries include it.
#pragma once

#include <cstdint>
#include <string>

#include <torch/nn/module.h>
#include <torch/serialize/archive.h>

#include "server/detect/dense_kernels.h"

namespace smnet::torch_io {

// Writes `archive` to `path` with WriteFileAtomically, so that a kill never leaves half a file.
void SaveArchive(torch::serialize::OutputArchive& archive, const std::string& path);
// Reads the archive at `path` into `archive`; InputError "PATH: not a LibTorch archive" when it is not one.
void LoadArchive(const std::string& path, torch::serialize::InputArchive* archive);

// The header: a string entry `kind` (say "smnet.detector") and an integer entry `version`.
void WriteHeader(const std::string& kind, int64_t version, torch::serialize::OutputArchive* archive);
// Checks the header against `kind` and `version`. `what` names the file's kind in errors ("detector model"):
// InputError "SOURCE: not a WHAT" or "SOURCE: WHAT version V, this build reads K".
void CheckHeader(torch::serialize::InputArchive* archive, const std::string& kind, int64_t version,
                 const std::string& what, const std::string& source);

// Entry `key` of the archive, InputError "SOURCE: not a WHAT (no string entry 'KEY')" when it is missing
// or of another type.
std::string ReadString(torch::serialize::InputArchive* archive, const std::string& key, const std::string& what,
                       const std::string& source);
int64_t ReadInt(torch::serialize::InputArchive* archive, const std::string& key, const std::string& what,
                const std::string& source);
double ReadDouble(torch::serialize::InputArchive* archive, const std::string& key, const std::string& what,
                  const std::string& source);
// The nested archive at `key`, with the same error as above when it is missing.
void ReadArchive(torch::serialize::InputArchive* archive, const std::string& key, const std::string& what,
                 const std::string& source, torch::serialize::InputArchive* nested);

// A module's parameters and floating-point buffers by name, as float on the CPU: what the lean inference
// engines (detector and matchers) build their layers from.
detect::NamedTensors ModuleTensors(const torch::nn::Module& module);

}  // namespace smnet::torch_io
