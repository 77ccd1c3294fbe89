#include "server/detect/votenet_loss.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "common/error.h"
#include "common/options.h"

namespace smnet::detect {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Squared distance that stands in for "no box" so a padded box is never the nearest, metres^2.
constexpr double kNoBoxDist2 = 1e8;
constexpr double kEps = 1e-6;

void Require(bool condition, const std::string& message) {
  if (!condition) throw InputError("VoteNet loss: " + message);
}

std::string Shape(const torch::Tensor& t) {
  if (!t.defined()) return "undefined";
  std::ostringstream s;
  s << t.sizes();
  return s.str();
}

void RequireShape(const torch::Tensor& t, const std::vector<int64_t>& sizes, const char* name) {
  if (t.defined() && t.sizes() == torch::IntArrayRef(sizes)) return;
  std::ostringstream expected;
  expected << torch::IntArrayRef(sizes);
  Require(false, std::string(name) + " must be " + expected.str() + ", got " + Shape(t));
}

// Squared distances between a [B, P, 3] and b [B, K, 3]: [B, P, K].
torch::Tensor PairwiseDist2(const torch::Tensor& a, const torch::Tensor& b) {
  return (a.unsqueeze(2) - b.unsqueeze(1)).pow(2).sum(3);
}

// Rows of x [B, K, C] at idx [B, P]: [B, P, C].
torch::Tensor GatherRows(const torch::Tensor& x, const torch::Tensor& idx) {
  return x.gather(1, idx.unsqueeze(-1).expand({-1, -1, x.size(2)}));
}

// The reference's huber_loss with delta 1: 0.5 e^2 below 1, |e| - 0.5 above.
torch::Tensor Huber(const torch::Tensor& error) {
  const torch::Tensor e = error.abs();
  const torch::Tensor quadratic = e.clamp_max(1.0);
  return 0.5 * quadratic.pow(2) + (e - quadratic);
}

// Per-element cross-entropy of scores [B, P, C] against labels [B, P]: [B, P].
torch::Tensor CrossEntropy(const torch::Tensor& scores, const torch::Tensor& labels,
                           const torch::Tensor& weight = torch::Tensor()) {
  namespace F = torch::nn::functional;
  auto options = F::CrossEntropyFuncOptions().reduction(torch::kNone);
  if (weight.defined()) options.weight(weight);
  return F::cross_entropy(scores.reshape({-1, scores.size(2)}), labels.reshape({-1}), options).view(labels.sizes());
}

// Mean of `loss` [B, P] over the entries where `weight` [B, P] is 1.
torch::Tensor MaskedMean(const torch::Tensor& loss, const torch::Tensor& weight) {
  return (loss * weight).sum() / (weight.sum() + kEps);
}

void ValidateTargets(const VoteNetOutput& output, const VoteNetTargets& t, const torch::Tensor& mean_sizes) {
  const int64_t b = output.seed_xyz.size(0);
  const int64_t nc = output.semantic_scores.size(2), ns = output.size_scores.size(2);
  Require(ns == nc, "one size cluster per class is expected");
  RequireShape(mean_sizes, {ns, 3}, "mean_sizes");
  Require(t.box_center.defined() && t.box_center.dim() == 3 && t.box_center.size(0) == b && t.box_center.size(1) >= 1,
          "box_center must be [" + std::to_string(b) + ", K >= 1, 3], got " + Shape(t.box_center));
  const int64_t k = t.box_center.size(1);
  RequireShape(t.box_center, {b, k, 3}, "box_center");
  RequireShape(t.box_size, {b, k, 3}, "box_size");
  RequireShape(t.box_yaw, {b, k}, "box_yaw");
  RequireShape(t.box_class, {b, k}, "box_class");
  RequireShape(t.box_mask, {b, k}, "box_mask");
  Require(t.box_class.scalar_type() == torch::kInt64, "box_class must be int64");
  Require(t.point_instance.defined() && t.point_instance.dim() == 2 && t.point_instance.size(0) == b &&
              t.point_instance.scalar_type() == torch::kInt64,
          "point_instance must be int64 [" + std::to_string(b) + ", N], got " + Shape(t.point_instance));
  Require(output.seed_indices.max().item<int64_t>() < t.point_instance.size(1),
          "point_instance has fewer points than the model's input");
  const torch::Tensor valid = t.box_mask > 0;
  Require((((t.box_class >= 0) & (t.box_class < nc)) | ~valid).all().item<bool>(),
          "a box class is outside [0, " + std::to_string(nc) + ")");
  Require((t.box_size > 0).all(2).logical_or(~valid).all().item<bool>(), "a box has a size that is not > 0");
  const torch::Tensor& inst = t.point_instance;
  Require(((inst >= -1) & (inst < k)).all().item<bool>(), "a point instance is outside [-1, K)");
  Require((valid.gather(1, inst.clamp_min(0)) | (inst < 0)).all().item<bool>(), "a point belongs to a padded box");
}

}  // namespace

VoteNetTargets MakeVoteNetTargets(const std::vector<CropLabels>& crops, const torch::Device& device) {
  if (crops.empty()) throw InputError("MakeVoteNetTargets: no crops");
  size_t k = 1;
  for (const CropLabels& crop : crops) k = std::max(k, crop.boxes.size());
  const int64_t b = static_cast<int64_t>(crops.size()), kk = static_cast<int64_t>(k);
  const int64_t n = static_cast<int64_t>(crops[0].point_instance.size());
  torch::Tensor center = torch::zeros({b, kk, 3}), size = torch::ones({b, kk, 3}), yaw = torch::zeros({b, kk});
  torch::Tensor cls = torch::zeros({b, kk}, torch::kInt64), mask = torch::zeros({b, kk});
  torch::Tensor instance = torch::empty({b, n}, torch::kInt64);
  auto c = center.accessor<float, 3>();
  auto s = size.accessor<float, 3>();
  auto y = yaw.accessor<float, 2>();
  auto l = cls.accessor<int64_t, 2>();
  auto m = mask.accessor<float, 2>();
  auto in = instance.accessor<int64_t, 2>();
  for (int64_t i = 0; i < b; ++i) {
    const CropLabels& crop = crops[i];
    if (crop.classes.size() != crop.boxes.size()) {
      throw InputError("MakeVoteNetTargets: crop " + std::to_string(i) + " has " + std::to_string(crop.boxes.size()) +
                       " boxes but " + std::to_string(crop.classes.size()) + " classes");
    }
    if (static_cast<int64_t>(crop.point_instance.size()) != n) {
      throw InputError("MakeVoteNetTargets: crop " + std::to_string(i) + " has " +
                       std::to_string(crop.point_instance.size()) + " points, crop 0 has " + std::to_string(n));
    }
    for (size_t j = 0; j < crop.boxes.size(); ++j) {
      const Box3& box = crop.boxes[j];
      for (int d = 0; d < 3; ++d) {
        c[i][j][d] = static_cast<float>(box.center[d]);
        s[i][j][d] = static_cast<float>(box.size[d]);
      }
      y[i][j] = static_cast<float>(box.yaw);
      l[i][j] = crop.classes[j];
      m[i][j] = 1.0f;
    }
    for (int64_t p = 0; p < n; ++p) {
      const int32_t label = crop.point_instance[p];
      if (label < -1 || label >= static_cast<int32_t>(crop.boxes.size())) {
        throw InputError("MakeVoteNetTargets: crop " + std::to_string(i) + " point " + std::to_string(p) +
                         " has instance " + std::to_string(label) + ", not -1 or a box index");
      }
      in[i][p] = label;
    }
  }
  return {center.to(device), size.to(device), yaw.to(device), cls.to(device), mask.to(device), instance.to(device)};
}

void VoteNetLossOptions::Check() const {
  CheckOptionPositive("VoteNetLossOptions", "near_threshold", near_threshold);
  CheckOptionRange("VoteNetLossOptions", "far_threshold", far_threshold, near_threshold, 100.0);
  CheckOptionRange("VoteNetLossOptions", "negative_weight", negative_weight, 0.0, 1e3);
  CheckOptionRange("VoteNetLossOptions", "positive_weight", positive_weight, 0.0, 1e3);
  CheckOptionRange("VoteNetLossOptions", "objectness_weight", objectness_weight, 0.0, 1e3);
  CheckOptionRange("VoteNetLossOptions", "semantic_weight", semantic_weight, 0.0, 1e3);
  CheckOptionRange("VoteNetLossOptions", "heading_class_weight", heading_class_weight, 0.0, 1e3);
  CheckOptionRange("VoteNetLossOptions", "size_class_weight", size_class_weight, 0.0, 1e3);
  CheckOptionPositive("VoteNetLossOptions", "scale", scale);
}

void ReadOptions(const OptionsNode& node, VoteNetLossOptions* options) {
  node.Get("near_threshold", &options->near_threshold);
  node.Get("far_threshold", &options->far_threshold);
  node.Get("negative_weight", &options->negative_weight);
  node.Get("positive_weight", &options->positive_weight);
  node.Get("objectness_weight", &options->objectness_weight);
  node.Get("semantic_weight", &options->semantic_weight);
  node.Get("heading_class_weight", &options->heading_class_weight);
  node.Get("size_class_weight", &options->size_class_weight);
  node.Get("scale", &options->scale);
}

const std::vector<std::string>& VoteNetLosses::Names() {
  static const std::vector<std::string> names = {
      "vote", "objectness", "center", "heading_class", "heading_residual", "size_class", "size_residual",
      "semantic", "box", "total", "positive_ratio", "objectness_accuracy"};
  return names;
}

std::vector<std::pair<std::string, double>> VoteNetLosses::Values() const {
  const torch::Tensor* fields[] = {&vote,       &objectness,    &center,   &heading_class,
                                   &heading_residual, &size_class, &size_residual, &semantic,
                                   &box,        &total,         &positive_ratio, &objectness_accuracy};
  std::vector<std::pair<std::string, double>> values;
  for (size_t i = 0; i < Names().size(); ++i) values.emplace_back(Names()[i], fields[i]->detach().item<double>());
  return values;
}

VoteNetLosses ComputeVoteNetLoss(const VoteNetOutput& output, const VoteNetTargets& targets,
                                 const torch::Tensor& mean_sizes, const VoteNetLossOptions& options) {
  options.Check();
  ValidateTargets(output, targets, mean_sizes);
  const int64_t nh = output.heading_scores.size(2), ns = output.size_scores.size(2);
  const torch::Tensor box_mask = targets.box_mask.to(torch::kFloat);
  const torch::Tensor no_box = (box_mask == 0).unsqueeze(1);  // [B, 1, K]
  VoteNetLosses losses;

  // Votes of seeds on an object against that object's centre.
  const torch::Tensor seed_instance = targets.point_instance.gather(1, output.seed_indices);
  const torch::Tensor on_object = (seed_instance >= 0).to(torch::kFloat);
  const torch::Tensor vote_target = GatherRows(targets.box_center, seed_instance.clamp_min(0));
  losses.vote = MaskedMean((output.vote_xyz - vote_target).abs().sum(2), on_object);

  // Objectness from the distance of each vote cluster's centre to the nearest box centre.
  const auto [cluster_dist2, assignment] =
      PairwiseDist2(output.proposal_xyz.detach(), targets.box_center).masked_fill(no_box, kNoBoxDist2).min(2);
  const torch::Tensor cluster_dist = (cluster_dist2 + kEps).sqrt();
  const torch::Tensor positive = (cluster_dist < options.near_threshold).to(torch::kFloat);
  const torch::Tensor supervised =
      ((cluster_dist < options.near_threshold) | (cluster_dist > options.far_threshold)).to(torch::kFloat);
  const torch::Tensor objectness_label = positive.to(torch::kInt64);
  const torch::Tensor class_weight = torch::tensor({static_cast<float>(options.negative_weight),
                                                    static_cast<float>(options.positive_weight)},
                                                   output.objectness_logits.options());
  losses.objectness =
      MaskedMean(CrossEntropy(output.objectness_logits, objectness_label, class_weight), supervised);

  // Centre: positive proposals to their nearest box, and every box to its nearest proposal.
  const torch::Tensor center_dist2 = PairwiseDist2(output.center, targets.box_center);
  const torch::Tensor to_box = std::get<0>(center_dist2.masked_fill(no_box, kNoBoxDist2).min(2));
  const torch::Tensor to_proposal = std::get<0>(center_dist2.min(1));
  losses.center = MaskedMean(to_box, positive) + MaskedMean(to_proposal, box_mask);

  // Heading bin and residual of the assigned box, as VoteNet's angle2class.
  const double per_bin = 2.0 * kPi / static_cast<double>(nh);
  const torch::Tensor yaw = targets.box_yaw.to(torch::kFloat).gather(1, assignment);
  const torch::Tensor shifted = torch::remainder(torch::remainder(yaw, 2.0 * kPi) + 0.5 * per_bin, 2.0 * kPi);
  const torch::Tensor heading_bin = torch::floor(shifted / per_bin).clamp(0, nh - 1).to(torch::kInt64);
  const torch::Tensor heading_residual = shifted - (heading_bin.to(torch::kFloat) * per_bin + 0.5 * per_bin);
  losses.heading_class = MaskedMean(CrossEntropy(output.heading_scores, heading_bin), positive);
  const torch::Tensor heading_onehot = torch::one_hot(heading_bin, nh).to(torch::kFloat);
  const torch::Tensor predicted_heading = (output.heading_residuals_normalized * heading_onehot).sum(2);
  losses.heading_residual = MaskedMean(Huber(predicted_heading - heading_residual / (kPi / nh)), positive);

  // Size cluster (= class) and the residual normalised by the cluster's mean size.
  const torch::Tensor assigned_class = targets.box_class.gather(1, assignment);
  losses.size_class = MaskedMean(CrossEntropy(output.size_scores, assigned_class), positive);
  const torch::Tensor mean_size =
      mean_sizes.to(output.center.device()).index_select(0, assigned_class.reshape({-1})).view_as(output.center);
  const torch::Tensor size_label = (GatherRows(targets.box_size.to(torch::kFloat), assignment) - mean_size) / mean_size;
  const torch::Tensor size_onehot = torch::one_hot(assigned_class, ns).to(torch::kFloat).unsqueeze(-1);
  const torch::Tensor predicted_size = (output.size_residuals_normalized * size_onehot).sum(2);
  losses.size_residual = MaskedMean(Huber(predicted_size - size_label).mean(2), positive);

  losses.semantic = MaskedMean(CrossEntropy(output.semantic_scores, assigned_class), positive);

  losses.box = losses.center + options.heading_class_weight * losses.heading_class + losses.heading_residual +
               options.size_class_weight * losses.size_class + losses.size_residual;
  losses.total = options.scale * (losses.vote + options.objectness_weight * losses.objectness + losses.box +
                                  options.semantic_weight * losses.semantic);

  torch::NoGradGuard no_grad;
  losses.positive_ratio = positive.mean();
  const torch::Tensor correct = (output.objectness_logits.argmax(2) == objectness_label).to(torch::kFloat);
  losses.objectness_accuracy = MaskedMean(correct, supervised);
  return losses;
}

}  // namespace smnet::detect
