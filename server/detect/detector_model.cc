#include "server/detect/detector_model.h"

#include <iomanip>
#include <sstream>

#include "common/error.h"
#include "common/file_io.h"
#include "common/options.h"

namespace smnet::detect {
namespace {

constexpr const char* kKind = "smnet.detector";
constexpr int64_t kVersion = 1;

std::string IntList(const std::vector<int>& values) {
  std::ostringstream out;
  out << "[";
  for (size_t i = 0; i < values.size(); ++i) out << (i ? ", " : "") << values[i];
  out << "]";
  return out.str();
}

template <typename T>
T ReadValue(torch::serialize::InputArchive* archive, const char* key, const std::string& source) {
  c10::IValue value;
  if (!archive->try_read(key, value)) throw InputError(source + ": not a detector model (no '" + key + "' entry)");
  if constexpr (std::is_same_v<T, std::string>) {
    if (!value.isString()) throw InputError(source + ": entry '" + key + "' is not a string");
    return value.toStringRef();
  } else {
    if (!value.isInt()) throw InputError(source + ": entry '" + key + "' is not an integer");
    return value.toInt();
  }
}

}  // namespace

std::string VoteNetOptionsToYaml(const VoteNetOptions& options) {
  std::ostringstream out;
  out << std::setprecision(17);
  out << "use_color: " << (options.use_color ? "true" : "false") << "\n";
  for (size_t i = 0; i < options.sa.size(); ++i) {
    const SetAbstractionOptions& sa = options.sa[i];
    out << "sa" << i + 1 << ": {num_centroids: " << sa.num_centroids << ", radius: " << sa.radius
        << ", num_samples: " << sa.num_samples << ", mlp: " << IntList(sa.mlp)
        << ", normalize_xyz: " << (sa.normalize_xyz ? "true" : "false") << "}\n";
  }
  out << "fp1_mlp: " << IntList(options.fp1_mlp) << "\n";
  out << "fp2_mlp: " << IntList(options.fp2_mlp) << "\n";
  out << "num_proposals: " << options.num_proposals << "\n";
  out << "proposal_radius: " << options.proposal_radius << "\n";
  out << "proposal_num_samples: " << options.proposal_num_samples << "\n";
  out << "proposal_mlp: " << IntList(options.proposal_mlp) << "\n";
  out << "num_heading_bins: " << options.num_heading_bins << "\n";
  out << "mean_sizes: [";
  for (size_t i = 0; i < options.mean_sizes.size(); ++i) {
    for (int c = 0; c < 3; ++c) out << (i || c ? ", " : "") << options.mean_sizes[i][c];
  }
  out << "]\n";
  return out.str();
}

void WriteDetectorModel(const DetectorModel& model, torch::serialize::OutputArchive* archive) {
  SMNET_CHECK(model.net);
  archive->write("kind", c10::IValue(std::string(kKind)));
  archive->write("version", c10::IValue(kVersion));
  archive->write("options", c10::IValue(VoteNetOptionsToYaml(model.net->options())));
  std::ostringstream names;
  for (const std::string& name : model.class_names) names << name << "\n";
  archive->write("class_names", c10::IValue(names.str()));
  torch::serialize::OutputArchive weights;
  model.net->save(weights);
  archive->write("weights", weights);
}

DetectorModel ReadDetectorModel(torch::serialize::InputArchive* archive, const torch::Device& device,
                                const std::string& source) {
  if (ReadValue<std::string>(archive, "kind", source) != kKind) throw InputError(source + ": not a detector model");
  const int64_t version = ReadValue<int64_t>(archive, "version", source);
  if (version != kVersion) {
    throw InputError(source + ": detector model version " + std::to_string(version) + ", this build reads " +
                     std::to_string(kVersion));
  }
  VoteNetOptions options;
  try {
    ReadOptions(OptionsNode::Parse(ReadValue<std::string>(archive, "options", source), source + " options"), &options);
    options.Check();
  } catch (const OptionsError& e) {
    throw InputError(source + ": bad model options: " + e.what());
  }
  DetectorModel model;
  std::istringstream names(ReadValue<std::string>(archive, "class_names", source));
  for (std::string name; std::getline(names, name);) model.class_names.push_back(name);
  if (static_cast<int>(model.class_names.size()) != options.NumClasses()) {
    throw InputError(source + ": " + std::to_string(model.class_names.size()) + " class names for " +
                     std::to_string(options.NumClasses()) + " classes");
  }
  model.net = VoteNet(options);
  try {
    torch::serialize::InputArchive weights;
    if (!archive->try_read("weights", weights)) throw InputError(source + ": no weights");
    model.net->load(weights);
  } catch (const c10::Error& e) {
    throw InputError(source + ": weights do not fit the model options: " + e.what_without_backtrace());
  }
  model.net->to(device);
  model.net->eval();
  return model;
}

void SaveDetectorModel(const DetectorModel& model, const std::string& path) {
  torch::serialize::OutputArchive archive;
  WriteDetectorModel(model, &archive);
  std::ostringstream bytes;
  archive.save_to(bytes);
  WriteFileAtomically(path, bytes.str());
}

DetectorModel LoadDetectorModel(const std::string& path, const torch::Device& device) {
  const std::string bytes = ReadFileToString(path);
  torch::serialize::InputArchive archive;
  try {
    std::istringstream stream(bytes);
    archive.load_from(stream);
  } catch (const c10::Error& e) {
    throw InputError(path + ": not a LibTorch archive: " + e.what_without_backtrace());
  }
  return ReadDetectorModel(&archive, device, path);
}

torch::Device ParseDevice(const std::string& name) {
  try {
    const torch::Device device(name);
    if (device.is_cuda() && !torch::cuda::is_available()) {
      throw InputError("device '" + name + "': this LibTorch build or machine has no CUDA device");
    }
    return device;
  } catch (const c10::Error& e) {
    throw InputError("device '" + name + "': " + e.what_without_backtrace());
  }
}

}  // namespace smnet::detect
