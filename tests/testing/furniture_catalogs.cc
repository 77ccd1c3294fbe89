#include "tests/testing/furniture_catalogs.h"

#include <filesystem>

namespace smnet::testing {

std::vector<std::string> InstalledFurnitureCatalogs() {
  std::vector<std::string> paths;
  for (const char* name : {"BlendSwap-CC-0", "BlendSwap-CC-BY", "KatorLegaz", "Reallusion", "Scopia"}) {
    const std::string path = std::string(kFurnitureDir) + "/" + name + ".sh3f";
    if (std::filesystem::exists(path)) paths.push_back(path);
  }
  return paths;
}

}  // namespace smnet::testing
