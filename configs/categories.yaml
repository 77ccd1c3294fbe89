# The target object classes and their procedural instances (sim/assets.h, CategoryCatalogOptions).
#
# Classes are named by three lists rather than a list of mappings, so the file stays flat:
#   category_names  every class, in index order (an object's `category` is its position here);
#                   each name must be one of the generators in sim/assets.cc
#   not_inserted    classes kept at realistic sizes (chair, bed, ...); all others are "inserted"
#                   objects, scaled so their largest side is uniform in
#                   [inserted_min_size, inserted_max_size] (the paper's appendix)
#   floor_only      classes never placed on a receptacle's surface
# A name in not_inserted or floor_only that is not in category_names is an error.
catalog:
  category_names: [chair, bed, toilet, couch, potted_plant,
                   bag, figurine, plant, puzzle_toy, vehicle_toy, lotion, doll_toy, cartridge, supplement, shoe]
  not_inserted: [chair, bed, toilet, couch, potted_plant]
  # Once scaled to 1-1.5 m only the tall, narrow inserted classes fit on tables and counters.
  floor_only: [chair, bed, toilet, couch, potted_plant, bag, puzzle_toy, vehicle_toy, cartridge, shoe]
  # Instances per class: [0, train) train, then val, then test; no instance is in two splits.
  train_instances: 80
  val_instances: 40
  test_instances: 40
  inserted_min_size: 1.0   # metres
  inserted_max_size: 1.5   # metres
  seed: 2024               # the same seed gives the same instances, bit for bit
  # Real furniture (sim/furniture_catalog.h): Sweet Home 3D catalogues (.sh3f, Debian package
  # sweethome3d-furniture) whose models become instances of the target classes furniture_table maps them
  # to (chair, bed, toilet, couch, potted_plant); the ten inserted classes stay procedural. Empty here, as
  # the shipped detector was trained on procedural instances; `smnet-sim generate --furniture-catalog
  # /usr/share/sweethome3d/furniture/Scopia.sh3f ...` turns it on. docs/assets.md lists the models.
  furniture_catalogs: []
  furniture_table: configs/furniture.yaml
  # Share of a split's instances of a class that are catalogue models (class: share); left out, a class
  # has catalogue models only wherever it has models in the split. Toilets have 3 models in all (1 per split).
  furniture_real_fraction: {}
  furniture_val_fraction: 0.2     # of each class's models, by model file
  furniture_test_fraction: 0.2
  furniture_max_triangles: 40000  # larger models are simplified by vertex clustering
  furniture_max_texture_size: 256 # pixels, longer side
