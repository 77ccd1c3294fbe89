#include "tests/testing/homes_episodes.h"

#include "common/options.h"
#include "tests/testing/furniture_catalogs.h"

namespace smnet::testing {

sim::CategoryCatalogOptions HomesCatalogOptions() {
  auto options = LoadOptionsFile<sim::CategoryCatalogOptions>("configs/categories.yaml", "catalog");
  options.furniture_catalogs = InstalledFurnitureCatalogs();
  return options;
}

sim::EpisodeOptions SmallHomesEpisodeOptions() {
  sim::EpisodeOptions options = sim::LoadEpisodeOptions("configs/sim.yaml", "small", "realistic");
  options.environment.door_frames = true;
  options.environment.skirting = true;
  options.environment.home_materials = true;
  return options;
}

}  // namespace smnet::testing
