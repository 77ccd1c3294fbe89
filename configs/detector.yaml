# The detector: VoteNet sizes (model), its training (loss, crop, training, val_detector) and its use
# over whole tours (detector). Units are metres, radians and seconds; z is up.

# Network sizes: a preset (cpu or reference, see server/detect/votenet_options.h) and any overrides.
# mean_sizes are replaced by the train split's per-class means when training.mean_sizes_from_data.
model:
  preset: cpu
  use_color: true

# VoteNet's loss weights (the reference's), but the heading class and the semantic loss at 1.0 instead of
# 0.1. With 0.1 the heading cross-entropy stayed at ln(12) for 5000 steps on our data (uniform object yaws);
# with 1.0 it fell from 2.50 to 2.27 within 800 steps of the same batches. With the semantic loss at 0.1 the
# model labelled 64% of the test boxes it found right, with 1.0 it labels 88% (see the models/ card).
loss:
  near_threshold: 0.3
  far_threshold: 0.6
  objectness_weight: 0.5
  semantic_weight: 1.0
  heading_class_weight: 1.0

# Training crops: 4 x 4 x 3 m (x, y, z up), 20000 points, random flips and yaw rotations.
crop:
  size: [4.0, 4.0, 3.0]
  num_points: 20000
  center_jitter: 0.5
  flip: true
  rotate: true
  min_visible_fraction: 0.5

training:
  crops: object_centred     # object_centred (paper) or sliding
  mean_sizes_from_data: true
  epochs: 8
  batch_size: 4
  learning_rate: 0.002      # Adam, linear warm-up then cosine decay
  warmup_steps: 100
  final_lr_fraction: 0.05
  weight_decay: 0.0
  checkpoint_seconds: 300
  log_every_steps: 20
  val_scenes: 8             # val tours scored after every epoch
  device: cpu               # cpu, cuda, cuda:N
  threads: 0                # LibTorch's intra-op and OpenBLAS's threads, 0: every core
  seed: 2024

# Detection for mAP (validation and smnet-eval detect): a low threshold so that AP sees the whole
# ranking, class-aware NMS at IoU 0.25 (VoteNet's evaluation protocol), and each kept box fused with the
# proposals it overlaps at IoU 0.25 or more, from a 0.5 m window margin and two views of each window.
# On the first 16 val episodes this lifts the shipped model's mAP@50 from 0.296 to 0.413 (VoteNet's
# protocol) for 1.6 times the detection time; the sweep is in the models/ card.
val_detector:
  score_threshold: 0.05
  nms: {iou_threshold: 0.25, class_aware: true}
  fusion_iou: 0.25
  proposal_margin: 0.5
  mirror_views: 2
  floor_classes: [chair, bed, toilet, couch, potted_plant, bag, puzzle_toy, vehicle_toy, cartridge, shoe]
  max_rest_gap: 0.3

# The ablation of the scan preparation: val_detector without levelling, cleaning, height limits or the
# resting rule (the floor is still the plane, the voxels the same), as the detector ran before it.
val_detector_unprepared:
  score_threshold: 0.05
  nms: {iou_threshold: 0.25, class_aware: true}
  fusion_iou: 0.25
  proposal_margin: 0.5
  mirror_views: 2
  scan: {min_level_degrees: 10.0, max_below_floor: 100.0, max_height: 1000.0, min_neighbours: 0}

# Detection in the product (the object map): 3D NMS at the paper's IoU 0.05, each kept box fused with the
# proposals it overlaps at IoU 0.25 or more, proposals centred 0.5 m inside the window edges, two views of
# each window, and the confidence threshold at 0.9 instead of the paper's 0.99 (our model's objectness is
# less confident). On the first 16 val episodes (32 tours, 834 objects) 0.9 gives the best Object Map
# Quality, 0.489 (precision@25 0.73, recall@25 0.71), against 0.466 at 0.8 and 0.458 at 0.95:
#   smnet-eval detect --dataset data/smnet-medium-2024 --split val --max-episodes 16 \
#     --model models/detector-cpu-2024.pt --section detector --threshold 0.7 --score-thresholds 0.7 0.8 0.85 0.9 0.95 0.98
# For models/detector-homes-2026.pt on the homes val split (8 episodes) OMQ is 0.369 at 0.85, 0.367 at 0.9 and
# 0.353 at 0.8, so 0.9 stays (its card, "The object map").
detector:
  window_size: [4.0, 4.0, 3.0]
  window_stride: [2.0, 2.0, 1.5]
  window_points: 20000
  min_window_points: 500
  proposal_margin: 0.5      # metres, at most (window_size - window_stride) / 2
  mirror_views: 2           # 1, 2 or 4 views of each window (identity and mirrors), each a forward pass
  fusion_iou: 0.25          # 0: no box fusion
  fusion_min_score: 0.5     # proposals from this score join the fusion, not the detections
  candidate_min_score: 0.5  # weaker detections kept as candidates, which only complete a moved pair
  batch_size: 4
  score_threshold: 0.9
  nms: {iou_threshold: 0.05, class_aware: false}
  # Clouds from any tool are first levelled on their floor plane, cleaned and, when denser, averaged in
  # the training tours' 3 cm voxels (server/detect/scan_preparation.h); these are the defaults, spelled out.
  scan:
    voxel_size: 0.03            # metres, the training tours' voxels
    ransac_points: 20000
    ransac_iterations: 300
    max_tilt_degrees: 10.0
    plane_inlier_distance: 0.03 # metres
    min_floor_support: 0.2
    min_level_degrees: 0.5
    max_below_floor: 0.15       # metres
    max_height: 3.0             # metres: one row of 3 m windows, the only one the network was trained on
    outlier_radius: 0.08        # metres
    min_neighbours: 3
    cell_size: 2.0              # metres: points are prepared cell by cell, each from the points near it
    fill_above_spacing: 0.06    # metres: a scan whose points lie farther apart is filled between neighbours
    fill_reach: 1.8             # segments up to this many spacings long are filled
  # Detection while a tour arrives (DetectionStream in server/detect/detector.h): the floor is taken from
  # the first frame_points points and kept unless the whole tour's floor is more than floor_tolerance off;
  # a window runs once no point has arrived in its cells for settle_points points.
  stream: {frame_points: 300000, floor_tolerance: 0.02, settle_points: 300000}
  # Boxes rest where objects rest: these classes stand on the floor (the generator's floor_only list in
  # configs/categories.yaml); any other box needs points under it within max_rest_gap of its bottom.
  floor_classes: [chair, bed, toilet, couch, potted_plant, bag, puzzle_toy, vehicle_toy, cartridge, shoe]
  max_rest_gap: 0.3             # metres
  descriptor: seeds         # seeds (paper 4.1), proposal (appendix) or none
  # The lean CPU engine (server/detect/lean_votenet.h): the same detections as LibTorch's forward
  # (ShippedDetector.LeanEngineGivesTheTorchEnginesDetections) at 4.1x its windows per second on 2 cores
  # (detector_bench BM_WindowForward); torch is the reference and the only engine for a GPU.
  engine: lean
  device: cpu
  threads: 0
  seed: 2024
