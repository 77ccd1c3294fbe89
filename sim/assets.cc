#include "sim/assets.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <utility>

#include <Eigen/Geometry>

#include "common/error.h"
#include "common/logging.h"
#include "common/options.h"
#include "sim/furniture_catalog.h"
#include "sim/mesh_io.h"
#include "sim/sampling.h"

namespace smnet::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Tessellation of round parts: enough to read as round in 320x240 views, few enough to keep scenes small.
constexpr int kSegments = 16;
constexpr int kRings = 8;
constexpr int kRingSegments = 12;

using V = Eigen::Vector3d;
using Q = Eigen::Quaterniond;


Q RotX(double a) { return Q(Eigen::AngleAxisd(a, V::UnitX())); }
Q RotY(double a) { return Q(Eigen::AngleAxisd(a, V::UnitY())); }
Q RotZ(double a) { return Q(Eigen::AngleAxisd(a, V::UnitZ())); }

// The class enters by name (FNV-1a), so reordering the catalog does not change a class's instances.
uint64_t InstanceSeed(uint32_t seed, const std::string& name, int instance) {
  uint64_t h = 0xCBF29CE484222325ull;
  for (unsigned char c : name) h = (h ^ c) * 0x100000001B3ull;
  return Mix64(Mix64(Mix64(seed) ^ h) ^ static_cast<uint64_t>(instance));
}

// Colour from hue (degrees), saturation and value in [0, 1].
// A range of colours in HSV: hue in degrees, saturation and value in [0, 1].
struct Palette {
  double h0, h1, s0, s1, v0, v1;
};
constexpr Palette kAnyColor{0, 360, 0.35, 0.95, 0.3, 0.95};
constexpr Palette kBright{0, 360, 0.65, 1.0, 0.6, 1.0};
constexpr Palette kPastel{0, 360, 0.12, 0.45, 0.75, 1.0};
constexpr Palette kFabric{0, 360, 0.15, 0.8, 0.2, 0.9};
constexpr Palette kWood{18, 42, 0.35, 0.75, 0.22, 0.75};
constexpr Palette kMetal{0, 360, 0.0, 0.12, 0.35, 0.9};
constexpr Palette kDark{0, 360, 0.0, 0.35, 0.05, 0.3};
constexpr Palette kCeramic{0, 360, 0.0, 0.35, 0.75, 1.0};
constexpr Palette kLeaf{70, 150, 0.4, 0.9, 0.22, 0.75};
constexpr Palette kSkin{15, 35, 0.2, 0.6, 0.45, 0.95};
constexpr Palette kHair{10, 50, 0.3, 0.9, 0.1, 0.9};
constexpr Palette kBronze{22, 45, 0.45, 0.8, 0.3, 0.7};
constexpr Palette kGlass{185, 230, 0.1, 0.45, 0.15, 0.5};

// Adds a material drawn from `palette`: solid with probability `solid`, otherwise stripes, checker or
// noise of period in [period_lo, period_hi] metres with an accent that contrasts in hue or in value.
uint16_t Paint(TriangleMesh* mesh, Rng& rng, const Palette& palette, double solid, double period_lo, double period_hi) {
  Material material;
  const double h = Uniform(rng, palette.h0, palette.h1), s = Uniform(rng, palette.s0, palette.s1);
  const double v = Uniform(rng, palette.v0, palette.v1);
  material.base = Hsv(h, s, v);
  material.accent = Chance(rng, 0.5) ? Hsv(h + Uniform(rng, 120.0, 240.0), Uniform(rng, 0.3, 0.9), Uniform(rng, 0.3, 0.95))
                                     : Hsv(h, s, v * Uniform(rng, 0.4, 0.75));
  material.pattern = Chance(rng, solid) ? Pattern::kSolid : static_cast<Pattern>(UniformInt(rng, 1, 3));
  material.period = static_cast<float>(Uniform(rng, period_lo, period_hi));
  return mesh->AddMaterial(material);
}

// Scales the vertices appended since `first` per axis, then moves them by `placement`.
void PlaceTail(TriangleMesh* mesh, size_t first, const V& scale, const Rigid3d& placement) {
  for (size_t i = first; i < mesh->vertices.size(); ++i) {
    const V p = mesh->vertices[i].cast<double>().cwiseProduct(scale);
    mesh->vertices[i] = (placement * p).cast<float>();
  }
}

void Box(TriangleMesh* m, const V& size, uint16_t mat, const V& center, const Q& rotation = Q::Identity()) {
  AddBox(m, size.cast<float>(), mat, Rigid3d(rotation, center));
}

// An elliptic frustum along the (rotated) +z axis from `base`: semi-axes rx, ry at the bottom,
// times `top_ratio` at the top.
void Cyl(TriangleMesh* m, double rx, double ry, double height, double top_ratio, uint16_t mat, const V& base,
         const Q& rotation = Q::Identity(), int segments = kSegments) {
  const size_t first = m->vertices.size();
  AddCylinder(m, 1.0f, static_cast<float>(top_ratio), static_cast<float>(height), segments, mat);
  PlaceTail(m, first, V(rx, ry, 1.0), Rigid3d(rotation, base));
}

void Ell(TriangleMesh* m, const V& radii, uint16_t mat, const V& center, const Q& rotation = Q::Identity()) {
  AddEllipsoid(m, radii.cast<float>(), kRings, kRingSegments, mat, Rigid3d(rotation, center));
}

// The upper half of an ellipsoid centred at `center`, its lower half flattened onto the equator, so it
// can sit on a surface without reaching below it.
void Dome(TriangleMesh* m, const V& radii, uint16_t mat, const V& center) {
  const size_t first = m->vertices.size();
  Ell(m, radii, mat, center);
  const float base = static_cast<float>(center.z());
  for (size_t i = first; i < m->vertices.size(); ++i) m->vertices[i].z() = std::max(m->vertices[i].z(), base);
}

// A round rod (a frustum when the radii differ) from `a` to `b`.
void Rod(TriangleMesh* m, const V& a, const V& b, double ra, double rb, uint16_t mat) {
  const V d = b - a;
  AddCylinder(m, static_cast<float>(ra), static_cast<float>(rb), static_cast<float>(d.norm()), 10, mat,
              Rigid3d(Q::FromTwoVectors(V::UnitZ(), d), a));
}

// A box frustum from the rectangle `bottom` (full x, y extents) at `base` to `top` `height` above.
void FrustumBox(TriangleMesh* m, const Eigen::Vector2d& bottom, const Eigen::Vector2d& top, double height, uint16_t mat,
                const V& base, const Q& rotation = Q::Identity()) {
  const Rigid3d placement(rotation, base);
  const int first = static_cast<int>(m->vertices.size());
  // Corners counter-clockwise seen from above, bottom ring then top ring.
  const double sx[4] = {-1, 1, 1, -1}, sy[4] = {-1, -1, 1, 1};
  for (int i = 0; i < 4; ++i)
    m->vertices.push_back((placement * V(sx[i] * bottom.x() / 2, sy[i] * bottom.y() / 2, 0)).cast<float>());
  for (int i = 0; i < 4; ++i)
    m->vertices.push_back((placement * V(sx[i] * top.x() / 2, sy[i] * top.y() / 2, height)).cast<float>());
  auto tri = [&](int a, int b, int c) {
    m->triangles.emplace_back(first + a, first + b, first + c);
    m->triangle_materials.push_back(mat);
  };
  tri(0, 3, 2), tri(0, 2, 1);
  tri(4, 5, 6), tri(4, 6, 7);
  for (int i = 0; i < 4; ++i) {
    const int j = (i + 1) % 4;
    tri(i, j, 4 + j), tri(i, 4 + j, 4 + i);
  }
}

// A half-ellipse of rods (a handle or strap) from centre + ru * u over centre + rv * v to centre - ru * u.
void Arc(TriangleMesh* m, const V& center, const V& u, const V& v, double ru, double rv, double radius, uint16_t mat) {
  constexpr int kPieces = 8;
  for (int i = 0; i < kPieces; ++i) {
    const double a0 = kPi * i / kPieces, a1 = kPi * (i + 1) / kPieces;
    Rod(m, center + ru * std::cos(a0) * u + rv * std::sin(a0) * v,
        center + ru * std::cos(a1) * u + rv * std::sin(a1) * v, radius, radius, mat);
  }
}

void RotateAll(TriangleMesh* m, const Q& rotation) { PlaceTail(m, 0, V::Ones(), Rigid3d(rotation, V::Zero())); }

// Each generator builds one instance at its natural size (metres, z up, standing on z ~ 0).

void MakeChair(Rng& rng, TriangleMesh* m) {
  const double w = Uniform(rng, 0.40, 0.55), d = Uniform(rng, 0.42, 0.55), seat_h = Uniform(rng, 0.42, 0.48);
  const double seat_t = Uniform(rng, 0.03, 0.08), back_h = Uniform(rng, 0.35, 0.55), back_t = Uniform(rng, 0.025, 0.06);
  const double leg = Uniform(rng, 0.025, 0.05);
  const uint16_t frame = Paint(m, rng, Chance(rng, 0.6) ? kWood : kMetal, 0.6, 0.03, 0.1);
  const uint16_t seat = Paint(m, rng, kFabric, 0.4, 0.02, 0.08);
  const uint16_t back = Chance(rng, 0.5) ? seat : frame;
  Box(m, V(w, d, seat_t), seat, V(0, 0, seat_h - seat_t / 2));
  const double leg_top = seat_h - seat_t;
  const int leg_style = UniformInt(rng, 0, 2);
  if (leg_style == 2) {
    // Office chair: a column on a five-armed base with castors.
    const double column = Uniform(rng, 0.02, 0.035), arm = std::min(w, d) * Uniform(rng, 0.5, 0.6);
    Cyl(m, column, column, leg_top - 0.08, 1.0, frame, V(0, 0, 0.08));
    for (int i = 0; i < 5; ++i) {
      const double a = 2.0 * kPi * i / 5.0;
      const V dir(std::cos(a), std::sin(a), 0.0);
      Box(m, V(arm, 0.04, 0.03), frame, dir * arm / 2 + V(0, 0, 0.065), RotZ(a));
      Ell(m, V(0.025, 0.025, 0.025), frame, dir * arm * 0.95 + V(0, 0, 0.025));
    }
  } else {
    const double inset = Uniform(rng, 0.0, 0.03);
    for (int sx : {-1, 1}) {
      for (int sy : {-1, 1}) {
        const double x = sx * (w / 2 - leg / 2 - inset), y = sy * (d / 2 - leg / 2 - inset);
        if (leg_style == 0) {
          Box(m, V(leg, leg, leg_top), frame, V(x, y, leg_top / 2));
        } else {
          Cyl(m, 0.3 * leg, 0.3 * leg, leg_top, 0.5 / 0.3, frame, V(x, y, 0));
        }
      }
    }
    if (Chance(rng, 0.5)) {
      for (int sy : {-1, 1}) {
        Box(m, V(w - 2 * inset - leg, 0.015, 0.02), frame, V(0, sy * (d / 2 - leg / 2 - inset), leg_top * 0.3));
      }
    }
  }
  const double by = d / 2 - back_t / 2;
  const int back_style = UniformInt(rng, 0, 2);
  if (back_style == 0) {
    Box(m, V(w, back_t, back_h), back, V(0, by, seat_h + back_h / 2));
  } else if (back_style == 1) {
    // Two posts, a top rail and vertical slats.
    const double rail = Uniform(rng, 0.05, 0.12);
    for (int sx : {-1, 1}) Box(m, V(leg, back_t, back_h), frame, V(sx * (w / 2 - leg / 2), by, seat_h + back_h / 2));
    Box(m, V(w, back_t, rail), frame, V(0, by, seat_h + back_h - rail / 2));
    const int slats = UniformInt(rng, 2, 5);
    const double inner = w - 2 * leg, slat_w = inner / (2 * slats + 1);
    for (int i = 0; i < slats; ++i) {
      Box(m, V(slat_w, back_t * 0.6, back_h - rail), back,
          V(-inner / 2 + slat_w * (2 * i + 1.5), by, seat_h + (back_h - rail) / 2));
    }
  } else {
    // Upholstered back with a rounded top.
    Box(m, V(w * 0.95, back_t * 2, back_h * 0.85), seat, V(0, by - back_t / 2, seat_h + back_h * 0.425));
    Cyl(m, back_t, back_t, w * 0.95, 1.0, seat, V(-w * 0.475, by - back_t / 2, seat_h + back_h * 0.85), RotY(kPi / 2));
  }
  if (Chance(rng, 0.35)) {
    const double arm_z = seat_h + Uniform(rng, 0.18, 0.25);
    for (int sx : {-1, 1}) {
      Box(m, V(0.05, d * 0.85, 0.035), frame, V(sx * (w / 2 - 0.025), -d * 0.05, arm_z));
      Box(m, V(0.03, 0.03, arm_z - seat_h), frame, V(sx * (w / 2 - 0.025), -d * 0.4, seat_h + (arm_z - seat_h) / 2));
    }
  }
}

void MakeBed(Rng& rng, TriangleMesh* m) {
  const double w = Uniform(rng, 1.4, 2.0), l = Uniform(rng, 1.95, 2.15), top = Uniform(rng, 0.5, 0.6);
  const double mattress_h = Uniform(rng, 0.18, 0.28), frame_h = top - mattress_h;
  const uint16_t frame = Paint(m, rng, Chance(rng, 0.6) ? kWood : kFabric, 0.6, 0.05, 0.2);
  const uint16_t mattress = Paint(m, rng, kPastel, 0.7, 0.05, 0.2);
  const uint16_t blanket = Paint(m, rng, kFabric, 0.3, 0.08, 0.3);
  const uint16_t pillow = Chance(rng, 0.5) ? mattress : Paint(m, rng, kPastel, 0.5, 0.03, 0.1);
  if (Chance(rng, 0.5)) {
    Box(m, V(w, l, frame_h), frame, V(0, 0, frame_h / 2));
  } else {
    const double rail = Uniform(rng, 0.1, 0.15), leg_h = frame_h - rail, leg = Uniform(rng, 0.025, 0.045);
    Box(m, V(w, l, rail), frame, V(0, 0, leg_h + rail / 2));
    for (int sx : {-1, 1}) {
      for (int sy : {-1, 1})
        Cyl(m, leg, leg, leg_h, 1.0, frame, V(sx * (w / 2 - leg - 0.02), sy * (l / 2 - leg - 0.02), 0));
    }
  }
  Box(m, V(w - 0.04, l - 0.04, mattress_h), mattress, V(0, 0, frame_h + mattress_h / 2));
  const double blanket_l = l * Uniform(rng, 0.5, 0.75), drape = Uniform(rng, 0.1, mattress_h);
  Box(m, V(w + 0.02, blanket_l, drape + 0.02), blanket,
      V(0, l / 2 - blanket_l / 2 - 0.01, top + 0.02 - (drape + 0.02) / 2));
  const int pillows = w > 1.6 ? 2 : UniformInt(rng, 1, 2);
  const double pillow_w = (w - 0.2) / pillows;
  for (int i = 0; i < pillows; ++i) {
    Ell(m, V(pillow_w * 0.45, Uniform(rng, 0.15, 0.2), Uniform(rng, 0.05, 0.08)), pillow,
        V(-w / 2 + 0.1 + pillow_w * (i + 0.5), -l / 2 + 0.28, top + 0.05));
  }
  const int boards = UniformInt(rng, 0, 2);
  if (boards >= 1) {
    const double t = Uniform(rng, 0.04, 0.08), h = Uniform(rng, 0.9, 1.3);
    Box(m, V(w + 0.04, t, h), frame, V(0, -l / 2 - t / 2, h / 2));
  }
  if (boards == 2) {
    const double t = Uniform(rng, 0.04, 0.08), h = Uniform(rng, 0.45, 0.7);
    Box(m, V(w + 0.04, t, h), frame, V(0, l / 2 + t / 2, h / 2));
  }
}

void MakeToilet(Rng& rng, TriangleMesh* m) {
  const uint16_t ceramic = Paint(m, rng, kCeramic, 0.85, 0.02, 0.06);
  const int seat_style = UniformInt(rng, 0, 2);
  const uint16_t seat = seat_style == 0 ? ceramic : Paint(m, rng, seat_style == 1 ? kWood : kAnyColor, 0.8, 0.02, 0.06);
  const uint16_t metal = Paint(m, rng, kMetal, 1.0, 0.01, 0.02);
  const double seat_h = Uniform(rng, 0.38, 0.43), bowl_rx = Uniform(rng, 0.17, 0.21);
  const double bowl_ry = Chance(rng, 0.5) ? Uniform(rng, 0.23, 0.25) : Uniform(rng, 0.26, 0.3), bowl_y = -Uniform(rng, 0.02, 0.06);
  const double ped_h = seat_h * Uniform(rng, 0.5, 0.65);
  Cyl(m, bowl_rx * Uniform(rng, 0.55, 0.7), bowl_ry * Uniform(rng, 0.6, 0.75), ped_h, Uniform(rng, 0.8, 0.95), ceramic,
      V(0, bowl_y + 0.05, 0));
  const double bowl_bottom = ped_h * 0.7;
  Cyl(m, bowl_rx * 0.7, bowl_ry * 0.7, seat_h - 0.03 - bowl_bottom, 1.0 / 0.7, ceramic, V(0, bowl_y, bowl_bottom));
  Cyl(m, bowl_rx * 1.02, bowl_ry * 1.02, 0.025, 1.0, seat, V(0, bowl_y, seat_h - 0.03));
  // Tank: a box, a rounded tank or a low one.
  const int tank_style = UniformInt(rng, 0, 2);
  const double tank_w = Uniform(rng, 0.36, 0.46), tank_d = Uniform(rng, 0.17, 0.22);
  const double tank_h = tank_style == 2 ? Uniform(rng, 0.22, 0.3) : Uniform(rng, 0.3, 0.42);
  const double tank_y = bowl_y + bowl_ry + tank_d / 2 - 0.04, tank_z = seat_h - 0.05;
  Box(m, V(bowl_rx, tank_d * 0.8, tank_z), ceramic, V(0, tank_y, tank_z / 2));
  if (tank_style == 1) {
    Cyl(m, tank_w / 2, tank_d / 2, tank_h, 1.0, ceramic, V(0, tank_y, tank_z));
  } else {
    Box(m, V(tank_w, tank_d, tank_h), ceramic, V(0, tank_y, tank_z + tank_h / 2));
  }
  Box(m, V(tank_w + 0.02, tank_d + 0.02, 0.03), ceramic, V(0, tank_y, tank_z + tank_h + 0.015));
  Cyl(m, 0.015, 0.015, 0.01, 1.0, metal, V(0, tank_y, tank_z + tank_h + 0.03));
  if (Chance(rng, 0.4)) {
    // Lid up, leaning on the tank.
    Cyl(m, bowl_rx, bowl_ry, 0.02, 1.0, seat, V(0, tank_y - tank_d / 2 - 0.025, seat_h - 0.005 + bowl_ry),
        RotX(-kPi / 2));
  } else {
    Cyl(m, bowl_rx, bowl_ry * 0.98, 0.02, 1.0, seat, V(0, bowl_y, seat_h - 0.005));
  }
}

void MakeCouch(Rng& rng, TriangleMesh* m) {
  const double w = Uniform(rng, 1.6, 2.4), d = Uniform(rng, 0.8, 1.0), h = Uniform(rng, 0.75, 0.9), seat_h = Uniform(rng, 0.4, 0.46);
  const double leg_h = Chance(rng, 0.7) ? Uniform(rng, 0.05, 0.15) : 0.0;
  const bool arms = Chance(rng, 0.85), rounded = Chance(rng, 0.5);
  const double arm_w = arms ? Uniform(rng, 0.1, 0.25) : 0.0, arm_h = Uniform(rng, 0.55, 0.7);
  const double back_t = Uniform(rng, 0.15, 0.25), cushion_t = Uniform(rng, 0.1, 0.16);
  const uint16_t cover = Paint(m, rng, kFabric, 0.5, 0.03, 0.12);
  const uint16_t cushion = Chance(rng, 0.6) ? cover : Paint(m, rng, kFabric, 0.5, 0.03, 0.12);
  const uint16_t legs = Paint(m, rng, Chance(rng, 0.5) ? kWood : kMetal, 0.8, 0.02, 0.05);
  const uint16_t pillow = Paint(m, rng, kBright, 0.3, 0.03, 0.08);
  const double base_top = seat_h - cushion_t;
  Box(m, V(w, d, base_top - leg_h), cover, V(0, 0, leg_h + (base_top - leg_h) / 2));
  Box(m, V(w, back_t, h - leg_h), cover, V(0, d / 2 - back_t / 2, leg_h + (h - leg_h) / 2));
  if (arms) {
    for (int sx : {-1, 1}) {
      const double x = sx * (w / 2 - arm_w / 2);
      if (rounded) {
        const double r = arm_w / 2, body_h = arm_h - leg_h - r;
        Box(m, V(arm_w, d, body_h), cover, V(x, 0, leg_h + body_h / 2));
        Cyl(m, r, r, d, 1.0, cover, V(x, d / 2, leg_h + body_h), RotX(kPi / 2));
      } else {
        Box(m, V(arm_w, d, arm_h - leg_h), cover, V(x, 0, leg_h + (arm_h - leg_h) / 2));
      }
    }
  }
  const double inner = w - 2 * arm_w;
  const int seats = w > 2.0 ? UniformInt(rng, 2, 3) : UniformInt(rng, 1, 2);
  const double cw = inner / seats;
  const bool back_cushions = Chance(rng, 0.5);
  const double bc_t = Uniform(rng, 0.1, 0.16), bc_h = h - seat_h - Uniform(rng, 0.02, 0.1);
  for (int i = 0; i < seats; ++i) {
    const double x = -inner / 2 + cw * (i + 0.5);
    Box(m, V(cw - 0.01, d - back_t - 0.02, cushion_t), cushion, V(x, -back_t / 2, base_top + cushion_t / 2));
    if (back_cushions) Box(m, V(cw - 0.02, bc_t, bc_h), cushion, V(x, d / 2 - back_t - bc_t / 2, seat_h + bc_h / 2));
  }
  if (leg_h > 0.0) {
    const double r = Uniform(rng, 0.015, 0.03);
    for (int sx : {-1, 1}) {
      for (int sy : {-1, 1})
        Cyl(m, r, r, leg_h, Uniform(rng, 1.0, 1.4), legs, V(sx * (w / 2 - 0.06), sy * (d / 2 - 0.06), 0));
    }
  }
  const int pillows = UniformInt(rng, 0, 2);
  for (int i = 0; i < pillows; ++i) {
    const double sx = i == 0 ? -1.0 : 1.0;
    Ell(m, V(0.2, 0.07, 0.18), pillow,
        V(sx * (inner / 2 - 0.25), d / 2 - back_t - (back_cushions ? bc_t : 0.0) - 0.08, seat_h + 0.18), RotX(-0.3));
  }
}

// A pot (frustum, box planter or rimmed cylinder) of top radius `r` and height `h`, with soil.
void AddPot(Rng& rng, TriangleMesh* m, double r, double h) {
  const uint16_t pot =
      Paint(m, rng, Chance(rng, 0.4) ? Palette{12, 28, 0.5, 0.8, 0.45, 0.8} : kAnyColor, 0.6, r * 0.2, r * 0.6);
  const uint16_t soil = Paint(m, rng, Palette{20, 35, 0.4, 0.7, 0.12, 0.3}, 1.0, 0.01, 0.02);
  const int style = UniformInt(rng, 0, 2);
  if (style == 0) {
    const double ratio = Uniform(rng, 0.65, 0.85);
    Cyl(m, r * ratio, r * ratio, h, 1.0 / ratio, pot, V::Zero());
  } else if (style == 1) {
    Box(m, V(2 * r, 2 * r, h), pot, V(0, 0, h / 2));
  } else {
    Cyl(m, r * 0.88, r * 0.88, h * 0.85, 1.0, pot, V::Zero());
    Cyl(m, r, r, h * 0.15, 1.0, pot, V(0, 0, h * 0.85));
  }
  Cyl(m, r * 0.85, r * 0.85, 0.015, 1.0, soil, V(0, 0, h - 0.01));
}

void MakePottedPlant(Rng& rng, TriangleMesh* m) {
  const double height = Uniform(rng, 0.6, 1.3), width = Uniform(rng, 0.4, 0.6), radius = width / 2;
  const double pot_h = std::min(Uniform(rng, 0.2, 0.38), 0.4 * height), pot_r = std::min(Uniform(rng, 0.12, 0.2), radius * 0.8);
  AddPot(rng, m, pot_r, pot_h);
  const uint16_t leaf = Paint(m, rng, kLeaf, 0.5, 0.02, 0.08);
  const uint16_t leaf2 = Paint(m, rng, kLeaf, 0.5, 0.02, 0.08);
  const uint16_t trunk = Paint(m, rng, kWood, 0.7, 0.02, 0.05);
  const double foliage_h = height - pot_h;
  const int style = UniformInt(rng, 0, 3);
  if (style == 0) {
    // Bush: a cluster of leafy balls; the first reaches the full height, the next two the full width.
    const int balls = UniformInt(rng, 5, 9);
    const double a0 = Uniform(rng, 0, 2 * kPi);
    for (int i = 0; i < balls; ++i) {
      const double r = std::min(Uniform(rng, 0.35, 0.5) * radius, foliage_h / 2), rz = r * Uniform(rng, 0.8, 1.2);
      const double a = i == 2 ? a0 + kPi : i == 1 ? a0 : Uniform(rng, 0, 2 * kPi);
      const double dist = i == 0 ? 0.0 : i <= 2 ? radius - r : Uniform(rng, 0.0, radius - r);
      const double z = i == 0 ? height - rz : pot_h + Uniform(rng, r * 0.6, std::max(r * 0.6, foliage_h - rz));
      Ell(m, V(r, r, rz), Chance(rng, 0.5) ? leaf : leaf2, V(dist * std::cos(a), dist * std::sin(a), z));
    }
  } else if (style == 1) {
    // Tree: a trunk and a crown of balls at the top.
    const double r = radius * Uniform(rng, 0.45, 0.6), crown_z = height - r;
    Rod(m, V(0, 0, pot_h - 0.05), V(0, 0, crown_z), Uniform(rng, 0.015, 0.03), 0.012, trunk);
    const int balls = UniformInt(rng, 3, 5);
    for (int i = 0; i < balls; ++i) {
      const double a = 2 * kPi * i / balls + Uniform(rng, -0.3, 0.3), dist = radius - r;
      Ell(m, V(r, r, r * Uniform(rng, 0.7, 1.0)), i % 2 ? leaf : leaf2,
          V(dist * std::cos(a), dist * std::sin(a), crown_z - Uniform(rng, 0.0, 0.3) * foliage_h * 0.3));
    }
  } else if (style == 2) {
    // Leafy: long leaves radiating up and out from the pot, the first one to the full height.
    const int leaves = UniformInt(rng, 6, 11);
    for (int i = 0; i < leaves; ++i) {
      const double a = 2 * kPi * i / leaves + Uniform(rng, -0.2, 0.2);
      const double e = i == 0 ? std::atan2(foliage_h, radius * 0.5) : Uniform(rng, 0.5, 1.3);
      const V dir(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
      const double half = std::min(radius / std::max(std::cos(e), 1e-3), foliage_h / std::sin(e)) / 2;
      Ell(m, V(Uniform(rng, 0.03, 0.06), 0.01, half), i % 2 ? leaf : leaf2, V(0, 0, pot_h) + dir * half,
          Q::FromTwoVectors(V::UnitZ(), dir));
    }
  } else {
    // Upright blades (snake plant) leaning out; the first is full height, the first two reach the full width.
    const int blades = UniformInt(rng, 5, 9);
    const double a0 = Uniform(rng, 0, 2 * kPi);
    for (int i = 0; i < blades; ++i) {
      const double bh = i == 0 ? foliage_h : foliage_h * Uniform(rng, 0.6, 1.0);
      const double a = i <= 1 ? a0 + i * kPi : Uniform(rng, 0, 2 * kPi), reach = (i <= 1 ? 0.9 : Uniform(rng, 0.3, 0.9)) * radius;
      const V base(0.3 * pot_r * std::cos(a), 0.3 * pot_r * std::sin(a), pot_h - 0.02);
      const V dir = V((reach - 0.3 * pot_r) * std::cos(a), (reach - 0.3 * pot_r) * std::sin(a), bh).normalized();
      const double len = bh / dir.z();
      Ell(m, V(Uniform(rng, 0.025, 0.045), 0.01, len / 2), i % 2 ? leaf : leaf2, base + dir * len / 2,
          Q::FromTwoVectors(V::UnitZ(), dir) * RotZ(Uniform(rng, 0, kPi)));
    }
  }
}

void MakeBag(Rng& rng, TriangleMesh* m) {
  const uint16_t body = Paint(m, rng, kFabric, 0.4, 0.01, 0.04);
  const uint16_t trim = Paint(m, rng, kAnyColor, 0.7, 0.01, 0.03);
  const int style = UniformInt(rng, 0, 3);
  if (style == 0) {
    // Tote with two strap handles.
    const double w = Uniform(rng, 0.32, 0.45), d = Uniform(rng, 0.1, 0.18), h = Uniform(rng, 0.28, 0.4);
    FrustumBox(m, {w * Uniform(rng, 0.8, 1.0), d}, {w, d * 0.9}, h, body, V::Zero());
    const double hx = w * Uniform(rng, 0.18, 0.3), hz = Uniform(rng, 0.1, 0.2), hr = Uniform(rng, 0.006, 0.012);
    for (int sy : {-1, 1}) Arc(m, V(0, sy * d * 0.3, h), V::UnitX(), V::UnitZ(), hx, hz, hr, trim);
  } else if (style == 1) {
    // Backpack: rounded body, front pocket, shoulder straps and a top loop.
    const double w = Uniform(rng, 0.26, 0.34), d = Uniform(rng, 0.14, 0.22), h = Uniform(rng, 0.36, 0.48), hb = h - w * 0.3;
    Box(m, V(w, d, hb), body, V(0, 0, hb / 2));
    Ell(m, V(w / 2, d / 2, w * 0.3), body, V(0, 0, hb));
    Box(m, V(w * 0.75, d * 0.3, h * 0.35), trim, V(0, -d / 2 - d * 0.15 + 0.005, h * 0.25));
    for (int sx : {-1, 1})
      Rod(m, V(sx * w * 0.25, d / 2 + 0.012, 0.05), V(sx * w * 0.25, d / 2 + 0.012, hb), 0.012, 0.012, trim);
    Arc(m, V(0, 0, h - 0.01), V::UnitX(), V::UnitZ(), 0.04, 0.04, 0.006, trim);
  } else if (style == 2) {
    // Duffel: a lying cylinder with end bands and handles over the top.
    const double len = Uniform(rng, 0.45, 0.7), r = Uniform(rng, 0.12, 0.18), ry = r * Uniform(rng, 0.85, 1.0);
    Cyl(m, r, ry, len, 1.0, body, V(-len / 2, 0, r), RotY(kPi / 2));
    for (double x : {-len / 2 + 0.05, len / 2 - 0.08}) {
      Cyl(m, r * 1.02, ry * 1.02, 0.03, 1.0, trim, V(x, 0, r * 1.02), RotY(kPi / 2));
    }
    const double hx = len * 0.2, hz = Uniform(rng, 0.08, 0.14);
    for (int sy : {-1, 1}) Arc(m, V(0, sy * ry * 0.3, 2 * r * 0.95), V::UnitX(), V::UnitZ(), hx, hz, 0.01, trim);
  } else {
    // Handbag: a trapezoid with a flap, a clasp and one handle.
    const double w = Uniform(rng, 0.25, 0.35), d = Uniform(rng, 0.08, 0.13), h = Uniform(rng, 0.16, 0.25);
    FrustumBox(m, {w, d}, {w * Uniform(rng, 0.7, 0.9), d * 0.6}, h, body, V::Zero());
    Box(m, V(w * 0.75, 0.01, h * 0.4), trim, V(0, -0.34 * d - 0.005, h * 0.78));
    Box(m, V(0.025, 0.012, 0.02), trim, V(0, -0.34 * d - 0.012, h * 0.6));
    Arc(m, V(0, 0, h), V::UnitX(), V::UnitZ(), w * Uniform(rng, 0.25, 0.35), Uniform(rng, 0.08, 0.15), 0.008, trim);
  }
}

void MakeFigurine(Rng& rng, TriangleMesh* m) {
  const int finish = UniformInt(rng, 0, 2);
  const Palette& palette = finish == 0 ? kBronze : finish == 1 ? kCeramic : kBright;
  const uint16_t statue = Paint(m, rng, palette, 0.6, 0.005, 0.02);
  const uint16_t detail = finish == 2 ? Paint(m, rng, kBright, 0.7, 0.005, 0.02) : statue;
  const uint16_t base = Paint(m, rng, Chance(rng, 0.5) ? kWood : kDark, 0.7, 0.01, 0.03);
  const double plinth = Uniform(rng, 0.015, 0.04);
  if (Chance(rng, 0.5)) {
    const double r = Uniform(rng, 0.04, 0.07);
    Cyl(m, r, r, plinth, Uniform(rng, 0.85, 1.0), base, V::Zero());
  } else {
    Box(m, V(Uniform(rng, 0.07, 0.14), Uniform(rng, 0.06, 0.12), plinth), base, V(0, 0, plinth / 2));
  }
  const int style = UniformInt(rng, 0, 3);
  if (style == 0) {
    // Standing person with a random arm pose.
    const double h = Uniform(rng, 0.16, 0.28), head = h * Uniform(rng, 0.06, 0.09), leg = h * Uniform(rng, 0.42, 0.5);
    const double hip = h * Uniform(rng, 0.08, 0.12), torso = h - leg - 2 * head, stance = Uniform(rng, 0.0, 0.03);
    for (int sx : {-1, 1})
      Rod(m, V(sx * (hip / 2 + stance), 0, plinth), V(sx * hip / 2, 0, plinth + leg), 0.008, 0.011, statue);
    Ell(m, V(hip * Uniform(rng, 0.7, 1.0), hip * 0.5, torso / 2), detail, V(0, 0, plinth + leg + torso / 2));
    Ell(m, V(head, head, head * 1.1), statue, V(0, 0, plinth + leg + torso + head));
    const V shoulder(hip * 0.75, 0, plinth + leg + torso * 0.88);
    for (int sx : {-1, 1}) {
      const double a = Uniform(rng, 0.1, 2.8);
      const V s(sx * shoulder.x(), 0, shoulder.z());
      Rod(m, s, s + torso * 0.9 * V(sx * std::sin(a), 0, -std::cos(a)), 0.007, 0.006, statue);
    }
    if (Chance(rng, 0.4))
      Cyl(m, head * 1.1, head * 1.1, head * 0.8, Uniform(rng, 0.0, 1.0), detail, V(0, 0, plinth + leg + torso + head * 1.7));
  } else if (style == 1) {
    // Four-legged animal.
    const double l = Uniform(rng, 0.08, 0.14), bw = l * Uniform(rng, 0.2, 0.3), bh = l * Uniform(rng, 0.2, 0.3),
                 leg = l * Uniform(rng, 0.3, 0.6);
    const double z = plinth + leg + bh * 0.6;
    Ell(m, V(l / 2, bw, bh), statue, V(0, 0, z));
    for (int sx : {-1, 1}) {
      for (int sy : {-1, 1})
        Rod(m, V(sx * l * 0.35, sy * bw * 0.6, plinth), V(sx * l * 0.35, sy * bw * 0.6, z), 0.006, 0.009, statue);
    }
    const double head = bw * Uniform(rng, 0.7, 1.1);
    const V head_c(l / 2 + head * 0.5, 0, z + bh + head * Uniform(rng, 0.2, 0.8));
    Ell(m, V(head * 1.2, head * 0.8, head * 0.8), detail, head_c);
    for (int sy : {-1, 1})
      Cyl(m, head * 0.3, head * 0.3, head * 0.6, 0.0, statue, head_c + V(-head * 0.3, sy * head * 0.4, head * 0.6));
    Rod(m, V(-l / 2, 0, z), V(-l / 2 - l * 0.3, 0, z + Uniform(rng, -0.5, 1.0) * bh), 0.005, 0.002, statue);
  } else if (style == 2) {
    // Bust on a column.
    const double column = Uniform(rng, 0.04, 0.1), cr = Uniform(rng, 0.02, 0.03);
    Cyl(m, cr, cr, column, 1.0, base, V(0, 0, plinth));
    const double sw = Uniform(rng, 0.05, 0.07), z = plinth + column;
    Ell(m, V(sw, Uniform(rng, 0.03, 0.04), Uniform(rng, 0.03, 0.05)), statue, V(0, 0, z + 0.02));
    Cyl(m, 0.012, 0.012, 0.04, 1.0, statue, V(0, 0, z + 0.04));
    const double head = Uniform(rng, 0.028, 0.04);
    Ell(m, V(head, head * 1.1, head * 1.25), detail, V(0, 0, z + 0.08 + head));
  } else {
    // Abstract stack of rounded and square pieces.
    const int pieces = UniformInt(rng, 3, 5);
    double z = plinth;
    for (int i = 0; i < pieces; ++i) {
      const V size(Uniform(rng, 0.03, 0.08), Uniform(rng, 0.03, 0.08), Uniform(rng, 0.03, 0.07));
      const V c(Uniform(rng, -0.01, 0.01), Uniform(rng, -0.01, 0.01), z + size.z() / 2);
      if (Chance(rng, 0.5)) {
        Ell(m, size / 2, i % 2 ? detail : statue, c);
      } else {
        Box(m, size, i % 2 ? detail : statue, c, RotZ(Uniform(rng, 0, kPi)));
      }
      z += size.z() * 0.9;
    }
  }
}

void MakePlant(Rng& rng, TriangleMesh* m) {
  const double pot_r = Uniform(rng, 0.04, 0.07), pot_h = Uniform(rng, 0.05, 0.1);
  AddPot(rng, m, pot_r, pot_h);
  const uint16_t green = Paint(m, rng, kLeaf, 0.5, 0.005, 0.02);
  const uint16_t green2 = Paint(m, rng, kLeaf, 0.6, 0.005, 0.02);
  const int style = UniformInt(rng, 0, 3);
  if (style == 0) {
    // Succulent rosette: layers of fleshy leaves opening outwards.
    const int layers = UniformInt(rng, 2, 3);
    for (int k = 0; k < layers; ++k) {
      const int leaves = UniformInt(rng, 6, 10);
      const double len = Uniform(rng, 0.04, 0.08) * (1.0 - 0.25 * k), e = 0.3 + 0.35 * k;
      for (int i = 0; i < leaves; ++i) {
        const double a = 2 * kPi * (i + 0.5 * k) / leaves;
        const V dir(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
        Ell(m, V(len * 0.3, len * 0.15, len / 2), k % 2 ? green2 : green, V(0, 0, pot_h + 0.01 * k) + dir * len / 2,
            Q::FromTwoVectors(V::UnitZ(), dir));
      }
    }
  } else if (style == 1) {
    // Flowers on stems.
    const uint16_t petal = Paint(m, rng, kBright, 0.8, 0.005, 0.01);
    const uint16_t heart = Paint(m, rng, Palette{40, 60, 0.6, 1.0, 0.6, 1.0}, 1.0, 0.005, 0.01);
    const int stems = UniformInt(rng, 1, 3);
    const int petals = UniformInt(rng, 5, 8);
    for (int s = 0; s < stems; ++s) {
      const double a = 2 * kPi * s / stems, lean = stems == 1 ? 0.0 : Uniform(rng, 0.02, 0.05);
      const V top(lean * std::cos(a), lean * std::sin(a), pot_h + Uniform(rng, 0.12, 0.3));
      Rod(m, V(0, 0, pot_h - 0.01), top, 0.003, 0.003, green);
      Ell(m, V(0.02, 0.008, 0.004), green2, (V(0, 0, pot_h) + top) / 2 + V(0.015, 0, 0), RotY(-0.4));
      const double pr = Uniform(rng, 0.015, 0.03);
      for (int p = 0; p < petals; ++p) {
        const double b = 2 * kPi * p / petals;
        Ell(m, V(pr, pr * 0.45, 0.004), petal, top + V(pr * std::cos(b), pr * std::sin(b), 0), RotZ(b));
      }
      Ell(m, V(pr * 0.45, pr * 0.45, pr * 0.3), heart, top + V(0, 0, 0.003));
    }
  } else if (style == 2) {
    // Grass tuft: thin blades leaning outwards.
    const int blades = UniformInt(rng, 10, 18);
    for (int i = 0; i < blades; ++i) {
      const double a = Uniform(rng, 0, 2 * kPi), e = kPi / 2 - Uniform(rng, 0.0, 0.6), len = Uniform(rng, 0.1, 0.25);
      const V dir(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
      Ell(m, V(0.006, 0.002, len / 2), i % 2 ? green : green2, V(0, 0, pot_h) + dir * len / 2,
          Q::FromTwoVectors(V::UnitZ(), dir) * RotZ(a));
    }
  } else {
    // Cactus: a column with arms and a flower on top.
    const double r = Uniform(rng, 0.025, 0.045), h = Uniform(rng, 0.1, 0.25);
    Cyl(m, r, r, h, 1.0, green, V(0, 0, pot_h - 0.01));
    Ell(m, V(r, r, r * 0.8), green, V(0, 0, pot_h - 0.01 + h));
    const int arms = UniformInt(rng, 0, 2);
    for (int i = 0; i < arms; ++i) {
      const double sx = i == 0 ? 1.0 : -1.0, z = pot_h + h * Uniform(rng, 0.3, 0.6), ar = r * 0.55;
      const V elbow(sx * (r + 0.03), 0, z);
      Rod(m, V(0, 0, z), elbow, ar, ar, green);
      Rod(m, elbow, elbow + V(0, 0, Uniform(rng, 0.03, 0.08)), ar, ar * 0.9, green);
    }
    if (Chance(rng, 0.5))
      Ell(m, V(r * 0.5, r * 0.5, r * 0.3), Paint(m, rng, kBright, 1.0, 0.01, 0.02), V(0, 0, pot_h + h + r * 0.7));
  }
}

void MakePuzzleToy(Rng& rng, TriangleMesh* m) {
  const int style = UniformInt(rng, 0, 3);
  std::vector<uint16_t> colors;
  const int num_colors = UniformInt(rng, 3, 6);
  for (int i = 0; i < num_colors; ++i) colors.push_back(Paint(m, rng, kBright, 0.85, 0.005, 0.02));
  auto pick = [&]() { return colors[UniformInt(rng, 0, num_colors - 1)]; };
  if (style == 0) {
    // Twisty cube of n x n x n cubies.
    const int n = UniformInt(rng, 2, 4);
    const double c = Uniform(rng, 0.015, 0.025), pitch = c * 1.06;
    const uint16_t core = Paint(m, rng, kDark, 1.0, 0.01, 0.02);
    Box(m, V::Constant(n * pitch * 0.98), core, V(0, 0, n * pitch / 2));
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        for (int k = 0; k < n; ++k) {
          if (i > 0 && i < n - 1 && j > 0 && j < n - 1 && k > 0 && k < n - 1) continue;
          Box(m, V::Constant(c), pick(),
              V((i - (n - 1) / 2.0) * pitch, (j - (n - 1) / 2.0) * pitch, (k + 0.5) * pitch));
        }
      }
    }
  } else if (style == 1) {
    // Stacking rings on a pole.
    const double r0 = Uniform(rng, 0.05, 0.07), base_h = 0.015;
    const uint16_t wood = Paint(m, rng, kWood, 0.7, 0.01, 0.03);
    Cyl(m, r0, r0, base_h, 1.0, wood, V::Zero());
    const int rings = UniformInt(rng, 4, 7);
    const double t = Uniform(rng, 0.018, 0.028);
    Cyl(m, 0.008, 0.008, rings * t + 0.02, 1.0, wood, V(0, 0, base_h));
    for (int i = 0; i < rings; ++i) {
      const double r = r0 * (0.95 - 0.5 * i / std::max(1, rings - 1));
      Cyl(m, r, r, t * 0.95, Uniform(rng, 0.85, 1.0), pick(), V(0, 0, base_h + i * t));
    }
    Ell(m, V::Constant(0.014), pick(), V(0, 0, base_h + rings * t + 0.02));
  } else if (style == 2) {
    // Shape sorter: a patterned box with shapes on top.
    const double s = Uniform(rng, 0.12, 0.18), h = s * Uniform(rng, 0.6, 1.0);
    const uint16_t box = Paint(m, rng, kBright, 0.2, 0.01, 0.04);
    Box(m, V(s, s * Uniform(rng, 0.8, 1.0), h), box, V(0, 0, h / 2));
    const int shapes = UniformInt(rng, 3, 4);
    for (int i = 0; i < shapes; ++i) {
      const double a = 2 * kPi * i / shapes, q = s * 0.25;
      const V at(q * std::cos(a), q * std::sin(a), h);
      const double size = s * Uniform(rng, 0.12, 0.2);
      const int kind = UniformInt(rng, 0, 2);
      if (kind == 0) {
        Cyl(m, size / 2, size / 2, size, 1.0, pick(), at);
      } else if (kind == 1) {
        Box(m, V::Constant(size), pick(), at + V(0, 0, size / 2), RotZ(Uniform(rng, 0, kPi)));
      } else {
        AddCylinder(m, static_cast<float>(size / 2), static_cast<float>(size * 0.3), static_cast<float>(size),
                    UniformInt(rng, 3, 6), pick(), Rigid3d(Q::Identity(), at));
      }
    }
  } else {
    // Block tower: layers of three blocks in alternating directions, some pulled out.
    const int layers = UniformInt(rng, 5, 10);
    const double len = Uniform(rng, 0.06, 0.08), bw = len / 3, bh = Uniform(rng, 0.012, 0.018);
    const bool colored = Chance(rng, 0.5);
    const uint16_t wood = Paint(m, rng, kWood, 0.5, 0.005, 0.02);
    for (int k = 0; k < layers; ++k) {
      const bool along_x = k % 2 == 0;
      for (int i = 0; i < 3; ++i) {
        if (k > 0 && i != 1 && Chance(rng, 0.2)) continue;
        const double offset = (i - 1) * bw;
        const V c = along_x ? V(0, offset, (k + 0.5) * bh) : V(offset, 0, (k + 0.5) * bh);
        Box(m, along_x ? V(len, bw * 0.96, bh * 0.98) : V(bw * 0.96, len, bh * 0.98), colored ? pick() : wood, c);
      }
    }
  }
}

// A wheel of radius r and width `tw` touching the ground, on the side `sy` of a body of half width `half_w`.
void Wheel(TriangleMesh* m, double x, int sy, double half_w, double r, double tw, uint16_t tyre, uint16_t hub) {
  // Rotated by +90 degrees about x, a cylinder runs from its base towards -y.
  const double outer = sy > 0 ? half_w + 0.7 * tw : -half_w - 0.7 * tw;
  const double base = sy > 0 ? outer : -half_w + 0.3 * tw;
  Cyl(m, r, r, tw, 1.0, tyre, V(x, base, r), RotX(kPi / 2));
  Cyl(m, r * 0.5, r * 0.5, 0.004, 1.0, hub, V(x, sy > 0 ? outer + 0.004 : outer, r), RotX(kPi / 2));
}

void MakeVehicleToy(Rng& rng, TriangleMesh* m) {
  const uint16_t body = Paint(m, rng, kBright, 0.6, 0.01, 0.03);
  const uint16_t second = Paint(m, rng, kAnyColor, 0.6, 0.01, 0.03);
  const uint16_t tyre = Paint(m, rng, kDark, 1.0, 0.01, 0.02);
  const uint16_t hub = Paint(m, rng, kMetal, 1.0, 0.01, 0.02);
  const uint16_t glass = Paint(m, rng, kGlass, 1.0, 0.01, 0.02);
  const uint16_t light = Paint(m, rng, Palette{45, 60, 0.2, 0.6, 0.85, 1.0}, 1.0, 0.01, 0.02);
  const int style = UniformInt(rng, 0, 3);
  if (style == 0) {
    // Car: chassis, glass cabin with a roof, headlights, four wheels.
    const double l = Uniform(rng, 0.14, 0.22), w = l * Uniform(rng, 0.4, 0.5), r = l * Uniform(rng, 0.1, 0.14), tw = r * 0.6;
    const double ch = l * Uniform(rng, 0.16, 0.22), z0 = r * 0.6;
    Box(m, V(l, w, ch), body, V(0, 0, z0 + ch / 2));
    const double cab_h = l * Uniform(rng, 0.14, 0.2), cab_x = l * Uniform(rng, -0.1, 0.05), roof_l = l * Uniform(rng, 0.3, 0.45);
    FrustumBox(m, {l * Uniform(rng, 0.45, 0.6), w * 0.9}, {roof_l, w * 0.75}, cab_h, glass, V(cab_x, 0, z0 + ch));
    Box(m, V(roof_l, w * 0.76, 0.004), body, V(cab_x, 0, z0 + ch + cab_h));
    for (int sy : {-1, 1}) Box(m, V(0.004, w * 0.2, ch * 0.25), light, V(l / 2, sy * w * 0.3, z0 + ch * 0.6));
    const double ax = l * Uniform(rng, 0.3, 0.36);
    for (double x : {-ax, ax}) {
      for (int sy : {-1, 1}) Wheel(m, x, sy, w / 2, r, tw, tyre, hub);
    }
  } else if (style == 1) {
    // Truck: cab in front, cargo box or flatbed behind, six wheels.
    const double l = Uniform(rng, 0.18, 0.3), w = l * Uniform(rng, 0.3, 0.4), r = l * Uniform(rng, 0.07, 0.1), tw = r * 0.7, z0 = r * 0.7;
    const double cab_l = l * Uniform(rng, 0.25, 0.32), cab_h = w * Uniform(rng, 0.9, 1.2);
    Box(m, V(cab_l, w, cab_h), body, V(l / 2 - cab_l / 2, 0, z0 + cab_h / 2));
    Box(m, V(0.004, w * 0.8, cab_h * 0.35), glass, V(l / 2, 0, z0 + cab_h * 0.7));
    const double bed_l = l - cab_l - 0.005;
    Box(m, V(bed_l, w, 0.01), second, V(-l / 2 + bed_l / 2, 0, z0 + 0.005));
    if (Chance(rng, 0.7)) {
      const double cargo_h = cab_h * Uniform(rng, 1.0, 1.4);
      Box(m, V(bed_l, w * 1.05, cargo_h), second, V(-l / 2 + bed_l / 2, 0, z0 + 0.01 + cargo_h / 2));
    }
    for (double x : {l / 2 - cab_l / 2, -l * 0.2, -l * 0.38}) {
      for (int sy : {-1, 1}) Wheel(m, x, sy, w / 2, r, tw, tyre, hub);
    }
  } else if (style == 2) {
    // Bus: a long body with a band of windows.
    const double l = Uniform(rng, 0.2, 0.3), w = l * Uniform(rng, 0.25, 0.32), h = w * Uniform(rng, 1.0, 1.3), r = l * Uniform(rng, 0.06, 0.08);
    const double tw = r * 0.7, z0 = r * 0.7;
    Box(m, V(l, w, h), body, V(0, 0, z0 + h / 2));
    Box(m, V(l * 0.9, w + 0.004, h * 0.28), glass, V(0, 0, z0 + h * 0.68));
    Box(m, V(l * 0.98, w + 0.002, h * 0.08), second, V(0, 0, z0 + h * 0.35));
    for (double x : {-l * 0.32, l * 0.32}) {
      for (int sy : {-1, 1}) Wheel(m, x, sy, w / 2, r, tw, tyre, hub);
    }
  } else {
    // Tractor: big rear wheels, small front wheels, bonnet, open cabin and exhaust.
    const double l = Uniform(rng, 0.14, 0.2), track = l * Uniform(rng, 0.55, 0.7), rr = l * Uniform(rng, 0.22, 0.28);
    const double rf = rr * Uniform(rng, 0.45, 0.6), bw = track * 0.5;
    const double bonnet_h = rr * Uniform(rng, 0.7, 1.0), z0 = rf * 1.2;
    Box(m, V(l * 0.75, bw, bonnet_h), body, V(l * 0.1, 0, z0 + bonnet_h / 2));
    const double cab_x = -l * 0.28, cab_h = rr * Uniform(rng, 1.2, 1.6), cab_w = track * 0.7;
    for (int sx : {-1, 1}) {
      for (int sy : {-1, 1}) {
        Rod(m, V(cab_x + sx * l * 0.12, sy * cab_w / 2, z0),
            V(cab_x + sx * l * 0.12, sy * cab_w / 2, z0 + bonnet_h + cab_h), 0.003, 0.003, second);
      }
    }
    Box(m, V(l * 0.3, cab_w + 0.01, 0.008), second, V(cab_x, 0, z0 + bonnet_h + cab_h));
    Rod(m, V(l * 0.3, 0, z0 + bonnet_h), V(l * 0.3, 0, z0 + bonnet_h + rr * 0.8), 0.005, 0.005, hub);
    for (int sy : {-1, 1}) {
      Wheel(m, cab_x, sy, track / 2, rr, rr * 0.6, tyre, hub);
      Wheel(m, l * 0.38, sy, bw / 2, rf, rf * 0.6, tyre, hub);
    }
  }
}

// A band label around a cylinder of radius r from height z over `h`.
void Label(TriangleMesh* m, uint16_t mat, double r, double z, double h) {
  Cyl(m, r * 1.02, r * 1.02, h, 1.0, mat, V(0, 0, z));
}

void MakeLotion(Rng& rng, TriangleMesh* m) {
  const uint16_t bottle = Paint(m, rng, Chance(rng, 0.5) ? kPastel : kAnyColor, 0.7, 0.005, 0.02);
  const uint16_t cap = Paint(m, rng, kAnyColor, 0.9, 0.005, 0.01);
  const uint16_t label = Paint(m, rng, kAnyColor, 0.2, 0.004, 0.015);
  const int style = UniformInt(rng, 0, 3);
  if (style == 0) {
    // Round bottle with shoulder, neck and cap.
    const double r = Uniform(rng, 0.022, 0.035), h = Uniform(rng, 0.1, 0.18);
    Cyl(m, r, r, h * 0.8, 1.0, bottle, V::Zero());
    Cyl(m, r, r, h * 0.1, Uniform(rng, 0.4, 0.6), bottle, V(0, 0, h * 0.8));
    Cyl(m, r * 0.35, r * 0.35, h * 0.04, 1.0, bottle, V(0, 0, h * 0.9));
    Cyl(m, r * Uniform(rng, 0.45, 0.8), r * Uniform(rng, 0.45, 0.8), h * Uniform(rng, 0.08, 0.15), Uniform(rng, 0.85, 1.0), cap,
        V(0, 0, h * 0.94));
    Label(m, label, r, h * 0.2, h * Uniform(rng, 0.3, 0.5));
  } else if (style == 1) {
    // Oval bottle with a pump.
    const double rx = Uniform(rng, 0.03, 0.045), ry = rx * Uniform(rng, 0.5, 0.75), h = Uniform(rng, 0.1, 0.17);
    Cyl(m, rx, ry, h, 1.0, bottle, V::Zero());
    Cyl(m, rx * 1.02, ry * 1.02, h * Uniform(rng, 0.3, 0.5), 1.0, label, V(0, 0, h * 0.2));
    Cyl(m, 0.012, 0.012, 0.012, 1.0, cap, V(0, 0, h));
    const double stem = Uniform(rng, 0.015, 0.03);
    Cyl(m, 0.004, 0.004, stem, 1.0, cap, V(0, 0, h + 0.012));
    Box(m, V(0.016, 0.016, 0.01), cap, V(0, 0, h + 0.012 + stem + 0.005));
    const double nozzle = Uniform(rng, 0.02, 0.03);
    Box(m, V(nozzle, 0.006, 0.006), cap, V(nozzle / 2 + 0.008, 0, h + 0.012 + stem + 0.006));
  } else if (style == 2) {
    // Tube standing on its cap, flattened and crimped at the top.
    const double cr = Uniform(rng, 0.012, 0.018), ch = Uniform(rng, 0.012, 0.02), h = Uniform(rng, 0.1, 0.17), tw = Uniform(rng, 0.04, 0.06);
    Cyl(m, cr, cr, ch, 1.0, cap, V::Zero());
    FrustumBox(m, {cr * 2.6, cr * 2.6}, {tw, 0.006}, h, Chance(rng, 0.5) ? bottle : label, V(0, 0, ch));
    Box(m, V(tw, 0.008, 0.01), bottle, V(0, 0, ch + h));
  } else {
    // Jar with a lid.
    const double r = Uniform(rng, 0.035, 0.05), h = Uniform(rng, 0.035, 0.06);
    Cyl(m, r, r, h, 1.0, bottle, V::Zero());
    Cyl(m, r * 1.03, r * 1.03, h * Uniform(rng, 0.3, 0.45), 1.0, cap, V(0, 0, h));
    Label(m, label, r, h * 0.15, h * 0.6);
  }
}

void MakeDollToy(Rng& rng, TriangleMesh* m) {
  const int style = UniformInt(rng, 0, 3);
  const uint16_t cloth = Paint(m, rng, Chance(rng, 0.5) ? kBright : kFabric, 0.4, 0.005, 0.02);
  const uint16_t cloth2 = Paint(m, rng, kFabric, 0.6, 0.005, 0.02);
  const uint16_t dark = Paint(m, rng, kDark, 1.0, 0.01, 0.02);
  if (style == 0 || style == 2) {
    const uint16_t skin = Paint(m, rng, kSkin, 0.95, 0.01, 0.02);
    const uint16_t hair = Paint(m, rng, Chance(rng, 0.8) ? kHair : kBright, 0.8, 0.005, 0.01);
    const double h = Uniform(rng, 0.2, 0.35), leg = h * Uniform(rng, 0.35, 0.42), head = h * Uniform(rng, 0.1, 0.14);
    const double torso = h - leg - 2 * head, hip = h * Uniform(rng, 0.06, 0.09);
    if (style == 0) {
      // Doll: round limbs, a dress or a top with trousers, hair.
      const bool dress = Chance(rng, 0.5);
      for (int sx : {-1, 1}) {
        Rod(m, V(sx * hip / 2, 0, 0.008), V(sx * hip / 2, 0, leg), 0.01, 0.012, dress ? skin : cloth2);
        Ell(m, V(0.016, 0.01, 0.008), dark, V(sx * hip / 2, -0.005, 0.008));
      }
      if (dress) {
        Cyl(m, hip * 1.6, hip * 1.4, torso, 0.45, cloth, V(0, 0, leg * 0.75));
      } else {
        Ell(m, V(hip * 1.1, hip * 0.7, torso / 2), cloth, V(0, 0, leg + torso / 2));
      }
      for (int sx : {-1, 1}) {
        const double a = Uniform(rng, 0.1, 0.8);
        const V s(sx * hip * 1.1, 0, leg + torso * 0.85);
        Rod(m, s, s + torso * 0.85 * V(sx * std::sin(a), 0, -std::cos(a)), 0.008, 0.007, skin);
      }
      const V hc(0, 0, leg + torso + head);
      Ell(m, V(head, head, head), skin, hc);
      Ell(m, V(head * 1.08, head * 1.08, head * 0.8), hair, hc + V(0, head * 0.15, head * 0.3));
      if (Chance(rng, 0.5)) {
        for (int sx : {-1, 1}) Ell(m, V::Constant(head * 0.35), hair, hc + V(sx * head * 1.05, head * 0.3, head * 0.1));
      }
    } else {
      // Action figure: blocky limbs, a belt and a square head.
      for (int sx : {-1, 1}) {
        Box(m, V(hip * 0.9, hip * 0.9, leg), cloth2, V(sx * hip * 0.5, 0, leg / 2));
        Box(m, V(hip * 0.7, hip * 0.7, torso * 0.9), skin, V(sx * hip * 1.45, 0, leg + torso * 0.45));
      }
      Box(m, V(hip * 2.2, hip * 1.2, torso), cloth, V(0, 0, leg + torso / 2));
      Box(m, V(hip * 2.25, hip * 1.25, torso * 0.12), dark, V(0, 0, leg + torso * 0.08));
      Box(m, V::Constant(head * 1.6), skin, V(0, 0, leg + torso + head * 0.8));
      Box(m, V(head * 1.7, head * 1.7, head * 0.5), hair, V(0, 0, leg + torso + head * 1.6));
    }
  } else {
    // Plush animal sitting: a teddy bear (round ears) or a bunny (long ears).
    const uint16_t fur = Paint(m, rng, Chance(rng, 0.6) ? kWood : kPastel, 0.5, 0.003, 0.01);
    const double b = Uniform(rng, 0.06, 0.1), head = b * Uniform(rng, 0.65, 0.8);
    Ell(m, V(b, b * 0.8, b * 1.15), fur, V(0, 0, b * 1.15));
    const V hc(0, 0, b * 2.15 + head * 0.8);
    Ell(m, V::Constant(head), fur, hc);
    Ell(m, V(head * 0.45, head * 0.4, head * 0.32), cloth2, hc + V(0, -head * 0.85, -head * 0.2));
    Ell(m, V::Constant(head * 0.12), dark, hc + V(0, -head * 1.2, -head * 0.1));
    for (int sx : {-1, 1}) {
      if (style == 1) {
        Ell(m, V(head * 0.3, head * 0.15, head * 0.3), fur, hc + V(sx * head * 0.7, 0, head * 0.7));
      } else {
        Ell(m, V(head * 0.22, head * 0.1, head * Uniform(rng, 0.8, 1.1)), fur, hc + V(sx * head * 0.4, 0, head * 1.6),
            RotY(sx * 0.2));
      }
      Ell(m, V(b * 0.28, b * 0.28, b * 0.6), fur, V(sx * b * 0.95, -b * 0.2, b * 1.3), RotY(sx * 0.5));
      Ell(m, V(b * 0.3, b * 0.65, b * 0.3), fur, V(sx * b * 0.55, -b * 0.8, b * 0.3));
    }
    if (Chance(rng, 0.5)) Box(m, V(b * 1.2, b * 0.3, b * 0.15), cloth, V(0, -b * 0.6, b * 2.1), RotX(0.3));
  }
}

void MakeCartridge(Rng& rng, TriangleMesh* m) {
  const uint16_t shell = Paint(m, rng, Chance(rng, 0.5) ? kDark : kAnyColor, 0.8, 0.005, 0.02);
  const uint16_t label = Paint(m, rng, kBright, 0.1, 0.005, 0.02);
  const uint16_t metal = Paint(m, rng, kMetal, 1.0, 0.01, 0.02);
  const int style = UniformInt(rng, 0, 3);
  if (style == 0) {
    // Game cartridge, standing or lying flat: shell, label, grip ridges, contacts.
    const double w = Uniform(rng, 0.1, 0.14), t = Uniform(rng, 0.015, 0.025), h = Uniform(rng, 0.07, 0.12), pins = 0.008;
    Box(m, V(w * 0.8, t * 0.6, pins), metal, V(0, 0, pins / 2));
    Box(m, V(w, t, h), shell, V(0, 0, pins + h / 2));
    Box(m, V(w * 0.8, 0.002, h * 0.55), label, V(0, -t / 2 - 0.001, pins + h * 0.6));
    const int ridges = UniformInt(rng, 3, 5);
    for (int i = 0; i < ridges; ++i)
      Box(m, V(w * 0.6, 0.003, 0.003), shell, V(0, t / 2 + 0.0015, pins + h * (0.7 + 0.05 * i)));
    if (Chance(rng, 0.5)) RotateAll(m, RotX(kPi / 2));
  } else if (style == 1) {
    // Ink cartridge: body, nozzle and label.
    const double w = Uniform(rng, 0.03, 0.05), d = Uniform(rng, 0.04, 0.07), h = Uniform(rng, 0.05, 0.08), nozzle = 0.01;
    FrustumBox(m, {w * 0.4, d * 0.4}, {w * 0.8, d * 0.8}, nozzle, metal, V::Zero());
    Box(m, V(w, d, h), shell, V(0, 0, nozzle + h / 2));
    Box(m, V(0.002, d * 0.8, h * 0.6), label, V(w / 2 + 0.001, 0, nozzle + h * 0.5));
    Box(m, V(w * 0.6, d * 0.3, 0.006), label, V(0, d * 0.2, nozzle + h + 0.003));
  } else if (style == 2) {
    // Retail package standing: printed box, window and hang tab.
    const double w = Uniform(rng, 0.08, 0.12), d = Uniform(rng, 0.025, 0.045), h = Uniform(rng, 0.12, 0.18);
    const uint16_t glass = Paint(m, rng, kGlass, 1.0, 0.01, 0.02);
    Box(m, V(w, d, h), label, V(0, 0, h / 2));
    Box(m, V(w * 0.6, 0.002, h * 0.4), glass, V(0, -d / 2 - 0.001, h * 0.45));
    Box(m, V(w * 0.4, 0.003, h * 0.15), shell, V(0, 0, h + h * 0.075));
  } else {
    // Toner cartridge: a long body with a drum, end caps and a handle.
    const double l = Uniform(rng, 0.25, 0.35), d = Uniform(rng, 0.06, 0.09), h = Uniform(rng, 0.06, 0.1), r = std::min(d, h) * 0.3;
    Box(m, V(l, d, h), shell, V(0, 0, h / 2));
    Cyl(m, r, r, l * 0.95, 1.0, label, V(-l * 0.475, -d / 2 + r * 0.8, r), RotY(kPi / 2));
    for (int sx : {-1, 1}) Box(m, V(0.012, d * 1.05, h * 1.05), label, V(sx * (l / 2 + 0.006), 0, h * 0.525));
    Arc(m, V(0, 0, h), V::UnitX(), V::UnitZ(), l * 0.15, 0.025, 0.004, metal);
  }
}

void MakeSupplement(Rng& rng, TriangleMesh* m) {
  const uint16_t container =
      Paint(m, rng, Chance(rng, 0.4) ? kCeramic : (Chance(rng, 0.5) ? kDark : kAnyColor), 0.8, 0.005, 0.02);
  const uint16_t cap = Paint(m, rng, kAnyColor, 0.7, 0.003, 0.008);
  const uint16_t label = Paint(m, rng, kAnyColor, 0.2, 0.005, 0.02);
  const int style = UniformInt(rng, 0, 3);
  if (style == 0) {
    // Wide jar with a ribbed cap.
    const double r = Uniform(rng, 0.035, 0.055), h = Uniform(rng, 0.08, 0.13), cr = r * Uniform(rng, 0.8, 0.95);
    Cyl(m, r, r, h, 1.0, container, V::Zero());
    Cyl(m, r, r, 0.01, 0.85, container, V(0, 0, h));
    Cyl(m, cr, cr, Uniform(rng, 0.02, 0.035), 1.0, cap, V(0, 0, h + 0.008));
    Label(m, label, r, h * 0.12, h * Uniform(rng, 0.5, 0.7));
  } else if (style == 1) {
    // Narrow bottle with shoulder, neck and cap.
    const double r = Uniform(rng, 0.025, 0.035), h = Uniform(rng, 0.1, 0.16);
    Cyl(m, r, r, h * 0.7, 1.0, container, V::Zero());
    Cyl(m, r, r, h * 0.12, 0.45, container, V(0, 0, h * 0.7));
    Cyl(m, r * 0.42, r * 0.42, h * 0.06, 1.0, container, V(0, 0, h * 0.82));
    Cyl(m, r * 0.5, r * 0.5, h * 0.1, 1.0, cap, V(0, 0, h * 0.88));
    Label(m, label, r, h * 0.1, h * 0.5);
  } else if (style == 2) {
    // Carton with a top flap and a side panel.
    const double w = Uniform(rng, 0.06, 0.1), d = Uniform(rng, 0.035, 0.06), h = Uniform(rng, 0.1, 0.16);
    Box(m, V(w, d, h), label, V(0, 0, h / 2));
    Box(m, V(w, d * 0.5, 0.004), cap, V(0, d * 0.25, h + 0.002));
    Box(m, V(0.002, d * 0.8, h * 0.8), container, V(w / 2 + 0.001, 0, h / 2));
  } else {
    // Standing pouch with a zipper strip and a window.
    const double w = Uniform(rng, 0.1, 0.16), d = Uniform(rng, 0.03, 0.06), h = Uniform(rng, 0.14, 0.22);
    FrustumBox(m, {w, d}, {w, 0.008}, h, label, V::Zero());
    Box(m, V(w, 0.012, 0.012), cap, V(0, 0, h - 0.03));
    Box(m, V(w * 0.4, 0.002, h * 0.3), container, V(0, -d * 0.4 - 0.001, h * 0.3));
  }
}

void MakeShoe(Rng& rng, TriangleMesh* m) {
  const uint16_t upper = Paint(m, rng, Chance(rng, 0.4) ? kDark : kFabric, 0.5, 0.005, 0.02);
  const uint16_t sole = Paint(m, rng, Chance(rng, 0.5) ? kCeramic : kDark, 0.9, 0.005, 0.01);
  const uint16_t accent = Paint(m, rng, kBright, 0.7, 0.005, 0.01);
  const double l = Uniform(rng, 0.24, 0.31), w = l * Uniform(rng, 0.32, 0.4);
  const int style = UniformInt(rng, 0, 3);
  // A flat sole from heel (-x) to a rounded toe (+x).
  auto flat_sole = [&](double h) {
    Box(m, V(l * 0.8, w, h), sole, V(-l * 0.1, 0, h / 2));
    Cyl(m, w / 2, w / 2, h, 1.0, sole, V(l * 0.3, 0, 0));
  };
  if (style == 0 || style == 1) {
    const double sole_h = Uniform(rng, 0.02, 0.035), foot_h = Uniform(rng, 0.05, 0.07);
    flat_sole(sole_h);
    Dome(m, V(l * 0.42, w * 0.47, foot_h), upper, V(-l * 0.05, 0, sole_h));
    if (style == 0) {
      // Sneaker: collar, laces and a side stripe.
      Cyl(m, w * 0.42, w * 0.4, Uniform(rng, 0.03, 0.05), 0.95, upper, V(-l * 0.3, 0, sole_h + 0.02));
      const int laces = UniformInt(rng, 3, 5);
      for (int i = 0; i < laces; ++i) {
        const double x = -l * 0.1 + l * 0.25 * i / laces, t = (x + l * 0.05) / (l * 0.42);
        Box(m, V(0.006, w * 0.5, 0.004), accent, V(x, 0, sole_h + foot_h * std::sqrt(std::max(0.0, 1 - t * t))));
      }
      Box(m, V(l * 0.35, w * 0.96, 0.012), accent, V(-l * 0.1, 0, sole_h + foot_h * 0.35));
    } else {
      // Boot: a shaft from the ankle, a rim and a raised heel.
      const double shaft = Uniform(rng, 0.12, 0.3);
      Cyl(m, w * 0.45, w * 0.43, shaft, 0.98, upper, V(-l * 0.25, 0, sole_h));
      Cyl(m, w * 0.45, w * 0.43, 0.015, 1.0, accent, V(-l * 0.25, 0, sole_h + shaft - 0.005));
      const double heel = sole_h + Uniform(rng, 0.01, 0.03);
      Box(m, V(l * 0.22, w * 0.95, heel), sole, V(-l * 0.39, 0, heel / 2));
    }
  } else if (style == 2) {
    // High heel: a heel column, a sloped sole to the ball, a toe cap and a heel counter.
    const double heel_h = Uniform(rng, 0.05, 0.1), run = l * 0.6, slope = std::atan2(heel_h, run);
    FrustumBox(m, {0.012, 0.012}, {0.03, 0.035}, heel_h, sole, V(-l * 0.4, 0, 0));
    Box(m, V(std::hypot(run, heel_h), w * 0.8, 0.008), sole, V(-l * 0.45 + run / 2, 0, heel_h / 2 + 0.004),
        RotY(slope));
    Box(m, V(l * 0.35, w, 0.01), sole, V(l * 0.3, 0, 0.005));
    Dome(m, V(l * 0.22, w * 0.5, Uniform(rng, 0.03, 0.045)), upper, V(l * 0.28, 0, 0.01));
    Box(m, V(0.05, w * 0.85, Uniform(rng, 0.04, 0.06)), upper, V(-l * 0.43, 0, heel_h + 0.03));
    if (Chance(rng, 0.5))
      Arc(m, V(-l * 0.3, 0, heel_h * 0.7 + 0.03), V::UnitY(), V::UnitZ(), w * 0.45, 0.04, 0.003, accent);
  } else {
    // Sandal: a flat sole with straps across and around the heel.
    flat_sole(Uniform(rng, 0.015, 0.03));
    const int straps = UniformInt(rng, 2, 3);
    for (int i = 0; i < straps; ++i) {
      Arc(m, V(l * (0.25 - 0.2 * i), 0, 0.02), V::UnitY(), V::UnitZ(), w * 0.48, Uniform(rng, 0.02, 0.04), 0.004,
          i % 2 ? upper : accent);
    }
    Arc(m, V(-l * 0.42, 0, 0.02), V::UnitY(), V::UnitZ(), w * 0.45, Uniform(rng, 0.04, 0.07), 0.004, upper);
  }
}

struct Generator {
  const char* name;
  void (*make)(Rng&, TriangleMesh*);
  // The paper's inserted classes (scaled to 1-1.5 m) versus those with realistic sizes.
  bool inserted;
  // Whether the class fits support surfaces by default (tall and narrow once scaled).
  bool on_receptacles;
};

constexpr Generator kGenerators[] = {
    {"chair", MakeChair, false, false},
    {"bed", MakeBed, false, false},
    {"toilet", MakeToilet, false, false},
    {"couch", MakeCouch, false, false},
    {"potted_plant", MakePottedPlant, false, false},
    {"bag", MakeBag, true, false},
    {"figurine", MakeFigurine, true, true},
    {"plant", MakePlant, true, true},
    {"puzzle_toy", MakePuzzleToy, true, false},
    {"vehicle_toy", MakeVehicleToy, true, false},
    {"lotion", MakeLotion, true, true},
    {"doll_toy", MakeDollToy, true, true},
    {"cartridge", MakeCartridge, true, false},
    {"supplement", MakeSupplement, true, true},
    {"shoe", MakeShoe, true, false},
};

const Generator* FindGenerator(const std::string& name) {
  for (const Generator& g : kGenerators) {
    if (name == g.name) return &g;
  }
  return nullptr;
}

std::string KnownClasses() {
  std::string names;
  for (const Generator& g : kGenerators) names += (names.empty() ? "" : ", ") + std::string(g.name);
  return names;
}

// Moves the mesh so its base is at z = 0 and it is centred in x and y, scaled by `scale` (pattern periods too).
void NormalizeMesh(TriangleMesh* mesh, double scale) {
  const Eigen::Vector3f lo = mesh->MinBound(), hi = mesh->MaxBound();
  const Eigen::Vector3f anchor(0.5f * (lo.x() + hi.x()), 0.5f * (lo.y() + hi.y()), lo.z());
  const float s = static_cast<float>(scale);
  for (Eigen::Vector3f& v : mesh->vertices) v = (v - anchor) * s;
  for (Material& material : mesh->materials) material.period *= s;
}

// Rotates a y-up mesh to z-up (+y becomes +z, +z becomes -y), which keeps the winding.
void YUpToZUp(TriangleMesh* mesh) {
  for (Eigen::Vector3f& v : mesh->vertices) v = Eigen::Vector3f(v.x(), -v.z(), v.y());
}

}  // namespace

const char* SplitName(Split split) {
  switch (split) {
    case Split::kTrain:
      return "train";
    case Split::kVal:
      return "val";
    case Split::kTest:
      return "test";
  }
  return "unknown";
}

Split ParseSplit(const std::string& name) {
  if (name == "train") return Split::kTrain;
  if (name == "val") return Split::kVal;
  if (name == "test") return Split::kTest;
  throw InputError("unknown split '" + name + "' (allowed: train, val, test)");
}

void CategoryCatalogOptions::Check() const {
  if (categories.empty()) throw OptionsError("CategoryCatalogOptions.categories: must name at least one class");
  for (size_t i = 0; i < categories.size(); ++i) {
    if (!FindGenerator(categories[i].name)) {
      throw OptionsError("CategoryCatalogOptions.categories: unknown class '" + categories[i].name +
                         "' (known: " + KnownClasses() + ")");
    }
    for (size_t j = 0; j < i; ++j) {
      if (categories[j].name == categories[i].name) {
        throw OptionsError("CategoryCatalogOptions.categories: class '" + categories[i].name + "' is listed twice");
      }
    }
  }
  CheckOptionRange("CategoryCatalogOptions", "train_instances", train_instances, 1, 1000000);
  CheckOptionRange("CategoryCatalogOptions", "val_instances", val_instances, 1, 1000000);
  CheckOptionRange("CategoryCatalogOptions", "test_instances", test_instances, 1, 1000000);
  CheckOptionRange("CategoryCatalogOptions", "inserted_min_size", inserted_min_size, 0.01, 100.0);
  if (!(inserted_max_size >= inserted_min_size && inserted_max_size <= 100.0)) {
    throw OptionsError("CategoryCatalogOptions.inserted_max_size = " + std::to_string(inserted_max_size) +
                       ": must be >= inserted_min_size (" + std::to_string(inserted_min_size) + ") and <= 100");
  }
  if (!furniture_catalogs.empty() && furniture_table.empty()) {
    throw OptionsError("CategoryCatalogOptions.furniture_table: must name the mapping table when furniture_catalogs are given");
  }
  for (const auto& [name, fraction] : furniture_real_fraction) {
    const std::string& class_name = name;  // a lambda cannot capture a structured binding in C++17
    const bool known =
        std::any_of(categories.begin(), categories.end(), [&](const CategoryInfo& c) { return c.name == class_name; });
    if (!known) throw OptionsError("CategoryCatalogOptions.furniture_real_fraction: '" + name + "' is not a class");
    if (!(fraction >= 0.0 && fraction <= 1.0)) {
      throw OptionsError("CategoryCatalogOptions.furniture_real_fraction." + name + " = " + std::to_string(fraction) +
                         ": must be in [0, 1]");
    }
  }
  CheckOptionRange("CategoryCatalogOptions", "furniture_val_fraction", furniture_val_fraction, 0.0, 0.5);
  CheckOptionRange("CategoryCatalogOptions", "furniture_test_fraction", furniture_test_fraction, 0.0, 0.5);
  FurnitureModelOptions{furniture_max_triangles, furniture_max_texture_size}.Check();
}

void ReadOptions(const OptionsNode& node, CategoryCatalogOptions* options) {
  std::vector<std::string> names, not_inserted, floor_only;
  for (const CategoryInfo& c : options->categories) {
    names.push_back(c.name);
    if (!c.inserted) not_inserted.push_back(c.name);
    if (!c.on_receptacles) floor_only.push_back(c.name);
  }
  node.Get("category_names", &names);
  auto listed = [](const std::vector<std::string>& list, const std::string& name) {
    return std::find(list.begin(), list.end(), name) != list.end();
  };
  for (const auto& [key, list] : {std::pair{"not_inserted", &not_inserted}, std::pair{"floor_only", &floor_only}}) {
    if (node.Has(key)) {
      node.Get(key, list);
      for (const std::string& name : *list) {
        if (!listed(names, name)) throw OptionsError(node.Where(key) + "'" + name + "' is not in category_names");
      }
    } else {
      // Left out: the classes still named keep their flags.
      list->erase(std::remove_if(list->begin(), list->end(), [&](const std::string& n) { return !listed(names, n); }),
                  list->end());
    }
  }
  options->categories.clear();
  for (const std::string& name : names) {
    options->categories.push_back(CategoryInfo{name, !listed(not_inserted, name), !listed(floor_only, name)});
  }
  node.Get("train_instances", &options->train_instances);
  node.Get("val_instances", &options->val_instances);
  node.Get("test_instances", &options->test_instances);
  node.Get("inserted_min_size", &options->inserted_min_size);
  node.Get("inserted_max_size", &options->inserted_max_size);
  int64_t seed = options->seed;
  node.Get("seed", &seed);
  if (seed < 0 || seed > std::numeric_limits<uint32_t>::max()) {
    throw OptionsError(node.Where("seed") + std::to_string(seed) + " must be in [0, 4294967295]");
  }
  options->seed = static_cast<uint32_t>(seed);
  node.Get("furniture_catalogs", &options->furniture_catalogs);
  node.Get("furniture_table", &options->furniture_table);
  if (node.Has("furniture_real_fraction")) {
    const OptionsNode fractions = node.Child("furniture_real_fraction");
    options->furniture_real_fraction.clear();
    for (const std::string& name : fractions.Keys()) fractions.Get(name, &options->furniture_real_fraction[name]);
  }
  node.Get("furniture_val_fraction", &options->furniture_val_fraction);
  node.Get("furniture_test_fraction", &options->furniture_test_fraction);
  node.Get("furniture_max_triangles", &options->furniture_max_triangles);
  node.Get("furniture_max_texture_size", &options->furniture_max_texture_size);
}

CategoryCatalogOptions DefaultCatalogOptions() {
  CategoryCatalogOptions options;
  for (const Generator& g : kGenerators)
    options.categories.push_back(CategoryInfo{g.name, g.inserted, g.on_receptacles});
  return options;
}

ObjectAsset MakeObjectAsset(const CategoryCatalogOptions& options, int category, int instance) {
  const int total = options.train_instances + options.val_instances + options.test_instances;
  if (category < 0 || category >= static_cast<int>(options.categories.size())) {
    throw Error("MakeObjectAsset: class " + std::to_string(category) + " of " +
                std::to_string(options.categories.size()));
  }
  if (instance < 0 || instance >= total) {
    throw Error("MakeObjectAsset: instance " + std::to_string(instance) + " of " + std::to_string(total));
  }
  const CategoryInfo& info = options.categories[category];
  const Generator* generator = FindGenerator(info.name);
  if (!generator)
    throw OptionsError("MakeObjectAsset: unknown class '" + info.name + "' (known: " + KnownClasses() + ")");
  Rng rng(InstanceSeed(options.seed, info.name, instance));
  auto mesh = std::make_shared<TriangleMesh>();
  generator->make(rng, mesh.get());
  double scale = 1.0;
  if (info.inserted) {
    const Eigen::Vector3f extent = mesh->MaxBound() - mesh->MinBound();
    scale = Uniform(rng, options.inserted_min_size, options.inserted_max_size) / extent.maxCoeff();
  }
  NormalizeMesh(mesh.get(), scale);
  ObjectAsset asset;
  asset.category = category;
  asset.instance = instance;
  asset.split = instance < options.train_instances                           ? Split::kTrain
                : instance < options.train_instances + options.val_instances ? Split::kVal
                                                                             : Split::kTest;
  asset.size = (mesh->MaxBound() - mesh->MinBound()).cast<double>();
  asset.mesh = std::move(mesh);
  return asset;
}

ObjectAsset LoadObjectAsset(const std::string& path, int category, double largest_side, const std::string& up_axis) {
  if (up_axis != "y" && up_axis != "z") throw InputError(path + ": up axis '" + up_axis + "' must be y or z");
  if (!(largest_side >= 0.0 && std::isfinite(largest_side))) {
    throw InputError(path + ": largest side " + std::to_string(largest_side) + " must be >= 0 (0 keeps the size)");
  }
  auto mesh = std::make_shared<TriangleMesh>(LoadMeshFile(path));
  if (up_axis == "y") YUpToZUp(mesh.get());
  const double extent = (mesh->MaxBound() - mesh->MinBound()).maxCoeff();
  if (!(extent > 0.0)) throw InputError(path + ": the mesh has no extent");
  NormalizeMesh(mesh.get(), largest_side > 0.0 ? largest_side / extent : 1.0);
  ObjectAsset asset;
  asset.category = category;
  asset.size = (mesh->MaxBound() - mesh->MinBound()).cast<double>();
  asset.mesh = std::move(mesh);
  return asset;
}

struct AssetLibrary::Cache {
  std::mutex mutex;
  std::map<std::pair<int, int>, std::shared_ptr<const ObjectAsset>> assets;
  std::map<int, std::shared_ptr<const FurnitureAsset>> furniture;
};

// The catalogue models of each class and how many procedural instances each split keeps.
struct AssetLibrary::Furniture {
  struct Model {
    std::shared_ptr<const FurnitureCatalog> catalog;
    FurnitureEntry entry;
    Split split = Split::kTrain;
  };
  std::vector<std::shared_ptr<const FurnitureCatalog>> catalogs;
  // Per class, its models in ModelKey() order.
  std::vector<std::vector<Model>> models;
  // The static-furniture models in ModelKey() order, and their roles.
  std::vector<Model> role_models;
  std::vector<std::string> roles;
  // Per class and split, the number of procedural instances kept.
  std::vector<std::array<int, 3>> procedural;
};

AssetLibrary::AssetLibrary(const CategoryCatalogOptions& options)
    : options_(options), cache_(std::make_shared<Cache>()) {
  options_.Check();
  auto furniture = std::make_shared<Furniture>();
  furniture->models.resize(options_.categories.size());
  const int counts[3] = {options_.train_instances, options_.val_instances, options_.test_instances};
  if (!options_.furniture_catalogs.empty()) {
    const auto table = LoadOptionsFile<FurnitureTableOptions>(options_.furniture_table, "furniture");
    std::vector<FurnitureEntry> entries;
    std::map<std::string, std::pair<std::shared_ptr<const FurnitureCatalog>, FurnitureEntry>> by_key;
    for (const std::string& path : options_.furniture_catalogs) {
      auto catalog = std::make_shared<const FurnitureCatalog>(path);
      for (const FurnitureEntry& entry : catalog->entries()) {
        if (by_key.emplace(ModelKey(entry), std::pair{catalog, entry}).second) entries.push_back(entry);
      }
      furniture->catalogs.push_back(std::move(catalog));
    }
    const std::map<std::string, Split> splits = SplitFurnitureModels(
        entries, table, options_.furniture_val_fraction, options_.furniture_test_fraction);
    for (const auto& [key, split] : splits) {
      const auto& [catalog, entry] = by_key.at(key);
      const std::string target = table.Map(entry);
      if (!table.IsClass(target)) {
        furniture->role_models.push_back(Furniture::Model{catalog, entry, split});
        furniture->roles.push_back(target);
      }
      for (size_t c = 0; c < options_.categories.size(); ++c) {
        if (table.IsClass(target) && options_.categories[c].name == target) {
          furniture->models[c].push_back(Furniture::Model{catalog, entry, split});
        }
      }
    }
  }
  for (size_t c = 0; c < options_.categories.size(); ++c) {
    const auto it = options_.furniture_real_fraction.find(options_.categories[c].name);
    const double real = it == options_.furniture_real_fraction.end() ? 1.0 : it->second;
    std::array<int, 3> procedural{};
    for (int s = 0; s < 3; ++s) {
      int models = 0;
      for (const Furniture::Model& m : furniture->models[c]) models += static_cast<int>(m.split) == s ? 1 : 0;
      procedural[s] = models == 0 || real <= 0.0
                          ? counts[s]
                          : std::min(counts[s], static_cast<int>(std::lround(models * (1.0 - real) / real)));
      if (models > 0) {
        spdlog::debug("{} {}: {} catalogue models, {} procedural instances", options_.categories[c].name,
                      SplitName(static_cast<Split>(s)), models, procedural[s]);
      }
    }
    // A class with real fraction 0 keeps its models out of every split.
    if (real <= 0.0) furniture->models[c].clear();
    furniture->procedural.push_back(procedural);
  }
  furniture_ = std::move(furniture);
}

const std::string& AssetLibrary::CategoryName(int category) const {
  if (category < 0 || category >= num_categories()) {
    throw Error("AssetLibrary: class " + std::to_string(category) + " of " + std::to_string(num_categories()));
  }
  return options_.categories[category].name;
}

int AssetLibrary::CategoryIndex(const std::string& name) const {
  std::string known;
  for (int i = 0; i < num_categories(); ++i) {
    if (options_.categories[i].name == name) return i;
    known += (known.empty() ? "" : ", ") + options_.categories[i].name;
  }
  throw InputError("unknown class '" + name + "' (known: " + known + ")");
}

std::vector<int> AssetLibrary::InstancesOf(int category, Split split) const {
  if (category < 0 || category >= num_categories()) {
    throw Error("AssetLibrary: class " + std::to_string(category) + " of " + std::to_string(num_categories()));
  }
  const int train = options_.train_instances, val = options_.val_instances;
  const int total = train + val + options_.test_instances;
  const int begin = split == Split::kTrain ? 0 : split == Split::kVal ? train : train + val;
  std::vector<int> instances;
  for (int i = 0; i < furniture_->procedural[category][static_cast<int>(split)]; ++i) instances.push_back(begin + i);
  const auto& models = furniture_->models[category];
  for (size_t m = 0; m < models.size(); ++m) {
    if (models[m].split == split) instances.push_back(total + static_cast<int>(m));
  }
  return instances;
}

std::shared_ptr<const ObjectAsset> AssetLibrary::Get(int category, int instance) const {
  const std::pair<int, int> key(category, instance);
  {
    std::lock_guard<std::mutex> lock(cache_->mutex);
    auto it = cache_->assets.find(key);
    if (it != cache_->assets.end()) return it->second;
  }
  // Built outside the lock so threads build different assets in parallel; a race builds the
  // same deterministic asset twice and keeps the first.
  const int total = options_.train_instances + options_.val_instances + options_.test_instances;
  std::shared_ptr<const ObjectAsset> asset;
  if (category >= 0 && category < num_categories() && instance >= total &&
      instance - total < static_cast<int>(furniture_->models[category].size())) {
    const Furniture::Model& model = furniture_->models[category][instance - total];
    auto mesh = std::make_shared<const TriangleMesh>(model.catalog->LoadModel(
        model.entry, FurnitureModelOptions{options_.furniture_max_triangles, options_.furniture_max_texture_size}));
    ObjectAsset loaded;
    loaded.category = category;
    loaded.instance = instance;
    loaded.split = model.split;
    loaded.size = (mesh->MaxBound() - mesh->MinBound()).cast<double>();
    loaded.mesh = std::move(mesh);
    loaded.source = ModelKey(model.entry);
    asset = std::make_shared<const ObjectAsset>(std::move(loaded));
  } else {
    asset = std::make_shared<const ObjectAsset>(MakeObjectAsset(options_, category, instance));
  }
  std::lock_guard<std::mutex> lock(cache_->mutex);
  return cache_->assets.emplace(key, std::move(asset)).first->second;
}

std::vector<int> AssetLibrary::FurnitureModelsOf(const std::string& role, Split split) const {
  std::vector<int> indices;
  for (size_t i = 0; i < furniture_->role_models.size(); ++i) {
    if (furniture_->roles[i] == role && furniture_->role_models[i].split == split) indices.push_back(static_cast<int>(i));
  }
  return indices;
}

std::shared_ptr<const FurnitureAsset> AssetLibrary::GetFurniture(int index) const {
  if (index < 0 || index >= static_cast<int>(furniture_->role_models.size())) {
    throw Error("AssetLibrary: furniture model " + std::to_string(index) + " of " +
                std::to_string(furniture_->role_models.size()));
  }
  {
    std::lock_guard<std::mutex> lock(cache_->mutex);
    auto it = cache_->furniture.find(index);
    if (it != cache_->furniture.end()) return it->second;
  }
  // Loaded outside the lock, as Get() builds assets.
  const Furniture::Model& model = furniture_->role_models[index];
  auto loaded = std::make_shared<FurnitureAsset>();
  loaded->role = furniture_->roles[index];
  loaded->split = model.split;
  loaded->mesh = std::make_shared<const TriangleMesh>(model.catalog->LoadModel(
      model.entry, FurnitureModelOptions{options_.furniture_max_triangles, options_.furniture_max_texture_size}));
  loaded->size = (loaded->mesh->MaxBound() - loaded->mesh->MinBound()).cast<double>();
  loaded->source = ModelKey(model.entry);
  if (model.entry.drop_on_top_cm >= 0.0) {
    loaded->has_top = FindFlatTop(*loaded->mesh, 0.01 * model.entry.drop_on_top_cm, &loaded->top);
  }
  std::lock_guard<std::mutex> lock(cache_->mutex);
  return cache_->furniture.emplace(index, std::move(loaded)).first->second;
}

}  // namespace smnet::sim
