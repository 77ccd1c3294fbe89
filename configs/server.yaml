# smnet-server options (server/service/service_options.h, proto/bus.h).
service:
  data_dir: var/smnet                      # persistent state; mount a volume here in a container
  server_id: smnet-server
  detector_model: models/detector-cpu-2024.pt
  detector_config: configs/detector.yaml
  detector_section: detector               # the product options: threshold, window margin, 3D NMS at IoU 0.05
  matcher: models/matcher-smnet.pt         # or h-l2
  tour_workers: 1                          # tours processed at once, each of another environment
  detector_threads: 0                      # LibTorch threads per detection (0: every core)
  queue_capacity: 16                       # committed tours waiting or in progress before commits are refused
  health_period_s: 2.0
  status_period_s: 0.25                    # least time between two progress statuses of a tour
  limits:
    max_chunk_bytes: 8388608               # 8 MiB
    max_chunks_per_tour: 4096
    max_tour_points: 20000000
    max_environments: 1024                 # uploads that would start more environments, or more tours
    max_tours_per_environment: 100000      # of one environment, fail naming the limit
    commit_timeout_s: 60                   # a commit whose chunks have not all arrived then fails
  decode:
    max_points: 2000000                    # per chunk
    max_payload_bytes: 8388608
  alignment:
    inlier_threshold_m: 0.3
    iterations: 5000
    min_inliers: 3
    min_sample_separation_m: 0.5
    seed: 0
    candidates_per_object: 3               # each A object's best B objects offered to RANSAC besides the pairs
  change:
    moved_threshold_m: 0.5
    static_pair_iou: 0.25                  # unmatched objects overlapping after alignment are paired
  structure_registration:                  # the tours' clouds, when their objects do not align
    min_height_m: 0.3                      # walls and furniture above the floor, below the ceiling
    max_height_m: 2.0
    voxel_size_m: 0.15
    normal_radius_m: 0.4
    feature_radius_m: 0.75                 # FPFH
    ransac_iterations: 20000
    inlier_distance_m: 0.2
    min_inlier_fraction: 0.3
    icp_iterations: 30
    refine_object_alignment: false         # true: also refine the objects' alignment (models/matchers.md)
    confident_inlier_fraction: 0.7         # a weaker refinement is checked against a registration
    seed: 0

bus:
  domain_id: 0
  config_file: configs/cyclonedds.xml      # loopback; see deploy/README.md for other interfaces
  max_blocking_s: 10.0
