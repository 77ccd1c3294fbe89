#include "server/detect/votenet_options.h"

#include <cmath>
#include <string>

#include "common/error.h"
#include "common/options.h"

namespace smnet::detect {
namespace {

constexpr double kPi = 3.14159265358979323846;

void CheckWidths(const char* owner, const char* field, const std::vector<int>& widths) {
  CheckOptionRange(owner, (std::string(field) + ".size()").c_str(), widths.size(), size_t{1}, size_t{16});
  for (int w : widths) CheckOptionRange(owner, field, w, 1, 4096);
}

// Reads a list of integers, rejecting a value that is not a whole number.
void GetInts(const OptionsNode& node, const std::string& key, std::vector<int>* value) {
  if (!node.Has(key)) return;
  std::vector<double> numbers;
  node.Get(key, &numbers);
  std::vector<int> ints;
  for (double x : numbers) {
    if (x != std::floor(x) || std::abs(x) > 1e9) throw OptionsError(node.Where(key) + "expected whole numbers");
    ints.push_back(static_cast<int>(x));
  }
  *value = ints;
}

void ReadSetAbstraction(const OptionsNode& node, SetAbstractionOptions* options) {
  node.Get("num_centroids", &options->num_centroids);
  node.Get("radius", &options->radius);
  node.Get("num_samples", &options->num_samples);
  GetInts(node, "mlp", &options->mlp);
  node.Get("normalize_xyz", &options->normalize_xyz);
  node.CheckNoUnknownKeys();
}

}  // namespace

void SetAbstractionOptions::Check() const {
  CheckOptionPositive("SetAbstractionOptions", "num_centroids", num_centroids);
  CheckOptionPositive("SetAbstractionOptions", "radius", radius);
  CheckOptionRange("SetAbstractionOptions", "num_samples", num_samples, 1, 1024);
  CheckWidths("SetAbstractionOptions", "mlp", mlp);
}

VoteNetOptions VoteNetOptions::Cpu() { return VoteNetOptions(); }

VoteNetOptions VoteNetOptions::Reference() {
  VoteNetOptions options;
  options.sa = {{
      {2048, 0.2, 64, {64, 64, 128}, true},
      {1024, 0.4, 32, {128, 128, 256}, true},
      {512, 0.8, 16, {128, 128, 256}, true},
      {256, 1.2, 16, {128, 128, 256}, true},
  }};
  options.fp1_mlp = {256, 256};
  options.fp2_mlp = {256, 256};
  options.num_proposals = 256;
  options.proposal_radius = 0.3;
  options.proposal_num_samples = 16;
  options.proposal_mlp = {128, 128, 128};
  return options;
}

void VoteNetOptions::Check() const {
  for (size_t i = 0; i < sa.size(); ++i) {
    try {
      sa[i].Check();
    } catch (const OptionsError& e) {
      throw OptionsError("VoteNetOptions.sa" + std::to_string(i + 1) + ": " + e.what());
    }
    if (i > 0) {
      CheckOptionRange("VoteNetOptions", ("sa" + std::to_string(i + 1) + ".num_centroids").c_str(),
                       sa[i].num_centroids, 1, sa[i - 1].num_centroids);
    }
  }
  // Feature propagation interpolates from the three nearest of the last layer's centroids.
  CheckOptionRange("VoteNetOptions", "sa4.num_centroids", sa[3].num_centroids, 3, sa[2].num_centroids);
  CheckWidths("VoteNetOptions", "fp1_mlp", fp1_mlp);
  CheckWidths("VoteNetOptions", "fp2_mlp", fp2_mlp);
  CheckOptionRange("VoteNetOptions", "num_proposals", num_proposals, 1, sa[1].num_centroids);
  CheckOptionPositive("VoteNetOptions", "proposal_radius", proposal_radius);
  CheckOptionRange("VoteNetOptions", "proposal_num_samples", proposal_num_samples, 1, 1024);
  CheckWidths("VoteNetOptions", "proposal_mlp", proposal_mlp);
  CheckOptionRange("VoteNetOptions", "num_heading_bins", num_heading_bins, 1, 360);
  CheckOptionRange("VoteNetOptions", "mean_sizes.size()", mean_sizes.size(), size_t{1}, size_t{1000});
  for (const auto& size : mean_sizes) {
    for (double s : size) CheckOptionPositive("VoteNetOptions", "mean_sizes", s);
  }
}

void ReadOptions(const OptionsNode& node, VoteNetOptions* options) {
  if (node.Has("preset")) {
    std::string preset;
    node.Get("preset", &preset);
    if (preset == "cpu") {
      *options = VoteNetOptions::Cpu();
    } else if (preset == "reference") {
      *options = VoteNetOptions::Reference();
    } else {
      throw OptionsError(node.Where("preset") + "'" + preset + "' is not a preset (cpu, reference)");
    }
  }
  node.Get("use_color", &options->use_color);
  for (size_t i = 0; i < options->sa.size(); ++i) {
    const std::string key = "sa" + std::to_string(i + 1);
    if (node.Has(key)) ReadSetAbstraction(node.Child(key), &options->sa[i]);
  }
  GetInts(node, "fp1_mlp", &options->fp1_mlp);
  GetInts(node, "fp2_mlp", &options->fp2_mlp);
  node.Get("num_proposals", &options->num_proposals);
  node.Get("proposal_radius", &options->proposal_radius);
  node.Get("proposal_num_samples", &options->proposal_num_samples);
  GetInts(node, "proposal_mlp", &options->proposal_mlp);
  node.Get("num_heading_bins", &options->num_heading_bins);
  if (node.Has("mean_sizes")) {
    std::vector<double> flat;
    node.Get("mean_sizes", &flat);
    if (flat.empty() || flat.size() % 3 != 0) {
      throw OptionsError(node.Where("mean_sizes") + "expected x y z for each class, a multiple of 3 numbers");
    }
    options->mean_sizes.clear();
    for (size_t i = 0; i < flat.size(); i += 3) options->mean_sizes.push_back({flat[i], flat[i + 1], flat[i + 2]});
  }
}

void AngleToHeadingBin(double angle, int num_bins, int* bin, double* residual) {
  const double per_bin = 2.0 * kPi / num_bins;
  double shifted = std::fmod(std::fmod(angle, 2.0 * kPi) + 2.0 * kPi + 0.5 * per_bin, 2.0 * kPi);
  *bin = std::min(static_cast<int>(shifted / per_bin), num_bins - 1);
  *residual = shifted - (*bin * per_bin + 0.5 * per_bin);
}

double HeadingBinToAngle(int bin, double residual, int num_bins) {
  double angle = bin * (2.0 * kPi / num_bins) + residual;
  angle = std::fmod(angle + kPi, 2.0 * kPi);
  if (angle < 0.0) angle += 2.0 * kPi;
  return angle - kPi;
}

}  // namespace smnet::detect
