#include "server/detect/detector_model.h"

#include <iomanip>
#include <sstream>

#include "common/error.h"
#include "common/options.h"
#include "server/torch_io/model_archive.h"

namespace smnet::detect {
namespace {

constexpr const char* kKind = "smnet.detector";
constexpr int64_t kVersion = 1;
constexpr const char* kWhat = "detector model";

std::string IntList(const std::vector<int>& values) {
  std::ostringstream out;
  out << "[";
  for (size_t i = 0; i < values.size(); ++i) out << (i ? ", " : "") << values[i];
  out << "]";
  return out.str();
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
  torch_io::WriteHeader(kKind, kVersion, archive);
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
  torch_io::CheckHeader(archive, kKind, kVersion, kWhat, source);
  VoteNetOptions options;
  try {
    ReadOptions(OptionsNode::Parse(torch_io::ReadString(archive, "options", kWhat, source), source + " options"), &options);
    options.Check();
  } catch (const OptionsError& e) {
    throw InputError(source + ": bad model options: " + e.what());
  }
  DetectorModel model;
  std::istringstream names(torch_io::ReadString(archive, "class_names", kWhat, source));
  for (std::string name; std::getline(names, name);) model.class_names.push_back(name);
  if (static_cast<int>(model.class_names.size()) != options.NumClasses()) {
    throw InputError(source + ": " + std::to_string(model.class_names.size()) + " class names for " +
                     std::to_string(options.NumClasses()) + " classes");
  }
  model.net = VoteNet(options);
  try {
    torch::serialize::InputArchive weights;
    torch_io::ReadArchive(archive, "weights", kWhat, source, &weights);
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
  torch_io::SaveArchive(archive, path);
}

DetectorModel LoadDetectorModel(const std::string& path, const torch::Device& device) {
  torch::serialize::InputArchive archive;
  torch_io::LoadArchive(path, &archive);
  return ReadDetectorModel(&archive, device, path);
}

DetectorModel WithNumProposals(const DetectorModel& model, int num_proposals) {
  VoteNetOptions options = model.net->options();
  options.num_proposals = num_proposals;
  DetectorModel copy;
  copy.class_names = model.class_names;
  copy.net = VoteNet(options);
  copy.net->to(model.net->parameters().front().device());
  torch::NoGradGuard no_grad;
  const auto parameters = model.net->named_parameters();
  for (auto& p : copy.net->named_parameters()) p.value().copy_(parameters[p.key()]);
  const auto buffers = model.net->named_buffers();
  for (auto& b : copy.net->named_buffers()) b.value().copy_(buffers[b.key()]);
  copy.net->eval();
  return copy;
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
