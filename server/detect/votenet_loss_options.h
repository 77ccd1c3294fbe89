// Weights and thresholds of VoteNet's training losses (votenet_loss.h), torch-free.
#pragma once

namespace smnet {
class OptionsNode;
}  // namespace smnet

namespace smnet::detect {

struct VoteNetLossOptions {
  // A proposal whose cluster centre is nearer than near_threshold (metres) to a box centre is positive;
  // one farther than far_threshold from every box is negative; those between are not supervised.
  double near_threshold = 0.3;
  double far_threshold = 0.6;
  // Cross-entropy weights of the negative and positive objectness classes.
  double negative_weight = 0.2;
  double positive_weight = 0.8;
  // total = scale * (vote + objectness_weight * objectness + box + semantic_weight * semantic), with
  // box = center + heading_class_weight * heading_class + heading_residual
  //           + size_class_weight * size_class + size_residual (the reference's weights and scale 10).
  double objectness_weight = 0.5;
  double semantic_weight = 0.1;
  double heading_class_weight = 0.1;
  double size_class_weight = 0.1;
  double scale = 10.0;

  void Check() const;
};

void ReadOptions(const OptionsNode& node, VoteNetLossOptions* options);

}  // namespace smnet::detect
