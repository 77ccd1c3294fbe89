# Options of the episode generator (sim/).

# Procedural environments (sim/environment.h, EnvironmentOptions): rooms from a recursive split of a
# rectangular footprint (aspect 1-2, room sides >= 2.5 m), joined by doorways, with furniture and clutter.
# The floor area (sum of the room interiors) is uniform in [min_area_m2, max_area_m2].

# Small flats, for tests and the demo; 30 objects of 1-1.5 m crowd them, so tours use tour_small.
environment_small:
  min_area_m2: 100
  max_area_m2: 140
  min_rooms: 3
  max_rooms: 5
  wall_thickness: 0.12      # metres
  wall_height: 2.6          # metres; doorways are open up to 2.1 m
  door_width: 1.1           # metres
  ceiling: true
  furniture_per_10m2: 1.2   # static pieces (tables, counters, shelves, cabinets, desks, wardrobes)
  clutter_per_room: 4       # small boxes and cylinders on the floor and on furniture tops
  # With furniture catalogues (configs/categories.yaml furniture_catalogs, or smnet-sim generate
  # --furniture-catalog), the share of pieces and of clutter items that are catalogue models of the
  # episode's split, of the roles of the room's kind (the largest room is the living room, the next the
  # kitchen, the smallest the bathroom, the others bedrooms and studies): living tv/shelf/table/lamp/cabinet/
  # piano/fireplace/radiator/stool, kitchen cabinet/appliance/sink/table/stool, bedroom wardrobe/cabinet/
  # lamp/desk/shelf/radiator, bathroom sink/bath/cabinet/radiator, study desk/shelf/cabinet/lamp/sports/stool;
  # clutter is decor on tops and clutter models on the floor. 0 keeps everything procedural.
  catalog_furniture_fraction: 1.0
  catalog_clutter_fraction: 0.5
  # The homes look, off until the shipped models are trained on it: every test episode and the shipped
  # floors were measured on the plain rooms. With door frames the small test episode of
  # tests/match/tour_registration_test.cc aligns ambiguously at 0 degrees (support 0.64 twice).
  door_frames: false        # casings 7 cm wide around each doorway on both wall faces
  skirting: false            # skirting boards 9 cm high along the foot of the walls
  home_materials: false      # floors, walls and ceilings by room kind (tiles, planks, carpet, wallpaper, plaster)

# Houses.
environment_medium:
  min_area_m2: 200
  max_area_m2: 350
  min_rooms: 5
  max_rooms: 8
  wall_thickness: 0.12
  wall_height: 2.6
  door_width: 1.1
  ceiling: true
  furniture_per_10m2: 1.2
  clutter_per_room: 4
  catalog_furniture_fraction: 1.0
  catalog_clutter_fraction: 0.5
  door_frames: false
  skirting: false
  home_materials: false

# Houses as medium, with the homes look (scripts/make-dataset.sh homes, the shipped models' data).
environment_homes:
  min_area_m2: 200
  max_area_m2: 350
  min_rooms: 5
  max_rooms: 8
  wall_thickness: 0.12
  wall_height: 2.6
  door_width: 1.1
  ceiling: true
  furniture_per_10m2: 1.2
  clutter_per_room: 4
  catalog_furniture_fraction: 1.0
  catalog_clutter_fraction: 0.5
  door_frames: true
  skirting: true
  home_materials: true

# Building-scale, as the paper's Matterport3D scenes (517 m^2 of floor on average).
environment_paper:
  min_area_m2: 400
  max_area_m2: 600
  min_rooms: 8
  max_rooms: 12
  wall_thickness: 0.12
  wall_height: 2.6
  door_width: 1.1
  ceiling: true
  furniture_per_10m2: 1.2
  clutter_per_room: 4
  catalog_furniture_fraction: 1.0
  catalog_clutter_fraction: 0.5
  door_frames: false
  skirting: false
  home_materials: false

# Navigation grid (sim/navigation.h): a downward ray per cell gives floor, supports and clearance.
navigation:
  cell_size: 0.05             # metres
  floor_tolerance: 0.03       # metres
  min_support_height: 0.25    # metres above the floor
  max_support_height: 1.3
  min_support_normal_z: 0.95

# Layouts (sim/layout.h, paper section 3.2): 30 objects, then 1/3 moved, 1/3 removed, as many added.
layout:
  initial_objects: 30
  moved_fraction: 0.3333333333
  removed_fraction: 0.3333333333
  support_probability: 0.4
  min_gap: 0.05               # metres between footprints
  max_translation: 10.0       # metres, the random motion of the modified environment

# Tours (sim/tour.h, paper section 3.2).
tour:
  num_candidates: 1000
  min_clearance: 1.0          # metres from any obstacle
  min_hop: 2.0                # metres
  path_clearance: 0.35        # metres; lower than min_clearance so doorways pass
  step_forward: 0.25          # metres
  turn_min_degrees: 10
  turn_max_degrees: 15
  max_steps: 3000

# The small preset's flats leave almost no floor 1 m from the 30 objects; its candidates keep 0.75 m.
tour_small:
  min_clearance: 0.75
  path_clearance: 0.3

# Camera (paper: tilted 22.5 degrees down).
camera:
  width: 320                  # pixels
  height: 240
  hfov_degrees: 90
  height_above_floor: 1.5     # metres
  tilt_down_degrees: 22.5

# Point clouds and ground truth of an episode.
episode:
  max_height_above_camera: 0.5  # metres; higher points (mostly ceiling) are dropped
  voxel_size: 0.03              # metres
  min_observed_voxels: 20       # an object with fewer seen voxels is not observed
  min_seen_place_samples: 3     # of 10 sample points of a place; fewer seen by the other tour: place not seen

# Captures (smnet-sim generate --capture NAME; sim/sensor.h, sim/reconstruction.h): what the sensor, its
# tracking and the delivery do to a tour. "ideal" (no section) renders exact depth and colour at exact
# poses, in 3 cm voxels.
# Range-dependent depth noise and grazing dropouts only.
capture_noisy:
  sensor: {enabled: true, sigma_at_1m: 0.0025, dropout_grazing_degrees: 78}

# A handheld structured-light sensor (Kinect v1 / Structure class): depth noise of 2.5 mm at 1 m growing
# with range squared, disparity steps of 3 mm at 1 m, 0.4-4.5 m range, dropouts on grazing (beyond 75 deg),
# dark (luminance < 35, 60 %) and random (2 %) pixels, flying pixels at 10 cm depth jumps (a fifth of
# them: with every frame's points kept, more streak the free space of a whole tour),
# auto exposure (+-0.35 stops) and white balance (+-6 %) drifting over about 2 s of frames, colour noise
# of 3 levels; tracking errors of 3 cm and 0.5 deg that wander over 10 m of path (after loop closure).
capture_realistic:
  sensor:
    enabled: true
    sigma_at_1m: 0.0025
    quantization_at_1m: 0.003
    min_range: 0.4
    max_range: 4.5
    dropout_grazing_degrees: 75
    dark_luminance: 35
    dark_dropout: 0.6
    random_dropout: 0.02
    flying_edge_jump: 0.1
    flying_probability: 0.2
    exposure_stops: 0.35
    white_balance: 0.06
    color_period_frames: 60
    pixel_noise: 3
  pose_drift: {translation_sigma: 0.03, yaw_sigma_degrees: 0.5, correlation_length: 10.0}

# As realistic, delivered as a reconstruction: every second frame fused in a TSDF of 3 cm voxels, the
# tour cloud being the vertices of its mesh (as a real scan's mesh PLY), not voxels of raw points. The
# fusion carves flying pixels away, so half of the edge pixels fly here.
capture_reconstructed:
  sensor:
    enabled: true
    sigma_at_1m: 0.0025
    quantization_at_1m: 0.003
    min_range: 0.4
    max_range: 4.5
    dropout_grazing_degrees: 75
    dark_luminance: 35
    dark_dropout: 0.6
    random_dropout: 0.02
    flying_edge_jump: 0.1
    flying_probability: 0.5
    exposure_stops: 0.35
    white_balance: 0.06
    color_period_frames: 60
    pixel_noise: 3
  pose_drift: {translation_sigma: 0.03, yaw_sigma_degrees: 0.5, correlation_length: 10.0}
  delivery: fused
  fusion: {voxel_length: 0.03, sdf_truncation: 0.09, max_depth: 4.0, every_nth_frame: 2}
