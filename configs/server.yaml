# smnet-server options (server/service/service_options.h, proto/bus.h).
service:
  data_dir: var/smnet                      # persistent state; mount a volume here in a container
  server_id: smnet-server
  detector_model: models/detector-homes-2026.pt
  detector_config: configs/detector.yaml
  detector_section: detector               # the product options: threshold, window margin, 3D NMS at IoU 0.05
  matcher: models/matcher-smnet.pt         # or h-l2
  tour_workers: 1                          # tours processed at once, each of another environment
  detector_threads: 0                      # detector threads (LibTorch, OpenBLAS, the lean engine; 0: every core)
  queue_capacity: 16                       # committed tours waiting or in progress before commits are refused
  held_decoded_points: 4000000             # received chunks kept decoded until detection (57 MiB; 0: none)
  stream_detection: true                   # detect windows while a tour's chunks arrive (needs them held)
  health_period_s: 2.0
  status_period_s: 0.25                    # least time between two progress statuses of a tour
  limits:
    max_chunk_bytes: 8388608               # 8 MiB
    max_chunks_per_tour: 4096
    max_tour_points: 20000000
    max_environments: 1024                 # uploads that would start more environments, or more tours
    max_tours_per_environment: 100000      # of one environment, fail naming the limit
    commit_timeout_s: 60                   # a commit whose chunks have not all arrived then fails
    upload_idle_s: 300                     # a receiving tour's upload silent this long gives its name up
    max_detection_s: 60                    # a tour still detecting after this fails (a 2M-point tour: 3.6 s)
    abandoned_upload_s: 3600               # a never-committed tour silent this long is deleted, and its empty environment
    max_stored_bytes: 0                    # budget of all environments' files, bytes (0: none)
    max_environment_bytes: 0               # budget of one environment's files, bytes (0: none)
    min_free_bytes: 1073741824             # a chunk that would leave less free disk than this (1 GiB) fails its tour
  decode:
    max_points: 2000000                    # per chunk
    max_payload_bytes: 8388608
  geometry:                                # each tour's cloud in columns (server/match/tour_geometry.h)
    cell_m: 0.05
    max_cells: 8000000
    outlier_fraction: 0.001
    structure_min_height_m: 0.3            # walls and furniture above the floor, below the ceiling
    structure_max_height_m: 2.0
    structure_min_slabs: 3
    coverage_cell_m: 0.25
    sight:                                 # which places a tour with camera poses saw (server/match/sight_lines.h)
      voxel_m: 0.05
      min_points: 2                        # a lone point (a flying pixel) blocks no sight line
      max_voxels: 268435456
      box_margin_m: 0.1
      max_sight_m: 10.0
      require_surface: false
      min_samples: 3                       # of 10 sample points per place, as the generator's truth
      pose_spacing_m: 0.1
      pose_spacing_degrees: 5.0
      max_poses: 4000
  alignment:                               # the objects' proposal (server/match/alignment.h)
    inlier_threshold_m: 0.3
    iterations: 5000
    min_inliers: 3
    min_sample_separation_m: 0.5
    seed: 0
    candidates_per_object: 3               # each A object's best B objects offered to RANSAC besides the pairs
  registration:                            # verified on the structure, any yaw (server/match/tour_registration.h)
    coarse_cell_m: 0.2
    yaw_peaks: 4
    translation_peaks: 8
    refine_hypotheses: 16
    direction_radius_m: 0.25
    inlier_distance_m: 0.1
    icp_iterations: 15
    max_points: 6000
    min_inlier_fraction: 0.5               # an accepted transform puts this share of the structure on the other's
    min_overlap_fraction: 0.2
    ambiguity_margin: 0.03
    prefer_objects_margin: 0.05
  change:                                  # server/match/change_states.h
    moved_threshold_m: 0.5
    static_pair_iou: 0.25                  # detections at the same place after alignment are unchanged
    in_place_distance_m: 0.3
    reid_same_label: true                  # re-identified pairs share a label, or one detection
    reid_other_label_probability: 0.1      #   gives the other's label this probability or more
    reid_not_seen: true                    # then what left or appeared against what the other tour never saw
    reid_min_score: 0                      # what left against what appeared: matcher score (3D-SMNet: probability),
    reid_max_size_ratio: 1.3               #   box extents within this ratio, mean colours' chromaticities
    reid_max_chroma_distance: 0.06         #   within this distance and brightnesses within this ratio
    reid_max_brightness_ratio: 1.6         #   (exposure drifts); measured in models/matchers.md
    reid_sure_score: 0.9                   # a pair the matcher scores this or more passes the three tests
    reid_sure_widening: 2.0                #   widened: ratios squared, chroma distance doubled
    drop_single_static: true               # one tour's detection on structure both tours hold: a false detection
    pair_candidates: true                  # a weaker detection (detector.candidate_min_score) completes a move
    candidate_min_match_score: 0.3         #   where the matcher's score reaches this
    evidence:                              # server/match/object_evidence.h
      box_margin_m: 0.05
      support_clearance_m: 0.08
      present_ratio: 0.5
      max_color_distance: 60
      min_voxels: 8
      seen_cell_m: 0.1
      seen_margin_m: 0.2
      seen_below_m: 0.15
      min_seen_fraction: 0.1
      use_sight_lines: true                # sight lines decide "seen" when the tour has poses, not the coverage above
    confidence:                            # right share per basis, below and above a detection score of
      score_edges: [0.98]                  #   0.98, on a calibration split nothing else was tuned on:
      in_place: [0.494, 0.948]             #   smnet-eval changes --split val on data/calib-homes-val
      still_there: [0.161, 0.250]          #   (smnet-sim generate --split val --episodes 24 --seed 9304
      not_seen: [0.481, 0.643]             #   --preset homes --capture realistic with the furniture
      reidentified: [0.603, 0.981]         #   catalogues; models/matchers.md); still_there with
      gone: [0.561, 0.577]                 #   drop_single_static false; unaligned, which no tour of the
      appeared: [0.387, 0.683]             #   split was, not_seen's
      unaligned: [0.481, 0.643]

bus:
  domain_id: 0
  config_file: configs/cyclonedds.xml      # loopback; see deploy/README.md for other interfaces
  max_blocking_s: 10.0

http:                                      # GET /metrics (Prometheus text) and /health (docs/server.md)
  address: 127.0.0.1                       # loopback: the metrics name environments; 0.0.0.0 for every interface
  port: 0                                  # 0: no HTTP; smnet-server --http-port 9464 turns it on
  viewer:                                  # the change viewer at / (docs/server.md, "Viewer")
    enabled: true
    viewer_dir: viewer                     # index.html, viewer.js and node_modules/three (npm)
    max_points: 500000                     # a denser tour is thinned by a stride
    cached_environments: 8                 # environments whose points are kept (7.5 MB each), warmed at start
