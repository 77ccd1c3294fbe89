#include "tests/testing/synthetic.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>

namespace smnet::testing {
namespace {

// Uniform and Gaussian samples from mt19937, whose output the standard fixes; the std distributions
// are implementation-defined and would make the clouds differ between standard libraries.
class Random {
 public:
  explicit Random(uint32_t seed) : engine_(seed) {}

  // Uniform in [0, 1).
  float Uniform() { return static_cast<float>(engine_() >> 8) * (1.0f / 16777216.0f); }

  // Standard normal (Box-Muller).
  float Normal() {
    const float u = 1.0f - Uniform();  // in (0, 1]
    const float v = Uniform();
    return std::sqrt(-2.0f * std::log(u)) * std::cos(6.2831853f * v);
  }

 private:
  std::mt19937 engine_;
};

// A rectangle origin + s * edge_u + t * edge_v (s, t in [0, 1]) with a base colour and stripes along u.
struct Surface {
  Eigen::Vector3f origin;
  Eigen::Vector3f edge_u;
  Eigen::Vector3f edge_v;
  Eigen::Vector3f color;   // base rgb, 0-255
  float stripe_period;     // metres along edge_u
  float stripe_amplitude;  // rgb units

  float Area() const { return edge_u.cross(edge_v).norm(); }
};

// The top and four sides of an axis-aligned box standing on the floor; its bottom is hidden.
void AddBox(const Eigen::Vector3f& min_corner, const Eigen::Vector3f& size, const Eigen::Vector3f& color,
            std::vector<Surface>* surfaces) {
  const Eigen::Vector3f dx(size.x(), 0, 0), dy(0, size.y(), 0), dz(0, 0, size.z());
  const float period = 0.05f;
  const float amplitude = 12.0f;
  surfaces->push_back(Surface{min_corner + dz, dx, dy, color * 1.1f, period, amplitude});
  surfaces->push_back(Surface{min_corner, dx, dz, color, period, amplitude});
  surfaces->push_back(Surface{min_corner + dy, dx, dz, color, period, amplitude});
  surfaces->push_back(Surface{min_corner, dy, dz, color * 0.9f, period, amplitude});
  surfaces->push_back(Surface{min_corner + dx, dy, dz, color * 0.9f, period, amplitude});
}

std::vector<Surface> MakeRoom() {
  const float length = 8.0f, width = 6.0f, height = 2.7f;
  const Eigen::Vector3f ex(length, 0, 0), ey(0, width, 0), ez(0, 0, height);
  std::vector<Surface> surfaces;
  // Floor of 15 cm wooden planks, then the walls in two paints.
  surfaces.push_back(Surface{{0, 0, 0}, ex, ey, {150, 105, 65}, 0.15f, 25.0f});
  surfaces.push_back(Surface{{0, 0, 0}, ex, ez, {225, 220, 205}, 0.6f, 6.0f});
  surfaces.push_back(Surface{ey, ex, ez, {225, 220, 205}, 0.6f, 6.0f});
  surfaces.push_back(Surface{{0, 0, 0}, ey, ez, {170, 190, 210}, 0.6f, 6.0f});
  surfaces.push_back(Surface{ex, ey, ez, {170, 190, 210}, 0.6f, 6.0f});
  // Furniture: a table, a sofa, a bed, a cabinet and a bookshelf.
  AddBox({3.0f, 2.5f, 0}, {1.6f, 0.9f, 0.75f}, {120, 80, 45}, &surfaces);
  AddBox({0.3f, 0.4f, 0}, {2.2f, 0.9f, 0.8f}, {60, 70, 120}, &surfaces);
  AddBox({5.6f, 3.6f, 0}, {2.0f, 2.0f, 0.5f}, {200, 60, 60}, &surfaces);
  AddBox({7.3f, 0.3f, 0}, {0.5f, 1.2f, 1.1f}, {90, 90, 90}, &surfaces);
  AddBox({0.2f, 4.5f, 0}, {0.4f, 1.2f, 2.0f}, {140, 110, 70}, &surfaces);
  return surfaces;
}

uint8_t ToByte(float value) { return static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L)); }

}  // namespace

PointCloud MakeIndoorCloud(size_t num_points, uint32_t seed) {
  const std::vector<Surface> surfaces = MakeRoom();
  std::vector<float> cumulative_area;
  float total_area = 0;
  for (const Surface& surface : surfaces) {
    total_area += surface.Area();
    cumulative_area.push_back(total_area);
  }

  const float noise_sigma = 0.003f;
  const float color_noise = 8.0f;
  Random random(seed);
  PointCloud cloud;
  cloud.Reserve(num_points, true);
  for (size_t i = 0; i < num_points; ++i) {
    const float pick = random.Uniform() * total_area;
    const size_t index = std::min<size_t>(
        std::upper_bound(cumulative_area.begin(), cumulative_area.end(), pick) - cumulative_area.begin(),
        surfaces.size() - 1);
    const Surface& surface = surfaces[index];
    const float s = random.Uniform();
    const float t = random.Uniform();
    const Eigen::Vector3f noise(random.Normal(), random.Normal(), random.Normal());
    const Eigen::Vector3f position = surface.origin + s * surface.edge_u + t * surface.edge_v + noise_sigma * noise;

    const float along = s * surface.edge_u.norm() / surface.stripe_period;
    const float shade = surface.stripe_amplitude * std::sin(6.2831853f * along) + color_noise * random.Normal();
    const Eigen::Vector3f color = surface.color + Eigen::Vector3f::Constant(shade);
    cloud.Add(position, Rgb(ToByte(color.x()), ToByte(color.y()), ToByte(color.z())));
  }
  return cloud;
}

PointCloud MakeGridTourCloud(size_t points_per_room, uint32_t seed) {
  const PointCloud room = MakeIndoorCloud(points_per_room, seed);
  PointCloud tour;
  tour.Reserve(9 * room.size(), true);
  for (int gx = 0; gx < 3; ++gx) {
    for (int gy = 0; gy < 3; ++gy) {
      for (size_t i = 0; i < room.size(); ++i) {
        tour.Add(room.positions[i] + Eigen::Vector3f(8.0f * gx, 6.0f * gy, 0.0f), room.colors[i]);
      }
    }
  }
  return tour;
}

PointCloud MakeWalledCloud(const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& walls,
                           const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
                           const std::function<bool(double x, double y)>& has_floor, double spacing) {
  PointCloud cloud;
  const Rgb wall_color(200, 200, 190), floor_color(120, 100, 80);
  const int levels = static_cast<int>(2.0 / spacing);
  for (const auto& [from, to] : walls) {
    const int n = std::max(1, static_cast<int>((to - from).norm() / spacing));
    for (int i = 0; i <= n; ++i) {
      const Eigen::Vector2d p = from + (to - from) * (static_cast<double>(i) / n);
      for (int k = 0; k < levels; ++k) {
        cloud.Add(Eigen::Vector3f(p.x(), p.y(), static_cast<float>(spacing * k)), wall_color);
      }
    }
  }
  for (double x = lo.x() + 0.5 * spacing; x < hi.x(); x += spacing) {
    for (double y = lo.y() + 0.5 * spacing; y < hi.y(); y += spacing) {
      if (has_floor(x, y)) cloud.Add(Eigen::Vector3f(x, y, 0.0f), floor_color);
    }
  }
  return cloud;
}

PointCloud MakeFlatCloud(bool with_wing) {
  using Wall = std::pair<Eigen::Vector2d, Eigen::Vector2d>;
  std::vector<Wall> walls = {{{0, 0}, {8, 0}}, {{8, 0}, {8, 4}}, {{3, 0}, {3, 2.5}}};
  if (with_wing) {
    walls.insert(walls.end(), {{{8, 4}, {3, 4}}, {{3, 4}, {3, 7}}, {{3, 7}, {0, 7}}, {{0, 7}, {0, 0}}});
  } else {
    walls.insert(walls.end(), {{{8, 4}, {0, 4}}, {{0, 4}, {0, 0}}});
  }
  return MakeWalledCloud(walls, {0, 0}, {8, 7}, [&](double x, double y) { return y < 4.0 || (with_wing && x < 3.0); },
                         0.05);
}

void AddBoxSurface(const Box3& box, double spacing, const Rgb& color, PointCloud* cloud) {
  const Eigen::Vector3d half = 0.5 * box.size;
  const int nx = std::max(1, static_cast<int>(box.size.x() / spacing));
  const int ny = std::max(1, static_cast<int>(box.size.y() / spacing));
  const int nz = std::max(1, static_cast<int>(box.size.z() / spacing));
  const Eigen::Matrix2d r = Eigen::Rotation2Dd(box.yaw).toRotationMatrix();
  auto add = [&](double u, double v, double w) {
    const Eigen::Vector2d xy = r * Eigen::Vector2d(u, v) + box.center.head<2>();
    cloud->Add(Eigen::Vector3f(xy.x(), xy.y(), box.center.z() + w), color);
  };
  for (int i = 0; i <= nx; ++i) {
    for (int j = 0; j <= ny; ++j) add(-half.x() + box.size.x() * i / nx, -half.y() + box.size.y() * j / ny, half.z());
  }
  for (int k = 0; k <= nz; ++k) {
    const double w = -half.z() + box.size.z() * k / nz;
    for (int i = 0; i <= nx; ++i) {
      add(-half.x() + box.size.x() * i / nx, -half.y(), w);
      add(-half.x() + box.size.x() * i / nx, half.y(), w);
    }
    for (int j = 0; j <= ny; ++j) {
      add(-half.x(), -half.y() + box.size.y() * j / ny, w);
      add(half.x(), -half.y() + box.size.y() * j / ny, w);
    }
  }
}

MovedCubeFlat MakeMovedCubeFlat(bool with_wing_b) {
  auto cube = [](double x, double y) {
    Box3 box;
    box.center = Eigen::Vector3d(x, y, 0.3);
    box.size = Eigen::Vector3d(0.6, 0.6, 0.6);
    return box;
  };
  MovedCubeFlat flat;
  flat.from = cube(2.0, 3.0);
  flat.to = cube(6.5, 3.0);
  flat.cloud_a = MakeFlatCloud(true);
  flat.cloud_b = MakeFlatCloud(with_wing_b);
  AddBoxSurface(flat.from, 0.03, Rgb(200, 60, 30), &flat.cloud_a);
  AddBoxSurface(flat.to, 0.03, Rgb(200, 60, 30), &flat.cloud_b);
  for (const Box3& furniture : {cube(1.5, 1.0), cube(5.0, 1.0)}) {
    AddBoxSurface(furniture, 0.03, Rgb(90, 90, 90), &flat.cloud_a);
    AddBoxSurface(furniture, 0.03, Rgb(90, 90, 90), &flat.cloud_b);
  }
  return flat;
}

}  // namespace smnet::testing
