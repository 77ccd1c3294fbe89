// The Sweet Home 3D furniture catalogues that Debian's sweethome3d-furniture installs, for the tests that
// furnish episodes with real models; scripts/install-deps.sh installs the package.
#pragma once

#include <string>
#include <vector>

namespace smnet::testing {

// Directory of the five catalogues.
inline constexpr const char* kFurnitureDir = "/usr/share/sweethome3d/furniture";

// Paths of the five catalogues (BlendSwap-CC-0, BlendSwap-CC-BY, KatorLegaz, Reallusion, Scopia) that
// exist, in that order.
std::vector<std::string> InstalledFurnitureCatalogs();

}  // namespace smnet::testing

// Skips the current test, naming the package, unless all five catalogues are installed.
#define SMNET_SKIP_WITHOUT_FURNITURE_CATALOGS()                                                           \
  if (::smnet::testing::InstalledFurnitureCatalogs().size() != 5) {                                     \
    GTEST_SKIP() << "Debian package sweethome3d-furniture is not installed ("                          \
                 << ::smnet::testing::kFurnitureDir << "/*.sh3f); scripts/install-deps.sh installs it"; \
  }
