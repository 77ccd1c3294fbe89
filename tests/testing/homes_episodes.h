// The world the shipped models were trained for (scripts/make-dataset.sh homes) at test size: Sweet Home 3D
// furniture, the homes look and the realistic capture in the small preset's flats.
#pragma once

#include "sim/assets.h"
#include "sim/episode.h"

namespace smnet::testing {

// configs/categories.yaml's classes with the installed furniture catalogues (InstalledFurnitureCatalogs).
sim::CategoryCatalogOptions HomesCatalogOptions();

// configs/sim.yaml's small preset with door frames, skirting and room-kind materials, captured as
// configs/sim.yaml's capture_realistic.
sim::EpisodeOptions SmallHomesEpisodeOptions();

}  // namespace smnet::testing
