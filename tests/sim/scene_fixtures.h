// Small hand-built scenes shared by the sim tests, so they do not depend on the procedural generator.
#pragma once

#include <memory>

#include <Eigen/Core>

#include "sim/environment.h"
#include "sim/mesh.h"

namespace smnet::sim::fixtures {

// Appends an axis-aligned box of full extents `size` centred at `center` (world, metres) as one instance.
inline void AddBoxInstance(Scene* scene, const Eigen::Vector3d& center, const Eigen::Vector3d& size,
                           bool is_ceiling = false) {
  auto mesh = std::make_shared<TriangleMesh>();
  AddBox(mesh.get(), size.cast<float>(), mesh->AddMaterial(Material()));
  SceneInstance instance;
  instance.mesh = mesh;
  instance.world_from_mesh = Yaw3d(0.0, center);
  instance.is_ceiling = is_ceiling;
  scene->instances.push_back(instance);
}

// A floor slab with its top at z = 0 over [0, sx] x [0, sy] and four walls 0.1 m thick and 2.5 m
// high just outside it; with `ceiling`, also a ceiling slab much larger than the room.
inline Environment WalledRoom(double sx, double sy, bool ceiling) {
  Environment environment;
  Scene& scene = environment.scene;
  AddBoxInstance(&scene, {0.5 * sx, 0.5 * sy, -0.05}, {sx, sy, 0.1});
  AddBoxInstance(&scene, {-0.05, 0.5 * sy, 1.25}, {0.1, sy + 0.2, 2.5});
  AddBoxInstance(&scene, {sx + 0.05, 0.5 * sy, 1.25}, {0.1, sy + 0.2, 2.5});
  AddBoxInstance(&scene, {0.5 * sx, -0.05, 1.25}, {sx, 0.1, 2.5});
  AddBoxInstance(&scene, {0.5 * sx, sy + 0.05, 1.25}, {sx, 0.1, 2.5});
  if (ceiling) AddBoxInstance(&scene, {0.5 * sx, 0.5 * sy, 2.55}, {sx + 20.0, sy + 20.0, 0.1}, /*is_ceiling=*/true);
  environment.floor_z = 0.0;
  environment.ceiling_z = 2.5;
  environment.floor_area_m2 = sx * sy;
  return environment;
}

}  // namespace smnet::sim::fixtures
