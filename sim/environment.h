// Procedural indoor environments: rooms joined by doorways, walls, floor, optional ceiling, static
// furniture (some with support surfaces) and clutter, procedural or catalogue models by room kind,
// with door frames and skirting. Environments may also come from a mesh file.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/box3.h"
#include "sim/assets.h"
#include "sim/mesh.h"

namespace smnet {
class OptionsNode;
}

namespace smnet::sim {

struct EnvironmentOptions {
  // Floor area of the whole environment, sampled uniformly in [min_area_m2, max_area_m2].
  double min_area_m2 = 60.0;
  double max_area_m2 = 120.0;
  int min_rooms = 3;
  int max_rooms = 5;
  double wall_thickness = 0.12;
  double wall_height = 2.6;
  double door_width = 1.1;
  bool ceiling = true;
  // Static furniture pieces per 10 m^2 of floor, and clutter items per room.
  double furniture_per_10m2 = 1.2;
  int clutter_per_room = 4;
  // With furniture catalogues (GenerateEnvironment given an AssetLibrary with furniture_catalogs), the share
  // of static pieces, and of clutter items, that are catalogue models of the episode's split, of the roles
  // the room's kind holds (living room, kitchen, bedroom, bathroom, study); the rest stay procedural, as
  // everything does with 0 or without catalogues.
  double catalog_furniture_fraction = 1.0;
  double catalog_clutter_fraction = 0.5;
  // Door frames: casings 7 cm wide and 1.5 cm deep around each doorway on both wall faces (off until the
  // registration's ambiguity on them is understood: configs/sim.yaml).
  bool door_frames = false;
  // Skirting boards 9 cm high and 1.2 cm deep along the foot of every wall, their own colour.
  bool skirting = true;
  // Floors, walls and ceilings by room kind: tiles in kitchens and bathrooms, wood, carpet or tiles
  // elsewhere, paint, plaster or wallpaper on walls, tinted plaster ceilings. False keeps the plain mix.
  bool home_materials = true;
  void Check() const;
};
void ReadOptions(const OptionsNode& node, EnvironmentOptions* options);

// A horizontal support surface objects may be placed on (the paper's annotated receptacles).
struct Receptacle {
  // The usable surface: its top face (ZMax) is where objects rest.
  Box3 surface;
  std::string kind;
};

struct Environment {
  // Walls, floor, ceiling, furniture and clutter; every instance has object_uid -1.
  Scene scene;
  std::vector<Receptacle> receptacles;
  // Floor rectangles of the rooms inside their walls (z from 0 to wall height); a loaded mesh has
  // one box over its bounds from floor to ceiling.
  std::vector<Box3> rooms;
  // Bounding boxes of the static furniture pieces and of the clutter items (clutter on a receptacle
  // stands on its surface), world frame; empty for a loaded mesh.
  std::vector<Box3> furniture;
  std::vector<Box3> clutter;
  // Per furniture box its kind (a procedural piece's kind, or a catalogue role) and source ("procedural" or the
  // catalogue model's ModelKey()); per clutter box its source.
  std::vector<std::string> furniture_kinds;
  std::vector<std::string> furniture_sources;
  std::vector<std::string> clutter_sources;
  // Per room its kind: "living", "kitchen", "bedroom", "bathroom" or "study"; empty for a loaded mesh.
  std::vector<std::string> room_kinds;
  // The doorways: the gap through the wall (and through the door casings' depth with door frames), from
  // the floor to the lintel; empty for a loaded mesh.
  std::vector<Box3> doors;
  // Height of the floor the agent walks on, metres.
  double floor_z = 0.0;
  // Height of the ceiling (or of the walls when there is none), metres.
  double ceiling_z = 2.6;
  double floor_area_m2 = 0.0;
  uint32_t seed = 0;
};

// A new environment with procedural furniture and clutter; deterministic in (options, seed). Every room
// is reachable from every other.
Environment GenerateEnvironment(const EnvironmentOptions& options, uint32_t seed);
// The same, furnished also with the static-furniture models of `assets` in `split` where it has furniture
// catalogues (see EnvironmentOptions::catalog_furniture_fraction); deterministic in (options, seed, the
// catalogues, split). Throws InputError when a catalogue model cannot be loaded.
Environment GenerateEnvironment(const EnvironmentOptions& options, uint32_t seed, const AssetLibrary& assets,
                                Split split);

// An environment from a mesh file (OBJ, PLY, glTF via Assimp), `up_axis` "y" or "z", scaled by
// `scale`; its floor is the lowest large horizontal surface. Receptacles are not annotated: the
// navigation map finds support surfaces from the geometry.
Environment LoadEnvironment(const std::string& path, const std::string& up_axis, double scale);

}  // namespace smnet::sim
