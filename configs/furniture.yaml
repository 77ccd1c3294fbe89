# What the Sweet Home 3D furniture catalogues' entries become in episodes (sim/furniture_catalog.h,
# FurnitureTableOptions). Debian package sweethome3d-furniture: BlendSwap-CC-0, BlendSwap-CC-BY, KatorLegaz,
# Reallusion and Scopia .sh3f files under /usr/share/sweethome3d/furniture (820 entries, 629 distinct
# category + name pairs; reviewed by name in December 2024, see docs/assets.md for what is used).
#
# The table is flat:
#   classes              target classes entries may become (CategoryCatalogOptions class names)
#   roles                static-furniture roles entries may become (furniture and clutter, never targets)
#   excluded_categories  catalogue categories never used, whatever the name: outdoor things, people,
#                        vehicles, doors and windows, staircases (entries flagged doorOrWindow are never used either)
#   names                entry name -> class or role, compared ignoring case; names not listed are not used
#
# Review rules:
#   - A target class gets only what a person annotating an indoor scan would label as that class:
#     armchairs, office, bar and high chairs are chairs; stools, benches and ottomans are not.
#     Sofas, couches and sofa beds (closed) are couches; the opened sofa bed is left out (neither).
#     Urinals, bidets and potties are not toilets. Potted plants of 30 cm and more are potted_plant;
#     cut flowers in vases are decor; table-top plants under 25 cm (cactus, succulent, little plant,
#     bamboo) are left out, as they look like the inserted `plant` class without being labelled.
#   - Things that look like inserted classes (bags, backpacks, suitcases, shoes, dolls, toys) are left out.
#   - Roles are floor-standing or table-top pieces; wall- and ceiling-mounted ones (upper cabinets, hoods,
#     wall TVs, ceiling and wall lamps, towel racks) are left out, as layouts place furniture on floors.
#   - Flat things (rugs, mats, bills, plugs, switches) and a whole-room set ("Contemporary living room") are left out.
furniture:
  classes: [chair, bed, toilet, couch, potted_plant]
  roles: [table, desk, wardrobe, cabinet, shelf, sink, bath, appliance, tv, lamp, stool, piano, fireplace,
          radiator, sports, clutter, decor]
  excluded_categories: [Exterior, Characters, Vehicles, Doors and windows, Staircases]
  names:
    # chair
    Chair: chair
    Chair with cushion: chair
    Armchair: chair
    Modern armchair: chair
    Winchester armchair: chair
    Oak chair: chair
    Osaka chair: chair
    Ryokan chair: chair
    Plastic chair: chair
    Folding chair: chair
    Child chair: chair
    Children chair: chair
    Bar chair: chair
    Baby high chair: chair
    Class seat: chair
    # bed
    Bed: bed
    Baby bed: bed
    Bunk bed: bed
    Captain's bed: bed
    Child bed: bed
    Crib: bed
    Day bed: bed
    Futon: bed
    Hospital bed: bed
    Iron bed: bed
    Mezzanine bed: bed
    # toilet
    Toilets unit: toilet
    # couch
    Sofa: couch
    Sofa 2 seats: couch
    Sofa 3 seats: couch
    Couch: couch
    Corner sofa: couch
    Burlap sofa: couch
    Clear sofa: couch
    Futon couch: couch
    Winchester sofa: couch
    Convertible sofa BZ: couch
    # potted_plant
    Plant: potted_plant
    Indoor plant: potted_plant
    Decorative plant: potted_plant
    Spathiphyllum: potted_plant
    Spider plant: potted_plant
    Yucca: potted_plant
    Ficus: potted_plant
    Bonsai tree: potted_plant
    Orchids: potted_plant
    # table
    Table: table
    Bar table: table
    Black table: table
    Children table: table
    Coffee table: table
    Folding table: table
    Glass table: table
    Oak table: table
    Round table: table
    Table on trestles: table
    Table with tablecloth: table
    Wooden alder table: table
    Wooden table: table
    Wooden teak table: table
    Dressing table: table
    Workbench: table
    # desk
    Desk: desk
    Desk table: desk
    Wooden desk: desk
    Technical table: desk
    # wardrobe
    Wardrobe: wardrobe
    Cupboard: wardrobe
    Clothes rack: wardrobe
    Locked locker: wardrobe
    # cabinet
    Bedside table: cabinet
    Changing table: cabinet
    Chest: cabinet
    Dresser with drawers: cabinet
    Drawers cabinet: cabinet
    Glass door cabinet: cabinet
    High cabinet: cabinet
    Lower cabinet: cabinet
    Lower corner cabinet: cabinet
    Small lower cabinet: cabinet
    Island: cabinet
    Island extension: cabinet
    Filing cabinet: cabinet
    Safe: cabinet
    TV stand: cabinet
    Television cabinet: cabinet
    # shelf
    Bookcase: shelf
    Full bookcase: shelf
    Shelves: shelf
    Vertical shelves: shelf
    # sink
    Washbasin: sink
    Basin: sink
    Small lavatory: sink
    Vanity: sink
    Double vanity: sink
    Sink: sink
    Sink cabinet: sink
    Bidet: sink
    # bath
    Bath: bath
    Corner bathtub: bath
    Island bath: bath
    Shower stall: bath
    # appliance
    Fridge: appliance
    Large fridge: appliance
    Refrigerator: appliance
    Chest freezer: appliance
    Cooker: appliance
    Stove: appliance
    Large stove: appliance
    Double oven: appliance
    Washing machine: appliance
    Clothes washing machine: appliance
    Dryer machine: appliance
    Water cooler: appliance
    # tv
    TV: tv
    "TV 16:9": tv
    # lamp
    Lamp: lamp
    Little lamp: lamp
    Desk lamp: lamp
    Pedestal vase lamp: lamp
    # stool
    Stool: stool
    Bar stool: stool
    Puff: stool
    Bench: stool
    Piano bench: stool
    Armchair ottoman: stool
    # piano
    Grand piano: piano
    Upright piano: piano
    # fireplace
    Fireplace: fireplace
    # radiator
    Radiator: radiator
    # sports
    Abdominal bench: sports
    Fitness tower: sports
    Indoor bike: sports
    Treadmill: sports
    Pool table: sports
    Football table: sports
    Table tennis: sports
    Punching ball: sports
    # clutter
    Box: clutter
    Cardboard box: clutter
    Open cardboard box: clutter
    Crate: clutter
    Barrel: clutter
    Trunck: clutter
    Clothes basket: clutter
    Recycling bin: clutter
    Bullet trash can: clutter
    Dustbin: clutter
    Clothes horse: clutter
    Step ladder: clutter
    Small step ladder: clutter
    Wood logs: clutter
    Speaker: clutter
    Doll house: clutter
    Rocking horse: clutter
    Electric guitar: clutter
    Aquarium: clutter
    # decor
    Vase: decor
    Flowers: decor
    Tulips: decor
    White lily: decor
