#include "sim/environment.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <numeric>
#include <random>
#include <sstream>

#include <Eigen/Geometry>

#include "common/error.h"
#include "common/options.h"
#include "sim/mesh_io.h"
#include "sim/sampling.h"

namespace smnet::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Least interior side of a room, metres.
constexpr double kMinRoomSide = 2.5;
// Doorways are open from the floor to this height; a lintel closes the wall above.
constexpr double kDoorHeight = 2.1;
// Depth of the zone kept free of furniture on both sides of a doorway, and its margin along the wall, metres.
constexpr double kDoorKeepFree = 1.2;
constexpr double kDoorSideMargin = 0.1;
constexpr double kFloorThickness = 0.05;
constexpr double kCeilingThickness = 0.05;
// Furniture tops in this height range are receptacles, metres.
constexpr double kMinReceptacleHeight = 0.4;
constexpr double kMaxReceptacleHeight = 1.1;
// Gap between furniture pieces and from walls, and the clearance around free-standing tables, metres.
constexpr double kFurnitureGap = 0.05;
constexpr double kWallGap = 0.02;
constexpr double kTableClearance = 0.8;
constexpr double kEps = 1e-6;
// Skirting boards and door casings (the frames on both wall faces around a doorway), metres.
constexpr double kSkirtingHeight = 0.09;
constexpr double kSkirtingDepth = 0.012;
constexpr double kCasingWidth = 0.07;
constexpr double kCasingDepth = 0.015;
// Catalogue tops narrower than this hold no clutter, metres.
constexpr double kMinTopSide = 0.2;

using V = Eigen::Vector3d;


// An axis-aligned rectangle in the floor plane, metres.
struct Rect {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  double Width() const { return x1 - x0; }
  double Height() const { return y1 - y0; }
  double Area() const { return Width() * Height(); }
  Rect Grown(double d) const { return Rect{x0 - d, y0 - d, x1 + d, y1 + d}; }
  bool Overlaps(const Rect& o) const { return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1; }
  bool Contains(const Rect& o) const {
    return o.x0 >= x0 - kEps && o.x1 <= x1 + kEps && o.y0 >= y0 - kEps && o.y1 <= y1 + kEps;
  }
};

Rect RectAround(double cx, double cy, double hx, double hy) { return Rect{cx - hx, cy - hy, cx + hx, cy + hy}; }

Material MakeMaterial(const Rgb& base, const Rgb& accent, Pattern pattern, double period) {
  Material material;
  material.base = base;
  material.accent = accent;
  material.pattern = pattern;
  material.period = static_cast<float>(period);
  return material;
}

// Wood: warm browns with grain stripes (or plain).
Material Wood(Rng& rng) {
  const double h = Uniform(rng, 18, 40), s = Uniform(rng, 0.35, 0.7), v = Uniform(rng, 0.3, 0.8);
  return MakeMaterial(Hsv(h, s, v), Hsv(h, s, v * Uniform(rng, 0.6, 0.85)),
                      Chance(rng, 0.7) ? Pattern::kStripes : Pattern::kSolid, Uniform(rng, 0.03, 0.12));
}

// Painted or laminated surfaces: any hue, mostly light, mostly plain.
Material Painted(Rng& rng) {
  const double h = Uniform(rng, 0, 360), s = Uniform(rng, 0.0, 0.5), v = Uniform(rng, 0.35, 0.95);
  return MakeMaterial(Hsv(h, s, v), Hsv(h, s, v * 0.8), Chance(rng, 0.8) ? Pattern::kSolid : Pattern::kNoise,
                      Uniform(rng, 0.05, 0.2));
}

// Stone worktops: grey or tinted noise.
Material Stone(Rng& rng) {
  const double h = Uniform(rng, 0, 360), s = Uniform(rng, 0.0, 0.2), v = Uniform(rng, 0.3, 0.9);
  return MakeMaterial(Hsv(h, s, v), Hsv(h, s, v * Uniform(rng, 0.6, 0.9)), Pattern::kNoise, Uniform(rng, 0.01, 0.05));
}

Material Metal(Rng& rng) {
  const double v = Uniform(rng, 0.4, 0.9);
  return MakeMaterial(Hsv(0, 0, v), Hsv(0, 0, v), Pattern::kSolid, 0.1);
}

// A room's floor: wood stripes, checker tiles or carpet noise.
Material FloorMaterial(Rng& rng) {
  switch (UniformInt(rng, 0, 2)) {
    case 0: {
      const double h = Uniform(rng, 18, 40), s = Uniform(rng, 0.35, 0.7), v = Uniform(rng, 0.3, 0.75);
      return MakeMaterial(Hsv(h, s, v), Hsv(h, s, v * Uniform(rng, 0.65, 0.85)), Pattern::kStripes, Uniform(rng, 0.08, 0.2));
    }
    case 1: {
      const double h = Uniform(rng, 0, 360), s = Uniform(rng, 0.0, 0.35), v = Uniform(rng, 0.6, 0.95);
      const Rgb accent =
          Chance(rng, 0.5) ? Hsv(h, s, v * Uniform(rng, 0.5, 0.8)) : Hsv(Uniform(rng, 0, 360), Uniform(rng, 0, 0.5), Uniform(rng, 0.2, 0.9));
      return MakeMaterial(Hsv(h, s, v), accent, Pattern::kChecker, Uniform(rng, 0.3, 0.6));
    }
    default: {
      const double h = Uniform(rng, 0, 360), s = Uniform(rng, 0.2, 0.6), v = Uniform(rng, 0.3, 0.7);
      return MakeMaterial(Hsv(h, s, v), Hsv(h + Uniform(rng, -20, 20), s, v * Uniform(rng, 0.6, 0.85)), Pattern::kNoise,
                          Uniform(rng, 0.03, 0.1));
    }
  }
}

// A room's walls: light colours, plain, plaster noise or wallpaper stripes.
Material WallMaterial(Rng& rng) {
  const double h = Uniform(rng, 0, 360), s = Uniform(rng, 0.03, 0.35), v = Uniform(rng, 0.65, 0.97);
  const int kind = UniformInt(rng, 0, 5);
  const Pattern pattern = kind < 4 ? Pattern::kSolid : kind == 4 ? Pattern::kNoise : Pattern::kStripes;
  return MakeMaterial(Hsv(h, s, v), Hsv(h + Uniform(rng, -30, 30), s + 0.1, v * Uniform(rng, 0.8, 0.92)), pattern,
                      Uniform(rng, 0.1, 0.3));
}

// Kinds of rooms, by interior area: the largest is the living room, the next the kitchen, the smallest
// the bathroom (the two smallest from 6 rooms on), the others bedrooms with every third a study.
std::vector<std::string> RoomKinds(const std::vector<double>& areas) {
  const int n = static_cast<int>(areas.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return areas[a] > areas[b]; });
  const int bathrooms = n >= 6 ? 2 : n >= 3 ? 1 : 0;
  std::vector<std::string> kinds(n);
  for (int rank = 0; rank < n; ++rank) {
    const int other = rank - 2;
    kinds[order[rank]] = rank == 0                ? "living"
                         : rank == 1              ? "kitchen"
                         : rank >= n - bathrooms  ? "bathroom"
                         : other % 3 == 2         ? "study"
                                                  : "bedroom";
  }
  return kinds;
}

// The catalogue roles a room of `kind` is furnished with, and their weights.
const std::vector<std::pair<std::string, double>>& RolesOf(const std::string& kind) {
  static const std::map<std::string, std::vector<std::pair<std::string, double>>> roles = {
      {"living", {{"tv", 1}, {"shelf", 2}, {"table", 2}, {"lamp", 1.5}, {"cabinet", 1.5}, {"piano", 0.5},
                  {"fireplace", 0.5}, {"radiator", 0.5}, {"stool", 0.5}}},
      {"kitchen", {{"cabinet", 3}, {"appliance", 3}, {"sink", 1.5}, {"table", 1.5}, {"stool", 0.5}}},
      {"bedroom", {{"wardrobe", 2}, {"cabinet", 2}, {"lamp", 1}, {"desk", 1}, {"shelf", 1}, {"radiator", 0.5}}},
      {"bathroom", {{"sink", 2}, {"bath", 1.5}, {"cabinet", 1}, {"radiator", 0.5}}},
      {"study", {{"desk", 2}, {"shelf", 2}, {"cabinet", 1}, {"lamp", 1}, {"sports", 1}, {"stool", 0.5}}}};
  return roles.at(kind);
}

// A home floor: tiles in kitchens and bathrooms; wood planks, carpet or large tiles elsewhere.
Material HomeFloorMaterial(Rng& rng, const std::string& kind) {
  const bool wet = kind == "kitchen" || kind == "bathroom";
  const double pick = Uniform(rng, 0.0, 1.0);
  if (wet || pick < 0.15) {
    const double h = Uniform(rng, 0, 360), s = Uniform(rng, 0.0, 0.3), v = Uniform(rng, 0.45, 0.95);
    const Rgb accent = Chance(rng, 0.7) ? Hsv(h, s, v * Uniform(rng, 0.75, 0.92))
                                        : Hsv(Uniform(rng, 0, 360), Uniform(rng, 0.0, 0.4), Uniform(rng, 0.2, 0.8));
    return MakeMaterial(Hsv(h, s, v), accent, Pattern::kChecker, Uniform(rng, wet ? 0.15 : 0.4, wet ? 0.45 : 0.8));
  }
  if (pick < 0.75) {
    // Oak, walnut, cherry or grey-washed planks.
    const double h = Uniform(rng, 15, 45), s = Uniform(rng, Chance(rng, 0.2) ? 0.05 : 0.3, 0.7),
                 v = Uniform(rng, 0.25, 0.85);
    return MakeMaterial(Hsv(h, s, v), Hsv(h, s, v * Uniform(rng, 0.6, 0.88)), Pattern::kStripes, Uniform(rng, 0.1, 0.25));
  }
  const double h = Uniform(rng, 0, 360), s = Uniform(rng, 0.05, 0.45), v = Uniform(rng, 0.25, 0.75);
  return MakeMaterial(Hsv(h, s, v), Hsv(h, s, v * Uniform(rng, 0.7, 0.9)), Pattern::kNoise, Uniform(rng, 0.02, 0.06));
}

// Home walls: tiles in some kitchens and bathrooms; paint (mostly light, sometimes a deep accent hue),
// plaster or wallpaper stripes elsewhere.
Material HomeWallMaterial(Rng& rng, const std::string& kind) {
  const bool wet = kind == "kitchen" || kind == "bathroom";
  const double h = Uniform(rng, 0, 360), pick = Uniform(rng, 0.0, 1.0);
  if (wet && pick < 0.5) {
    const double s = Uniform(rng, 0.0, 0.25), v = Uniform(rng, 0.7, 0.97);
    return MakeMaterial(Hsv(h, s, v), Hsv(h, s, v * Uniform(rng, 0.82, 0.94)), Pattern::kChecker, Uniform(rng, 0.1, 0.3));
  }
  const bool deep = Chance(rng, 0.15);
  const double s = deep ? Uniform(rng, 0.25, 0.55) : Uniform(rng, 0.0, 0.2);
  const double v = deep ? Uniform(rng, 0.5, 0.8) : Uniform(rng, 0.75, 0.97);
  if (pick < 0.65) return MakeMaterial(Hsv(h, s, v), Hsv(h, s, v), Pattern::kSolid, 0.1);
  if (pick < 0.85) return MakeMaterial(Hsv(h, s, v), Hsv(h, s, v * 0.9), Pattern::kNoise, Uniform(rng, 0.03, 0.1));
  return MakeMaterial(Hsv(h, s, v), Hsv(h + Uniform(rng, -40, 40), s + 0.15, v * Uniform(rng, 0.75, 0.9)),
                      Pattern::kStripes, Uniform(rng, 0.04, 0.2));
}

// A home ceiling: white or faintly tinted plaster.
Material HomeCeilingMaterial(Rng& rng) {
  const double h = Uniform(rng, 20, 60), s = Uniform(rng, 0.0, 0.08), v = Uniform(rng, 0.82, 0.98);
  return MakeMaterial(Hsv(h, s, v), Hsv(h, s, v * 0.95), Pattern::kNoise, Uniform(rng, 0.03, 0.08));
}

// Skirting and door casings: white paint mostly, else wood or grey.
Material TrimMaterial(Rng& rng) {
  const double pick = Uniform(rng, 0.0, 1.0);
  if (pick < 0.6) {
    const double v = Uniform(rng, 0.85, 0.98);
    return MakeMaterial(Hsv(40, 0.03, v), Hsv(40, 0.03, v), Pattern::kSolid, 0.1);
  }
  if (pick < 0.85) return Wood(rng);
  const double v = Uniform(rng, 0.2, 0.6);
  return MakeMaterial(Hsv(0, 0, v), Hsv(0, 0, v), Pattern::kSolid, 0.1);
}

// Adds an axis-aligned box spanning [lo, hi] (metres) in the mesh frame.
void AddSpan(TriangleMesh* mesh, const V& lo, const V& hi, uint16_t material) {
  AddBox(mesh, (hi - lo).cast<float>(), material, Rigid3d(Eigen::Quaterniond::Identity(), 0.5 * (lo + hi)));
}

void AddBoxAt(TriangleMesh* mesh, const V& size, uint16_t material, const V& center) {
  AddBox(mesh, size.cast<float>(), material, Rigid3d(Eigen::Quaterniond::Identity(), center));
}

// ---- Room layout ----

double MinCell(const EnvironmentOptions& options) { return kMinRoomSide + options.wall_thickness; }
double DoorMargin(const EnvironmentOptions& options) { return options.wall_thickness / 2 + 0.15; }

// Rooms of side >= m that fit side by side along `length`.
int Fit(double length, double m) { return static_cast<int>(std::floor(length / m + 1e-9)); }
int Capacity(double w, double h, double m) { return Fit(w, m) * Fit(h, m); }

// The footprint (width >= height) of `area` m^2 with aspect ratio `aspect`.
void Footprint(double area, double aspect, double* w, double* h) {
  *w = std::sqrt(area * aspect);
  *h = area / *w;
}

// Most rooms a footprint of `area` holds as a grid over the aspects in [1, 2], and the aspect that does.
int MaxRoomsFitting(double area, double m, double* best_aspect) {
  int best = 0;
  for (int i = 0; i <= 100; ++i) {
    const double aspect = 1.0 + i / 100.0;
    double w, h;
    Footprint(area, aspect, &w, &h);
    const int c = Capacity(w, h, m);
    if (c > best) {
      best = c;
      if (best_aspect) *best_aspect = aspect;
    }
  }
  return best;
}

// Splits `r` recursively (guillotine cuts) into `k` cells with sides >= m; requires Capacity(r) >= k.
void Partition(const Rect& r, int k, double m, Rng& rng, std::vector<Rect>* cells) {
  if (k == 1) {
    cells->push_back(r);
    return;
  }
  // Mostly cut across the longer side, so rooms stay compact.
  const bool cut_x_first = (r.Width() >= r.Height()) != Chance(rng, 0.15);
  const double fraction = Uniform(rng, 0.35, 0.65), jitter = Uniform(rng, -0.1, 0.1);
  for (int pass = 0; pass < 2; ++pass) {
    const bool cut_x = (pass == 0) == cut_x_first;
    const double length = cut_x ? r.Width() : r.Height(), across = cut_x ? r.Height() : r.Width();
    const int per_strip = Fit(across, m);
    if (per_strip < 1) continue;
    const int target = std::clamp(static_cast<int>(std::lround(k * fraction)), 1, k - 1);
    std::vector<int> counts(k - 1);
    std::iota(counts.begin(), counts.end(), 1);
    std::stable_sort(counts.begin(), counts.end(),
                     [&](int a, int b) { return std::abs(a - target) < std::abs(b - target); });
    for (int k1 : counts) {
      // Each side must hold its rooms as a grid: enough whole strips of width m.
      const double lo = m * std::ceil(k1 / static_cast<double>(per_strip));
      const double hi = length - m * std::ceil((k - k1) / static_cast<double>(per_strip));
      if (lo > hi) continue;
      const double cut = std::clamp(length * (static_cast<double>(k1) / k + jitter), lo, hi);
      Rect a = r, b = r;
      if (cut_x) {
        a.x1 = b.x0 = r.x0 + cut;
      } else {
        a.y1 = b.y0 = r.y0 + cut;
      }
      Partition(a, k1, m, rng, cells);
      Partition(b, k - k1, m, rng, cells);
      return;
    }
  }
  SMNET_CHECK_MSG(false, "room partition found no cut although the rectangle holds the rooms");
}

struct Door {
  int room_a = 0;
  int room_b = 0;
  // True when the wall runs along y (constant x = line).
  bool along_y = false;
  double line = 0.0;
  // Centre of the opening along the wall.
  double center = 0.0;
};

struct Layout {
  double width = 0.0;
  double height = 0.0;
  std::vector<Rect> cells;
  std::vector<Door> doors;
};

// Interior of a cell: walls take half their thickness from each side shared with another room; the
// outer walls stand outside the footprint.
Rect Interior(const Rect& cell, const Rect& outer, double t) {
  Rect in = cell;
  if (cell.x0 > outer.x0 + kEps) in.x0 += t / 2;
  if (cell.y0 > outer.y0 + kEps) in.y0 += t / 2;
  if (cell.x1 < outer.x1 - kEps) in.x1 -= t / 2;
  if (cell.y1 < outer.y1 - kEps) in.y1 -= t / 2;
  return in;
}

int FindRoot(std::vector<int>* parent, int i) {
  while ((*parent)[i] != i) i = (*parent)[i] = (*parent)[(*parent)[i]];
  return i;
}

// Rooms and doorways: a random partition scaled so the room interiors sum to `area`, a random
// spanning tree of doors between adjacent rooms plus some extra doors. Returns false when the
// rooms that share enough wall for a door are not all connected.
bool TryLayout(const EnvironmentOptions& options, double area, double aspect, int rooms, Rng& rng, Layout* layout) {
  const double t = options.wall_thickness, m = MinCell(options);
  double w, h;
  Footprint(area, aspect, &w, &h);
  layout->cells.clear();
  layout->doors.clear();
  Partition(Rect{0, 0, w, h}, rooms, m, rng, &layout->cells);
  layout->width = w;
  layout->height = h;
  // Interior area at scale s is P s^2 - Q s + R; solve for `area` so the sampled area is the floor area.
  double p = 0, q = 0, r = 0;
  for (const Rect& cell : layout->cells) {
    const Rect in = Interior(cell, Rect{0, 0, w, h}, t);
    const double a = cell.Width() - in.Width(), b = cell.Height() - in.Height();
    p += cell.Area();
    q += a * cell.Height() + b * cell.Width();
    r += a * b;
  }
  const double s = (q + std::sqrt(q * q - 4 * p * (r - area))) / (2 * p);
  for (Rect& cell : layout->cells) cell = Rect{cell.x0 * s, cell.y0 * s, cell.x1 * s, cell.y1 * s};
  layout->width *= s;
  layout->height *= s;

  const double need = options.door_width + 2 * DoorMargin(options);
  std::vector<Door> candidates;
  std::vector<std::pair<double, double>> spans;
  const int n = static_cast<int>(layout->cells.size());
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const Rect &a = layout->cells[i], &b = layout->cells[j];
      for (int along_y = 0; along_y < 2; ++along_y) {
        const double a_lo = along_y ? a.x0 : a.y0, a_hi = along_y ? a.x1 : a.y1;
        const double b_lo = along_y ? b.x0 : b.y0, b_hi = along_y ? b.x1 : b.y1;
        double line;
        if (std::abs(a_hi - b_lo) < kEps) {
          line = a_hi;
        } else if (std::abs(b_hi - a_lo) < kEps) {
          line = b_hi;
        } else {
          continue;
        }
        const double lo = along_y ? std::max(a.y0, b.y0) : std::max(a.x0, b.x0);
        const double hi = along_y ? std::min(a.y1, b.y1) : std::min(a.x1, b.x1);
        if (hi - lo < need) continue;
        candidates.push_back(Door{i, j, along_y == 1, line, 0.0});
        spans.emplace_back(lo, hi);
      }
    }
  }
  std::vector<int> order(candidates.size());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  int components = n;
  for (int c : order) {
    const int ra = FindRoot(&parent, candidates[c].room_a), rb = FindRoot(&parent, candidates[c].room_b);
    const bool tree_edge = ra != rb;
    if (tree_edge) {
      parent[ra] = rb;
      --components;
    }
    if (tree_edge || Chance(rng, 0.25)) {
      Door door = candidates[c];
      const double half = options.door_width / 2 + DoorMargin(options);
      door.center = Uniform(rng, spans[c].first + half, spans[c].second - half);
      layout->doors.push_back(door);
    }
  }
  return components == 1;
}

// Walls of one room on one side of its cell, with openings for its doors and lintels above them.
// `along_y` walls stand at constant x = line; the wall occupies [t0, t1] across and [s0, s1] along.
void AddWallSide(TriangleMesh* mesh, uint16_t material, bool along_y, double t0, double t1, double s0, double s1,
                 std::vector<double> door_centers, const EnvironmentOptions& options) {
  std::sort(door_centers.begin(), door_centers.end());
  auto span = [&](double a0, double a1, double z0, double z1) {
    if (a1 - a0 < kEps || z1 - z0 < kEps) return;
    if (along_y) {
      AddSpan(mesh, V(t0, a0, z0), V(t1, a1, z1), material);
    } else {
      AddSpan(mesh, V(a0, t0, z0), V(a1, t1, z1), material);
    }
  };
  double start = s0;
  for (double c : door_centers) {
    const double g0 = c - options.door_width / 2, g1 = c + options.door_width / 2;
    span(start, g0, 0.0, options.wall_height);
    span(g0, g1, kDoorHeight, options.wall_height);
    start = g1;
  }
  span(start, s1, 0.0, options.wall_height);
}

// ---- Furniture ----

struct Piece {
  std::string kind;
  TriangleMesh mesh;
  // Full extents: width along the wall (x), depth (y, back at +y), height; the mesh fills
  // [-w/2, w/2] x [-d/2, d/2] x [0, h].
  V size = V::Ones();
  // Thickness of the top board when the top is a receptacle, 0 otherwise.
  double top_thickness = 0.0;
};

void AddLegs(TriangleMesh* mesh, uint16_t material, double w, double d, double leg_h, double leg, bool round,
             double inset) {
  for (int sx : {-1, 1}) {
    for (int sy : {-1, 1}) {
      const double x = sx * (w / 2 - inset - leg / 2), y = sy * (d / 2 - inset - leg / 2);
      if (round) {
        AddCylinder(mesh, static_cast<float>(leg / 2), static_cast<float>(leg / 2), static_cast<float>(leg_h), 12,
                    material, Rigid3d(Eigen::Quaterniond::Identity(), V(x, y, 0)));
      } else {
        AddBoxAt(mesh, V(leg, leg, leg_h), material, V(x, y, leg_h / 2));
      }
    }
  }
}

Piece MakeTable(Rng& rng) {
  Piece p;
  p.kind = "table";
  const double w = Uniform(rng, 0.8, 1.8), d = Uniform(rng, 0.6, 1.0), h = Uniform(rng, 0.72, 0.78), tt = Uniform(rng, 0.03, 0.05);
  const uint16_t top = p.mesh.AddMaterial(Chance(rng, 0.7) ? Wood(rng) : Painted(rng));
  const uint16_t legs = Chance(rng, 0.5) ? top : p.mesh.AddMaterial(Chance(rng, 0.5) ? Metal(rng) : Wood(rng));
  AddBoxAt(&p.mesh, V(w, d, tt), top, V(0, 0, h - tt / 2));
  const double leg = Uniform(rng, 0.04, 0.07), inset = Uniform(rng, 0.02, 0.08);
  AddLegs(&p.mesh, legs, w, d, h - tt, leg, Chance(rng, 0.4), inset);
  if (Chance(rng, 0.5)) {
    for (int sy : {-1, 1})
      AddBoxAt(&p.mesh, V(w - 2 * inset - 2 * leg, 0.02, 0.08), legs,
               V(0, sy * (d / 2 - inset - leg / 2), h - tt - 0.04));
  }
  p.size = V(w, d, h);
  p.top_thickness = tt;
  return p;
}

Piece MakeCounter(Rng& rng) {
  Piece p;
  p.kind = "counter";
  const double w = Uniform(rng, 1.2, 2.6), d = Uniform(rng, 0.58, 0.65), h = Uniform(rng, 0.88, 0.94), tt = 0.03, plinth = 0.1;
  const uint16_t body = p.mesh.AddMaterial(Chance(rng, 0.4) ? Wood(rng) : Painted(rng));
  const uint16_t front = p.mesh.AddMaterial(Chance(rng, 0.5) ? Wood(rng) : Painted(rng));
  const uint16_t top = p.mesh.AddMaterial(Stone(rng));
  const uint16_t metal = p.mesh.AddMaterial(Metal(rng));
  AddBoxAt(&p.mesh, V(w, d - 0.1, plinth), body, V(0, 0.05, plinth / 2));
  const double body_h = h - tt - plinth;
  AddBoxAt(&p.mesh, V(w, d - 0.03, body_h), body, V(0, 0.015, plinth + body_h / 2));
  const int doors = std::max(1, static_cast<int>(std::lround(w / 0.5)));
  const double dw = w / doors;
  for (int i = 0; i < doors; ++i) {
    const double x = -w / 2 + dw * (i + 0.5);
    AddBoxAt(&p.mesh, V(dw - 0.01, 0.01, body_h - 0.04), front, V(x, -d / 2 + 0.025, plinth + body_h / 2));
    AddBoxAt(&p.mesh, V(0.1, 0.015, 0.015), metal, V(x, -d / 2 + 0.0125, plinth + body_h - 0.08));
  }
  AddBoxAt(&p.mesh, V(w, d, tt), top, V(0, 0, h - tt / 2));
  p.size = V(w, d, h);
  p.top_thickness = tt;
  return p;
}

Piece MakeShelf(Rng& rng, double wall_height) {
  Piece p;
  p.kind = "shelf";
  const double w = Uniform(rng, 0.6, 1.2), d = Uniform(rng, 0.28, 0.4), panel = 0.02, board = 0.02;
  const double h = Chance(rng, 0.5) ? Uniform(rng, 0.6, 1.05) : std::min(Uniform(rng, 1.5, 2.0), wall_height - 0.2);
  const uint16_t wood = p.mesh.AddMaterial(Chance(rng, 0.7) ? Wood(rng) : Painted(rng));
  for (int sx : {-1, 1})
    AddBoxAt(&p.mesh, V(panel, d, h - board), wood, V(sx * (w / 2 - panel / 2), 0, (h - board) / 2));
  AddBoxAt(&p.mesh, V(w - 2 * panel, 0.01, h - board), wood, V(0, d / 2 - 0.005, (h - board) / 2));
  const int levels = std::max(2, static_cast<int>(std::lround(h / 0.35)));
  const double pitch = (h - board) / levels;
  for (int i = 0; i < levels; ++i) {
    const double z = i * pitch;
    AddBoxAt(&p.mesh, V(w - 2 * panel, d - 0.01, board), wood, V(0, -0.005, z + board / 2));
    // A row of books on some boards.
    if (!Chance(rng, 0.6)) continue;
    double x = -w / 2 + panel + 0.01;
    const double room = pitch - board - 0.02;
    while (room > 0.1) {
      const double bt = Uniform(rng, 0.02, 0.05), bh = std::min(Uniform(rng, 0.15, 0.28), room);
      if (x + bt > w / 2 - panel - 0.01 || Chance(rng, 0.1)) break;
      const double v = Uniform(rng, 0.2, 0.8);
      const uint16_t book = p.mesh.AddMaterial(
          MakeMaterial(Hsv(Uniform(rng, 0, 360), Uniform(rng, 0.3, 0.9), v), Hsv(0, 0, v), Pattern::kSolid, 0.1));
      AddBoxAt(&p.mesh, V(bt, d * 0.7, bh), book, V(x + bt / 2, -0.005, z + board + bh / 2));
      x += bt + 0.002;
    }
  }
  AddBoxAt(&p.mesh, V(w, d, board), wood, V(0, 0, h - board / 2));
  p.size = V(w, d, h);
  p.top_thickness = h <= kMaxReceptacleHeight ? board : 0.0;
  return p;
}

Piece MakeCabinet(Rng& rng) {
  Piece p;
  p.kind = "cabinet";
  const double w = Uniform(rng, 0.5, 1.2), d = Uniform(rng, 0.4, 0.6), h = Uniform(rng, 0.6, 1.0), tt = 0.025, foot = 0.06;
  const uint16_t body = p.mesh.AddMaterial(Chance(rng, 0.6) ? Wood(rng) : Painted(rng));
  const uint16_t front = Chance(rng, 0.5) ? body : p.mesh.AddMaterial(Painted(rng));
  const uint16_t metal = p.mesh.AddMaterial(Metal(rng));
  AddLegs(&p.mesh, body, w, d - 0.02, foot, 0.04, Chance(rng, 0.5), 0.03);
  const double body_h = h - tt - foot;
  AddBoxAt(&p.mesh, V(w, d - 0.02, body_h), body, V(0, 0.01, foot + body_h / 2));
  const bool drawers = Chance(rng, 0.5);
  const int panels = drawers ? UniformInt(rng, 2, 4) : (w > 0.8 ? 2 : 1);
  for (int i = 0; i < panels; ++i) {
    if (drawers) {
      const double ph = body_h / panels, z = foot + ph * (i + 0.5);
      AddBoxAt(&p.mesh, V(w - 0.02, 0.01, ph - 0.01), front, V(0, -d / 2 + 0.015, z));
      AddBoxAt(&p.mesh, V(0.12, 0.01, 0.015), metal, V(0, -d / 2 + 0.005, z));
    } else {
      const double pw = w / panels, x = -w / 2 + pw * (i + 0.5);
      AddBoxAt(&p.mesh, V(pw - 0.01, 0.01, body_h - 0.02), front, V(x, -d / 2 + 0.015, foot + body_h / 2));
      AddBoxAt(&p.mesh, V(0.015, 0.01, 0.1), metal,
               V(x + (i % 2 ? -1 : 1) * (pw / 2 - 0.05), -d / 2 + 0.005, foot + body_h * 0.7));
    }
  }
  AddBoxAt(&p.mesh, V(w, d, tt), body, V(0, 0, h - tt / 2));
  p.size = V(w, d, h);
  p.top_thickness = tt;
  return p;
}

Piece MakeDesk(Rng& rng) {
  Piece p;
  p.kind = "desk";
  const double w = Uniform(rng, 1.0, 1.6), d = Uniform(rng, 0.6, 0.8), h = Uniform(rng, 0.72, 0.77), tt = 0.03;
  const uint16_t top = p.mesh.AddMaterial(Chance(rng, 0.6) ? Wood(rng) : Painted(rng));
  const uint16_t frame = Chance(rng, 0.5) ? top : p.mesh.AddMaterial(Chance(rng, 0.5) ? Metal(rng) : Painted(rng));
  AddBoxAt(&p.mesh, V(w, d, tt), top, V(0, 0, h - tt / 2));
  const double under = h - tt;
  if (Chance(rng, 0.5)) {
    for (int sx : {-1, 1}) AddBoxAt(&p.mesh, V(0.03, d - 0.04, under), frame, V(sx * (w / 2 - 0.015), 0, under / 2));
  } else {
    AddLegs(&p.mesh, frame, w, d, under, 0.04, Chance(rng, 0.5), 0.02);
  }
  AddBoxAt(&p.mesh, V(w - 0.1, 0.02, 0.35), frame, V(0, d / 2 - 0.03, under - 0.175));
  if (Chance(rng, 0.6)) {
    const double side = Chance(rng, 0.5) ? 1.0 : -1.0;
    AddBoxAt(&p.mesh, V(0.4, d - 0.06, under - 0.02), frame, V(side * (w / 2 - 0.25), 0, (under - 0.02) / 2));
  }
  p.size = V(w, d, h);
  p.top_thickness = tt;
  return p;
}

Piece MakeWardrobe(Rng& rng, double wall_height) {
  Piece p;
  p.kind = "wardrobe";
  const double w = Uniform(rng, 0.9, 1.6), d = Uniform(rng, 0.55, 0.65), h = std::min(Uniform(rng, 1.8, 2.2), wall_height - 0.15);
  const double plinth = 0.08, crown = 0.04;
  const uint16_t body = p.mesh.AddMaterial(Chance(rng, 0.6) ? Wood(rng) : Painted(rng));
  const uint16_t front = Chance(rng, 0.5) ? body : p.mesh.AddMaterial(Painted(rng));
  const uint16_t metal = p.mesh.AddMaterial(Metal(rng));
  AddBoxAt(&p.mesh, V(w - 0.04, d - 0.06, plinth), body, V(0, 0.03, plinth / 2));
  const double body_h = h - plinth - crown;
  AddBoxAt(&p.mesh, V(w, d - 0.02, body_h), body, V(0, 0.01, plinth + body_h / 2));
  const int doors = w > 1.3 ? 3 : 2;
  const double dw = w / doors;
  for (int i = 0; i < doors; ++i) {
    const double x = -w / 2 + dw * (i + 0.5);
    AddBoxAt(&p.mesh, V(dw - 0.01, 0.01, body_h - 0.02), front, V(x, -d / 2 + 0.015, plinth + body_h / 2));
    AddBoxAt(&p.mesh, V(0.015, 0.01, 0.25), metal,
             V(x + (i % 2 ? -1 : 1) * (dw / 2 - 0.05), -d / 2 + 0.005, plinth + body_h / 2));
  }
  AddBoxAt(&p.mesh, V(w, d, crown), body, V(0, 0, h - crown / 2));
  p.size = V(w, d, h);
  return p;
}

Piece MakePiece(Rng& rng, double wall_height) {
  // Weights of tables, counters, shelves, cabinets, desks and wardrobes.
  const double weights[6] = {0.22, 0.12, 0.18, 0.18, 0.15, 0.15};
  switch (std::discrete_distribution<int>(std::begin(weights), std::end(weights))(rng)) {
    case 0:
      return MakeTable(rng);
    case 1:
      return MakeCounter(rng);
    case 2:
      return MakeShelf(rng, wall_height);
    case 3:
      return MakeCabinet(rng);
    case 4:
      return MakeDesk(rng);
    default:
      return MakeWardrobe(rng, wall_height);
  }
}

// A footprint already taken, with the clearance it asks of its neighbours.
struct Taken {
  Rect rect;
  double clearance = 0.0;
};

bool Collides(const Rect& rect, double clearance, const std::vector<Taken>& taken, const std::vector<Rect>& keep_free) {
  for (const Taken& t : taken) {
    if (rect.Grown(std::max(clearance, t.clearance)).Overlaps(t.rect)) return true;
  }
  for (const Rect& k : keep_free) {
    if (rect.Overlaps(k)) return true;
  }
  return false;
}

// A placement against the wall on `side` (0: y min, 1: y max, 2: x min, 3: x max) of `interior`
// for a piece of width w and depth d, its back to the wall; false when the side is too short.
bool WallPlacement(Rng& rng, const Rect& interior, int side, double w, double d, double gap, double* cx, double* cy,
                   double* yaw) {
  const bool along_x = side < 2;
  const double length = along_x ? interior.Width() : interior.Height();
  if (length < w + 2 * gap) return false;
  const double s = Uniform(rng, w / 2 + gap, length - w / 2 - gap);
  switch (side) {
    case 0:
      *cx = interior.x0 + s, *cy = interior.y0 + gap + d / 2, *yaw = kPi;
      break;
    case 1:
      *cx = interior.x0 + s, *cy = interior.y1 - gap - d / 2, *yaw = 0.0;
      break;
    case 2:
      *cx = interior.x0 + gap + d / 2, *cy = interior.y0 + s, *yaw = kPi / 2;
      break;
    default:
      *cx = interior.x1 - gap - d / 2, *cy = interior.y0 + s, *yaw = -kPi / 2;
      break;
  }
  return true;
}

// Clutter: a small box or cylinder, or a catalogue model, base at z = 0, centred; `radius` bounds its footprint.
struct ClutterItem {
  std::shared_ptr<const TriangleMesh> mesh;
  V size;
  double radius = 0.0;
  bool round = false;
};

ClutterItem MakeClutter(Rng& rng) {
  ClutterItem item;
  auto mesh = std::make_shared<TriangleMesh>();
  const double v = Uniform(rng, 0.25, 0.95);
  const uint16_t material =
      mesh->AddMaterial(MakeMaterial(Hsv(Uniform(rng, 0, 360), Uniform(rng, 0.1, 0.9), v), Hsv(Uniform(rng, 0, 360), 0.5, v * 0.7),
                                          Chance(rng, 0.6) ? Pattern::kSolid : Pattern::kStripes, Uniform(rng, 0.02, 0.08)));
  const double h = Uniform(rng, 0.1, 0.4);
  item.round = Chance(rng, 0.4);
  if (item.round) {
    const double r = Uniform(rng, 0.05, 0.2);
    AddCylinder(mesh.get(), static_cast<float>(r), static_cast<float>(r * Uniform(rng, 0.7, 1.0)), static_cast<float>(h),
                16, material);
    item.size = V(2 * r, 2 * r, h);
    item.radius = r;
  } else {
    item.size = V(Uniform(rng, 0.1, 0.4), Uniform(rng, 0.1, 0.4), h);
    AddBoxAt(mesh.get(), item.size, material, V(0, 0, h / 2));
    item.radius = 0.5 * std::hypot(item.size.x(), item.size.y());
  }
  item.mesh = std::move(mesh);
  return item;
}

SceneInstance Instance(std::shared_ptr<const TriangleMesh> mesh, const Yaw3d& pose, bool is_ceiling = false) {
  SceneInstance instance;
  instance.mesh = std::move(mesh);
  instance.world_from_mesh = pose;
  instance.object_uid = -1;
  instance.is_ceiling = is_ceiling;
  return instance;
}

Box3 MakeBox3(const V& center, const V& size, double yaw) {
  Box3 box;
  box.center = center;
  box.size = size;
  box.yaw = yaw;
  return box;
}

// Catalogue models of one split for the rooms' roles and for clutter.
struct CatalogFurniture {
  const AssetLibrary* assets = nullptr;
  Split split = Split::kTrain;
  // Model indices by role (roles without models in the split are left out).
  std::map<std::string, std::vector<int>> models;

  CatalogFurniture(const AssetLibrary& library, Split s) : assets(&library), split(s) {
    for (const char* kind : {"living", "kitchen", "bedroom", "bathroom", "study"}) {
      for (const auto& role : RolesOf(kind)) {
        if (models.count(role.first)) continue;
        std::vector<int> indices = library.FurnitureModelsOf(role.first, split);
        if (!indices.empty()) models[role.first] = std::move(indices);
      }
    }
    for (const char* role : {"clutter", "decor"}) {
      std::vector<int> indices = library.FurnitureModelsOf(role, split);
      if (!indices.empty()) models[role] = std::move(indices);
    }
  }
  // A uniform model of `role`, or null when the split has none.
  std::shared_ptr<const FurnitureAsset> Pick(const std::string& role, Rng& rng) const {
    const auto it = models.find(role);
    if (it == models.end()) return nullptr;
    return assets->GetFurniture(it->second[UniformInt(rng, 0, static_cast<int>(it->second.size()) - 1)]);
  }
  // A model of the roles a room of `kind` holds, drawn by their weights; null when the split has none of them.
  std::shared_ptr<const FurnitureAsset> PickFor(const std::string& kind, Rng& rng) const {
    std::vector<std::string> roles;
    std::vector<double> weights;
    for (const auto& [role, weight] : RolesOf(kind)) {
      if (!models.count(role)) continue;
      roles.push_back(role);
      weights.push_back(weight);
    }
    if (roles.empty()) return nullptr;
    return Pick(roles[std::discrete_distribution<int>(weights.begin(), weights.end())(rng)], rng);
  }
};

// A piece to place: its mesh (base at z = 0, centred, back at +y), extents and, where it has one, its
// support surface in its own frame.
struct PlacedPiece {
  std::string kind;
  std::string source = "procedural";
  std::shared_ptr<const TriangleMesh> mesh;
  V size = V::Ones();
  bool has_top = false;
  Box3 top;
};

PlacedPiece FromProcedural(Piece piece) {
  PlacedPiece out;
  out.kind = piece.kind;
  out.size = piece.size;
  const double h = piece.size.z();
  out.has_top = piece.top_thickness > 0.0 && h >= kMinReceptacleHeight && h <= kMaxReceptacleHeight;
  out.top = MakeBox3(V(0, 0, h - piece.top_thickness / 2), V(piece.size.x(), piece.size.y(), piece.top_thickness), 0.0);
  out.mesh = std::make_shared<TriangleMesh>(std::move(piece.mesh));
  return out;
}

PlacedPiece FromCatalog(const FurnitureAsset& asset) {
  PlacedPiece out;
  out.kind = asset.role;
  out.source = asset.source;
  out.mesh = asset.mesh;
  out.size = asset.size;
  out.has_top = asset.has_top && asset.top.ZMax() >= kMinReceptacleHeight && asset.top.ZMax() <= kMaxReceptacleHeight &&
                std::min(asset.top.size.x(), asset.top.size.y()) >= kMinTopSide;
  out.top = asset.top;
  return out;
}

// Strips of skirting along one side of a room, from s0 to s1 along it, skipping the gaps [g0, g1].
// `along_y` strips stand at constant x in [t0, t1].
void AddSkirtingSide(TriangleMesh* mesh, uint16_t material, bool along_y, double t0, double t1, double s0, double s1,
                     std::vector<std::pair<double, double>> gaps) {
  std::sort(gaps.begin(), gaps.end());
  auto strip = [&](double a0, double a1) {
    if (a1 - a0 < kEps) return;
    if (along_y) {
      AddSpan(mesh, V(t0, a0, 0.0), V(t1, a1, kSkirtingHeight), material);
    } else {
      AddSpan(mesh, V(a0, t0, 0.0), V(a1, t1, kSkirtingHeight), material);
    }
  };
  double start = s0;
  for (const auto& [g0, g1] : gaps) {
    strip(start, std::min(g0, s1));
    start = std::max(start, g1);
  }
  strip(start, s1);
}

// Casings around a doorway on both faces of its wall (thickness t): two jambs and a head on each face.
void AddCasings(TriangleMesh* mesh, uint16_t material, const Door& door, double t, double door_width) {
  const double g0 = door.center - door_width / 2, g1 = door.center + door_width / 2, top = kDoorHeight + kCasingWidth;
  for (const double side : {-1.0, 1.0}) {
    const double face = door.line + side * t / 2, f0 = std::min(face, face + side * kCasingDepth),
                 f1 = std::max(face, face + side * kCasingDepth);
    auto span = [&](double a0, double a1, double z0, double z1) {
      if (door.along_y) {
        AddSpan(mesh, V(f0, a0, z0), V(f1, a1, z1), material);
      } else {
        AddSpan(mesh, V(a0, f0, z0), V(a1, f1, z1), material);
      }
    };
    span(g0 - kCasingWidth, g0, 0.0, top);
    span(g1, g1 + kCasingWidth, 0.0, top);
    span(g0, g1, kDoorHeight, top);
  }
}

Environment Generate(const EnvironmentOptions& options, uint32_t seed, const CatalogFurniture* catalog) {
  options.Check();
  Rng rng(static_cast<uint64_t>(seed) * 0x9E3779B97F4A7C15ull + 0x5EED);
  // Materials and trim of the homes look draw from their own stream, so turning it on or off keeps the
  // layout and the furniture of a seed.
  Rng home_rng(static_cast<uint64_t>(seed) * 0xD1B54A32D192ED03ull + 0x40E5);
  const double t = options.wall_thickness, m = MinCell(options);
  const double area = Uniform(rng, options.min_area_m2, options.max_area_m2);
  int rooms = UniformInt(rng, options.min_rooms, options.max_rooms);
  double best_aspect = 2.0;
  rooms = std::min(rooms, MaxRoomsFitting(area, m, &best_aspect));
  Layout layout;
  bool connected = false;
  for (int attempt = 0; attempt < 64 && !connected; ++attempt) {
    // A random aspect when it holds the rooms, otherwise the one that holds the most.
    double aspect = Uniform(rng, 1.0, 2.0), w, h;
    Footprint(area, aspect, &w, &h);
    if (Capacity(w, h, m) < rooms) aspect = best_aspect;
    connected = TryLayout(options, area, aspect, rooms, rng, &layout);
  }
  if (!connected) {
    std::ostringstream message;
    message << "GenerateEnvironment: no layout of " << rooms << " rooms in " << area
            << " m^2 joins every room by doors " << options.door_width << " m wide (seed " << seed << ")";
    throw Error(message.str());
  }

  Environment env;
  env.seed = seed;
  env.floor_z = 0.0;
  env.ceiling_z = options.wall_height;
  // The footprint is centred on the origin.
  const V shift(-layout.width / 2, -layout.height / 2, 0.0);
  const int n = static_cast<int>(layout.cells.size());
  std::vector<Rect> interiors(n);
  for (int i = 0; i < n; ++i) {
    const Rect c = layout.cells[i];
    layout.cells[i] = Rect{c.x0 + shift.x(), c.y0 + shift.y(), c.x1 + shift.x(), c.y1 + shift.y()};
  }
  for (Door& door : layout.doors) {
    door.line += door.along_y ? shift.x() : shift.y();
    door.center += door.along_y ? shift.y() : shift.x();
  }
  const Rect outer{shift.x(), shift.y(), shift.x() + layout.width, shift.y() + layout.height};
  std::vector<double> areas(n);
  for (int i = 0; i < n; ++i) areas[i] = Interior(layout.cells[i], outer, t).Area();
  env.room_kinds = RoomKinds(areas);

  // Doorways and the zones kept free in front of them; with door frames the doorway's box takes in the
  // casings' depth, so the passage under their heads stays free.
  std::vector<Rect> keep_free;
  const double door_depth = t + (options.door_frames ? 2 * kCasingDepth : 0.0);
  for (const Door& door : layout.doors) {
    const double half_gap = options.door_width / 2, half_zone = half_gap + kDoorSideMargin,
                 depth = t / 2 + kDoorKeepFree;
    if (door.along_y) {
      env.doors.push_back(
          MakeBox3(V(door.line, door.center, kDoorHeight / 2), V(door_depth, options.door_width, kDoorHeight), 0.0));
      keep_free.push_back(RectAround(door.line, door.center, depth, half_zone));
    } else {
      env.doors.push_back(
          MakeBox3(V(door.center, door.line, kDoorHeight / 2), V(options.door_width, door_depth, kDoorHeight), 0.0));
      keep_free.push_back(RectAround(door.center, door.line, half_zone, depth));
    }
  }

  // Structure: per room one mesh with its floor and its side of every wall, in the room's colours; skirting
  // and door casings in one trim mesh.
  auto trim = std::make_shared<TriangleMesh>();
  const uint16_t trim_material = trim->AddMaterial(TrimMaterial(home_rng));
  const double door_gap_half = options.door_width / 2 + (options.door_frames ? kCasingWidth : 0.0);
  for (int i = 0; i < n; ++i) {
    const Rect& cell = layout.cells[i];
    const Rect in = interiors[i] = Interior(cell, outer, t);
    const bool out_x0 = in.x0 == cell.x0, out_x1 = in.x1 == cell.x1, out_y0 = in.y0 == cell.y0,
               out_y1 = in.y1 == cell.y1;
    env.rooms.push_back(MakeBox3(V((in.x0 + in.x1) / 2, (in.y0 + in.y1) / 2, options.wall_height / 2),
                                 V(in.Width(), in.Height(), options.wall_height), 0.0));
    env.floor_area_m2 += in.Area();

    auto mesh = std::make_shared<TriangleMesh>();
    // The plain materials are drawn either way, so the main stream does not depend on home_materials.
    Material floor_material = FloorMaterial(rng), wall_material = WallMaterial(rng);
    if (options.home_materials) {
      floor_material = HomeFloorMaterial(home_rng, env.room_kinds[i]);
      wall_material = HomeWallMaterial(home_rng, env.room_kinds[i]);
    }
    const uint16_t floor = mesh->AddMaterial(floor_material);
    const uint16_t wall = mesh->AddMaterial(wall_material);
    // The floor covers the cell and, at the outer boundary, the outer wall's footprint.
    const double fx0 = cell.x0 - (out_x0 ? t : 0), fx1 = cell.x1 + (out_x1 ? t : 0);
    const double fy0 = cell.y0 - (out_y0 ? t : 0), fy1 = cell.y1 + (out_y1 ? t : 0);
    AddSpan(mesh.get(), V(fx0, fy0, -kFloorThickness), V(fx1, fy1, 0.0), floor);
    auto doors_on = [&](bool along_y, double line) {
      std::vector<double> centers;
      for (const Door& door : layout.doors) {
        if ((door.room_a == i || door.room_b == i) && door.along_y == along_y && std::abs(door.line - line) < kEps) {
          centers.push_back(door.center);
        }
      }
      return centers;
    };
    // Inner sides take half the wall; outer sides the whole wall, outside the cell, closing the corners.
    AddWallSide(mesh.get(), wall, false, out_y0 ? cell.y0 - t : cell.y0, in.y0, fx0, fx1, doors_on(false, cell.y0),
                options);
    AddWallSide(mesh.get(), wall, false, in.y1, out_y1 ? cell.y1 + t : cell.y1, fx0, fx1, doors_on(false, cell.y1),
                options);
    AddWallSide(mesh.get(), wall, true, out_x0 ? cell.x0 - t : cell.x0, in.x0, fy0, fy1, doors_on(true, cell.x0),
                options);
    AddWallSide(mesh.get(), wall, true, in.x1, out_x1 ? cell.x1 + t : cell.x1, fy0, fy1, doors_on(true, cell.x1),
                options);
    env.scene.instances.push_back(Instance(mesh, Yaw3d()));
    if (options.skirting) {
      auto gaps = [&](bool along_y, double line) {
        std::vector<std::pair<double, double>> out;
        for (double c : doors_on(along_y, line)) out.emplace_back(c - door_gap_half, c + door_gap_half);
        return out;
      };
      const double d = kSkirtingDepth;
      AddSkirtingSide(trim.get(), trim_material, false, in.y0, in.y0 + d, in.x0, in.x1, gaps(false, cell.y0));
      AddSkirtingSide(trim.get(), trim_material, false, in.y1 - d, in.y1, in.x0, in.x1, gaps(false, cell.y1));
      AddSkirtingSide(trim.get(), trim_material, true, in.x0, in.x0 + d, in.y0 + d, in.y1 - d, gaps(true, cell.x0));
      AddSkirtingSide(trim.get(), trim_material, true, in.x1 - d, in.x1, in.y0 + d, in.y1 - d, gaps(true, cell.x1));
    }
  }
  if (options.door_frames) {
    for (const Door& door : layout.doors) AddCasings(trim.get(), trim_material, door, t, options.door_width);
  }
  if (!trim->triangles.empty()) env.scene.instances.push_back(Instance(trim, Yaw3d()));
  if (options.ceiling) {
    auto mesh = std::make_shared<TriangleMesh>();
    const double v = Uniform(rng, 0.8, 0.97);
    const uint16_t material = mesh->AddMaterial(options.home_materials ? HomeCeilingMaterial(home_rng)
                                                                       : MakeMaterial(Hsv(0, 0, v), Hsv(0, 0, v), Pattern::kSolid, 0.1));
    AddSpan(mesh.get(), V(outer.x0 - t, outer.y0 - t, options.wall_height),
            V(outer.x1 + t, outer.y1 + t, options.wall_height + kCeilingThickness), material);
    env.scene.instances.push_back(Instance(mesh, Yaw3d(), true));
  }

  // Furniture, mostly against walls, clear of doorways and of each other: catalogue models of the room's
  // kind (the catalog_furniture_fraction share, where the split has such models) or procedural pieces.
  std::vector<std::vector<int>> room_receptacles(n);
  std::vector<std::vector<Taken>> taken(n);
  for (int i = 0; i < n; ++i) {
    const Rect& in = interiors[i];
    const int count = static_cast<int>(std::floor(options.furniture_per_10m2 * in.Area() / 10.0 + Uniform(rng, 0.0, 1.0)));
    for (int k = 0; k < count; ++k) {
      std::shared_ptr<const FurnitureAsset> model;
      if (catalog != nullptr && Chance(rng, options.catalog_furniture_fraction)) {
        model = catalog->PickFor(env.room_kinds[i], rng);
      }
      // Models too tall for the rooms are left out, as pieces that find no place are.
      if (model != nullptr && model->size.z() > options.wall_height - 0.1) continue;
      const PlacedPiece piece = model != nullptr ? FromCatalog(*model) : FromProcedural(MakePiece(rng, options.wall_height));
      const double w = piece.size.x(), d = piece.size.y();
      for (int attempt = 0; attempt < 30; ++attempt) {
        double cx = 0, cy = 0, yaw = 0, clearance = kFurnitureGap;
        if (piece.kind == "table" && std::min(in.Width(), in.Height()) >= 3.4 && Chance(rng, 0.5)) {
          // Free-standing table with room to walk around it.
          yaw = Chance(rng, 0.5) ? 0.0 : kPi / 2;
          const double hx = yaw == 0.0 ? w / 2 : d / 2, hy = yaw == 0.0 ? d / 2 : w / 2, c = kTableClearance;
          if (in.Width() < 2 * (hx + c) || in.Height() < 2 * (hy + c)) continue;
          cx = Uniform(rng, in.x0 + c + hx, in.x1 - c - hx);
          cy = Uniform(rng, in.y0 + c + hy, in.y1 - c - hy);
          clearance = kTableClearance;
        } else if (!WallPlacement(rng, in, UniformInt(rng, 0, 3), w, d, kWallGap, &cx, &cy, &yaw)) {
          continue;
        }
        const bool turned = std::abs(std::sin(yaw)) > 0.5;
        const Rect rect = RectAround(cx, cy, turned ? d / 2 : w / 2, turned ? w / 2 : d / 2);
        if (!in.Contains(rect) || Collides(rect, clearance, taken[i], keep_free)) continue;
        taken[i].push_back(Taken{rect, clearance});
        env.furniture.push_back(MakeBox3(V(cx, cy, piece.size.z() / 2), piece.size, yaw));
        env.furniture_kinds.push_back(piece.kind);
        env.furniture_sources.push_back(piece.source);
        if (piece.has_top) {
          const Yaw3d world_from_piece(yaw, V(cx, cy, 0.0));
          Receptacle receptacle;
          receptacle.kind = piece.kind;
          receptacle.surface = world_from_piece.Apply(piece.top);
          room_receptacles[i].push_back(static_cast<int>(env.receptacles.size()));
          env.receptacles.push_back(receptacle);
        }
        env.scene.instances.push_back(Instance(piece.mesh, Yaw3d(yaw, V(cx, cy, 0.0))));
        break;
      }
    }
  }

  // Clutter on furniture tops and on the floor along the walls, partly hiding what is behind it: the
  // catalog_clutter_fraction share catalogue models (decor on tops, clutter on the floor), the rest
  // procedural boxes and cylinders.
  std::vector<std::vector<std::pair<Eigen::Vector2d, double>>> on_top(env.receptacles.size());
  for (int i = 0; i < n; ++i) {
    const Rect& in = interiors[i];
    for (int k = 0; k < options.clutter_per_room; ++k) {
      ClutterItem item;
      std::string source = "procedural";
      int forced_top = -1;
      if (catalog != nullptr && Chance(rng, options.catalog_clutter_fraction)) {
        const bool top = !room_receptacles[i].empty() && Chance(rng, 0.5);
        const std::shared_ptr<const FurnitureAsset> model = catalog->Pick(top ? "decor" : "clutter", rng);
        if (model != nullptr) {
          item.mesh = model->mesh;
          item.size = model->size;
          item.radius = 0.5 * std::hypot(model->size.x(), model->size.y());
          source = model->source;
          forced_top = top ? 1 : 0;
        }
      }
      if (item.mesh == nullptr) item = MakeClutter(rng);
      const double yaw = item.round ? 0.0 : Uniform(rng, -kPi, kPi), r = item.radius;
      const bool try_top = forced_top >= 0 ? forced_top == 1 : !room_receptacles[i].empty() && Chance(rng, 0.5);
      // Catalogue clutter too tall for the rooms is left out.
      if (item.size.z() > options.wall_height - 0.1) continue;
      for (int attempt = 0; attempt < 20; ++attempt) {
        if (try_top) {
          const int ri = room_receptacles[i][UniformInt(rng, 0, static_cast<int>(room_receptacles[i].size()) - 1)];
          const Box3& s = env.receptacles[ri].surface;
          if (s.size.x() < 2 * r + 0.02 || s.size.y() < 2 * r + 0.02 ||
              s.ZMax() + item.size.z() > options.wall_height - 0.05) {
            continue;
          }
          const double u = Uniform(rng, -s.size.x() / 2 + r + 0.01, s.size.x() / 2 - r - 0.01);
          const double v = Uniform(rng, -s.size.y() / 2 + r + 0.01, s.size.y() / 2 - r - 0.01);
          const Eigen::Vector2d c = s.center.head<2>() + Eigen::Rotation2Dd(s.yaw) * Eigen::Vector2d(u, v);
          bool free = true;
          for (const auto& [other, other_r] : on_top[ri]) free = free && (c - other).norm() >= r + other_r + 0.02;
          if (!free) continue;
          on_top[ri].emplace_back(c, r);
          env.clutter.push_back(MakeBox3(V(c.x(), c.y(), s.ZMax() + item.size.z() / 2), item.size, yaw));
          env.clutter_sources.push_back(source);
          env.scene.instances.push_back(Instance(item.mesh, Yaw3d(yaw, V(c.x(), c.y(), s.ZMax()))));
          break;
        }
        double cx, cy, unused_yaw;
        if (!WallPlacement(rng, in, UniformInt(rng, 0, 3), 2 * r, 2 * r + Uniform(rng, 0.0, 0.3), kWallGap, &cx, &cy,
                           &unused_yaw))
          continue;
        // The extra depth given to WallPlacement sets the item up to 0.15 m off the wall.
        const Rect rect = RectAround(cx, cy, r, r);
        if (!in.Contains(rect) || Collides(rect, kFurnitureGap, taken[i], keep_free)) continue;
        taken[i].push_back(Taken{rect, kFurnitureGap});
        env.clutter.push_back(MakeBox3(V(cx, cy, item.size.z() / 2), item.size, yaw));
        env.clutter_sources.push_back(source);
        env.scene.instances.push_back(Instance(item.mesh, Yaw3d(yaw, V(cx, cy, 0.0))));
        break;
      }
    }
  }
  return env;
}

}  // namespace

void EnvironmentOptions::Check() const {
  CheckOptionRange("EnvironmentOptions", "min_area_m2", min_area_m2, 10.0, 100000.0);
  if (!(max_area_m2 >= min_area_m2 && max_area_m2 <= 100000.0)) {
    throw OptionsError("EnvironmentOptions.max_area_m2 = " + std::to_string(max_area_m2) +
                       ": must be >= min_area_m2 (" + std::to_string(min_area_m2) + ") and <= 100000");
  }
  CheckOptionRange("EnvironmentOptions", "min_rooms", min_rooms, 1, 1000);
  if (!(max_rooms >= min_rooms && max_rooms <= 1000)) {
    throw OptionsError("EnvironmentOptions.max_rooms = " + std::to_string(max_rooms) + ": must be >= min_rooms (" +
                       std::to_string(min_rooms) + ") and <= 1000");
  }
  CheckOptionRange("EnvironmentOptions", "wall_thickness", wall_thickness, 0.02, 0.5);
  CheckOptionRange("EnvironmentOptions", "wall_height", wall_height, kDoorHeight + 0.1, 6.0);
  CheckOptionRange("EnvironmentOptions", "door_width", door_width, 0.6, kMinRoomSide - 2 * DoorMargin(*this));
  CheckOptionRange("EnvironmentOptions", "furniture_per_10m2", furniture_per_10m2, 0.0, 10.0);
  CheckOptionRange("EnvironmentOptions", "clutter_per_room", clutter_per_room, 0, 100);
  CheckOptionRange("EnvironmentOptions", "catalog_furniture_fraction", catalog_furniture_fraction, 0.0, 1.0);
  CheckOptionRange("EnvironmentOptions", "catalog_clutter_fraction", catalog_clutter_fraction, 0.0, 1.0);
  const int fit = MaxRoomsFitting(min_area_m2, MinCell(*this), nullptr);
  if (fit < min_rooms) {
    throw OptionsError("EnvironmentOptions.min_rooms = " + std::to_string(min_rooms) +
                       ": min_area_m2 = " + std::to_string(min_area_m2) + " holds at most " + std::to_string(fit) +
                       " rooms with sides >= " + std::to_string(kMinRoomSide) + " m");
  }
}

void ReadOptions(const OptionsNode& node, EnvironmentOptions* options) {
  node.Get("min_area_m2", &options->min_area_m2);
  node.Get("max_area_m2", &options->max_area_m2);
  node.Get("min_rooms", &options->min_rooms);
  node.Get("max_rooms", &options->max_rooms);
  node.Get("wall_thickness", &options->wall_thickness);
  node.Get("wall_height", &options->wall_height);
  node.Get("door_width", &options->door_width);
  node.Get("ceiling", &options->ceiling);
  node.Get("furniture_per_10m2", &options->furniture_per_10m2);
  node.Get("clutter_per_room", &options->clutter_per_room);
  node.Get("catalog_furniture_fraction", &options->catalog_furniture_fraction);
  node.Get("catalog_clutter_fraction", &options->catalog_clutter_fraction);
  node.Get("door_frames", &options->door_frames);
  node.Get("skirting", &options->skirting);
  node.Get("home_materials", &options->home_materials);
}

Environment GenerateEnvironment(const EnvironmentOptions& options, uint32_t seed) {
  return Generate(options, seed, nullptr);
}

Environment GenerateEnvironment(const EnvironmentOptions& options, uint32_t seed, const AssetLibrary& assets,
                                Split split) {
  const CatalogFurniture catalog(assets, split);
  return Generate(options, seed, catalog.models.empty() ? nullptr : &catalog);
}

Environment LoadEnvironment(const std::string& path, const std::string& up_axis, double scale) {
  if (up_axis != "y" && up_axis != "z") throw InputError(path + ": up axis '" + up_axis + "' must be y or z");
  if (!(scale > 0.0 && std::isfinite(scale)))
    throw InputError(path + ": scale " + std::to_string(scale) + " must be > 0");
  auto mesh = std::make_shared<TriangleMesh>(LoadMeshFile(path));
  const float s = static_cast<float>(scale);
  // y-up to z-up maps (x, y, z) to (x, -z, y), a rotation, so the winding is kept.
  for (Eigen::Vector3f& v : mesh->vertices) v = up_axis == "y" ? Eigen::Vector3f(v.x(), -v.z(), v.y()) * s : v * s;
  for (Material& material : mesh->materials) material.period *= s;
  const Eigen::Vector3f lo = mesh->MinBound(), hi = mesh->MaxBound();

  // Horizontal triangles of either winding (scans are not consistently oriented), binned by height.
  constexpr double kBin = 0.02, kHorizontal = 0.9, kFloorShare = 0.25, kFloorTolerance = 0.05;
  const int bins = std::max(1, static_cast<int>(std::ceil((hi.z() - lo.z()) / kBin)) + 1);
  std::vector<double> area(bins, 0.0);
  std::vector<std::pair<double, double>> horizontal;  // (centroid z, area)
  for (const Eigen::Vector3i& tri : mesh->triangles) {
    const Eigen::Vector3d a = mesh->vertices[tri[0]].cast<double>(), b = mesh->vertices[tri[1]].cast<double>();
    const Eigen::Vector3d c = mesh->vertices[tri[2]].cast<double>();
    const Eigen::Vector3d normal = (b - a).cross(c - a);
    const double twice_area = normal.norm();
    if (!(twice_area > 0.0) || std::abs(normal.z()) < kHorizontal * twice_area) continue;
    const double z = (a.z() + b.z() + c.z()) / 3.0;
    horizontal.emplace_back(z, 0.5 * twice_area);
    area[std::clamp(static_cast<int>((z - lo.z()) / kBin), 0, bins - 1)] += 0.5 * twice_area;
  }
  if (horizontal.empty()) throw InputError(path + ": the mesh has no horizontal surface to serve as floor");
  // The lowest height whose (3-bin) horizontal area is a large share of the largest, then its local peak.
  std::vector<double> smooth(bins, 0.0);
  for (int b = 0; b < bins; ++b) {
    for (int k = std::max(0, b - 1); k <= std::min(bins - 1, b + 1); ++k) smooth[b] += area[k];
  }
  const double peak = *std::max_element(smooth.begin(), smooth.end());
  int floor_bin = 0;
  while (smooth[floor_bin] < kFloorShare * peak) ++floor_bin;
  while (floor_bin + 1 < bins && smooth[floor_bin + 1] > smooth[floor_bin]) ++floor_bin;
  const double bin_lo = lo.z() + (floor_bin - 1) * kBin, bin_hi = lo.z() + (floor_bin + 2) * kBin;
  double weighted = 0.0, total = 0.0;
  for (const auto& [z, a] : horizontal) {
    if (z >= bin_lo && z < bin_hi) weighted += z * a, total += a;
  }
  Environment env;
  env.floor_z = weighted / total;
  env.ceiling_z = hi.z();
  for (const auto& [z, a] : horizontal) {
    if (std::abs(z - env.floor_z) <= kFloorTolerance) env.floor_area_m2 += a;
  }
  env.rooms.push_back(MakeBox3(V(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), 0.5 * (env.floor_z + env.ceiling_z)),
                               V(hi.x() - lo.x(), hi.y() - lo.y(), std::max(env.ceiling_z - env.floor_z, 1e-3)), 0.0));
  env.scene.instances.push_back(Instance(mesh, Yaw3d()));
  return env;
}

}  // namespace smnet::sim
