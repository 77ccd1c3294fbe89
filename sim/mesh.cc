#include "sim/mesh.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "common/error.h"

namespace smnet::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Blends two colours, t = 0 gives `a` and t = 1 gives `b`.
Rgb Mix(const Rgb& a, const Rgb& b, float t) {
  const Eigen::Vector3f c = a.cast<float>() * (1.0f - t) + b.cast<float>() * t;
  return (c.array() + 0.5f).min(255.0f).max(0.0f).matrix().cast<uint8_t>();
}

// A well-mixed hash of a lattice point, mapped to [0, 1].
float LatticeValue(int64_t x, int64_t y, int64_t z) {
  uint64_t h = static_cast<uint64_t>(x) * 0x9E3779B97F4A7C15ull;
  h ^= static_cast<uint64_t>(y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
  h ^= static_cast<uint64_t>(z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
  h ^= h >> 33;
  h *= 0xFF51AFD7ED558CCDull;
  h ^= h >> 33;
  return static_cast<float>(h >> 40) / static_cast<float>(1ull << 24);
}

float SmoothStep(float t) { return t * t * (3.0f - 2.0f * t); }

// Smoothly interpolated value noise in [0, 1] with one lattice cell per unit.
float ValueNoise(const Eigen::Vector3f& p) {
  const Eigen::Vector3f f = p.array().floor();
  const int64_t x0 = static_cast<int64_t>(f.x()), y0 = static_cast<int64_t>(f.y()), z0 = static_cast<int64_t>(f.z());
  const float tx = SmoothStep(p.x() - f.x()), ty = SmoothStep(p.y() - f.y()), tz = SmoothStep(p.z() - f.z());
  float corner[2][2][2];
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k) corner[i][j][k] = LatticeValue(x0 + i, y0 + j, z0 + k);
  auto lerp = [](float a, float b, float t) { return a + (b - a) * t; };
  const float x00 = lerp(corner[0][0][0], corner[1][0][0], tx), x10 = lerp(corner[0][1][0], corner[1][1][0], tx);
  const float x01 = lerp(corner[0][0][1], corner[1][0][1], tx), x11 = lerp(corner[0][1][1], corner[1][1][1], tx);
  return lerp(lerp(x00, x10, ty), lerp(x01, x11, ty), tz);
}

// Appends `points` moved by `target_from_source` to `vertices` and returns the index of the first.
int AppendVertices(std::vector<Eigen::Vector3f>* vertices, const std::vector<Eigen::Vector3f>& points,
                   const Rigid3d& target_from_source) {
  const int first = static_cast<int>(vertices->size());
  const Eigen::Matrix3d rotation = target_from_source.rotation.toRotationMatrix();
  vertices->reserve(vertices->size() + points.size());
  for (const Eigen::Vector3f& p : points) {
    vertices->push_back((rotation * p.cast<double>() + target_from_source.translation).cast<float>());
  }
  return first;
}

// Appends triangle (a, b, c) (indices relative to `first`) with `material`.
void AppendTriangle(TriangleMesh* mesh, int first, int a, int b, int c, uint16_t material) {
  mesh->triangles.emplace_back(first + a, first + b, first + c);
  mesh->triangle_materials.push_back(material);
}

void CheckBuilderMaterial(const TriangleMesh& mesh, uint16_t material, const char* builder) {
  if (material >= mesh.materials.size()) {
    std::ostringstream message;
    message << builder << ": material " << material << " is not one of the mesh's " << mesh.materials.size()
            << " materials";
    throw InputError(message.str());
  }
}

// The base colour of the material of some triangle using each vertex, for meshes that lack vertex colours.
std::vector<Rgb> MaterialVertexColors(const TriangleMesh& mesh) {
  std::vector<Rgb> colors(mesh.vertices.size(), Material().base);
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Rgb base = mesh.materials[mesh.triangle_materials[t]].base;
    for (int k = 0; k < 3; ++k) colors[mesh.triangles[t][k]] = base;
  }
  return colors;
}

}  // namespace

Rgb Texture::Sample(const Eigen::Vector2f& uv) const {
  const float fu = uv.x() - std::floor(uv.x()), fv = uv.y() - std::floor(uv.y());
  const int x = std::clamp(static_cast<int>(fu * width), 0, width - 1);
  const int y = std::clamp(static_cast<int>((1.0f - fv) * height), 0, height - 1);
  return texels[static_cast<size_t>(y) * width + x];
}

Rgb Material::ColorAt(const Eigen::Vector3f& point) const {
  switch (pattern) {
    case Pattern::kSolid:
      return base;
    case Pattern::kStripes: {
      // Bands across the diagonal direction, so that every axis-aligned face shows them.
      const float s = (point.x() + point.y() + point.z()) / (std::sqrt(3.0f) * period);
      return (static_cast<int64_t>(std::floor(s)) & 1) ? accent : base;
    }
    case Pattern::kChecker: {
      // The quarter-period offset keeps cell borders off faces at multiples of half a period.
      const Eigen::Vector3f c = (point / period).array() + 0.25f;
      const int64_t sum = static_cast<int64_t>(std::floor(c.x())) + static_cast<int64_t>(std::floor(c.y())) +
                          static_cast<int64_t>(std::floor(c.z()));
      return (sum & 1) ? accent : base;
    }
    case Pattern::kNoise:
      return Mix(base, accent, ValueNoise(point / period));
  }
  return base;
}

uint16_t TriangleMesh::AddMaterial(const Material& material) {
  if (materials.size() > std::numeric_limits<uint16_t>::max()) {
    throw InputError("TriangleMesh::AddMaterial: a mesh holds at most 65536 materials");
  }
  materials.push_back(material);
  return static_cast<uint16_t>(materials.size() - 1);
}

void TriangleMesh::Append(const TriangleMesh& other, const Rigid3d& this_from_other) {
  if (&other == this) {
    const TriangleMesh copy = other;
    Append(copy, this_from_other);
    return;
  }
  if (materials.size() + other.materials.size() > size_t(std::numeric_limits<uint16_t>::max()) + 1) {
    throw InputError("TriangleMesh::Append: the joined mesh would hold more than 65536 materials");
  }
  // A mesh mixing coloured and uncoloured parts colours the uncoloured vertices with their material's base.
  const bool colored = !vertex_colors.empty() || !other.vertex_colors.empty();
  if (colored && vertex_colors.empty()) vertex_colors = MaterialVertexColors(*this);
  const bool textured = !vertex_uvs.empty() || !other.vertex_uvs.empty();
  if (textured && vertex_uvs.empty()) vertex_uvs.assign(vertices.size(), Eigen::Vector2f::Zero());
  const int vertex_offset = static_cast<int>(vertices.size());
  const uint16_t material_offset = static_cast<uint16_t>(materials.size());
  AppendVertices(&vertices, other.vertices, this_from_other);
  for (const Eigen::Vector3i& t : other.triangles) triangles.push_back(t.array() + vertex_offset);
  for (uint16_t m : other.triangle_materials) triangle_materials.push_back(static_cast<uint16_t>(m + material_offset));
  materials.insert(materials.end(), other.materials.begin(), other.materials.end());
  if (colored) {
    const std::vector<Rgb> other_colors =
        other.vertex_colors.empty() ? MaterialVertexColors(other) : other.vertex_colors;
    vertex_colors.insert(vertex_colors.end(), other_colors.begin(), other_colors.end());
  }
  if (textured) {
    if (other.vertex_uvs.empty()) {
      vertex_uvs.resize(vertices.size(), Eigen::Vector2f::Zero());
    } else {
      vertex_uvs.insert(vertex_uvs.end(), other.vertex_uvs.begin(), other.vertex_uvs.end());
    }
  }
}

Eigen::Vector3f TriangleMesh::MinBound() const {
  if (vertices.empty()) return Eigen::Vector3f::Zero();
  Eigen::Vector3f lo = vertices.front();
  for (const Eigen::Vector3f& v : vertices) lo = lo.cwiseMin(v);
  return lo;
}

Eigen::Vector3f TriangleMesh::MaxBound() const {
  if (vertices.empty()) return Eigen::Vector3f::Zero();
  Eigen::Vector3f hi = vertices.front();
  for (const Eigen::Vector3f& v : vertices) hi = hi.cwiseMax(v);
  return hi;
}

void TriangleMesh::Check() const {
  std::ostringstream message;
  if (triangle_materials.size() != triangles.size()) {
    message << "TriangleMesh: " << triangle_materials.size() << " triangle materials for " << triangles.size()
            << " triangles";
  } else if (!vertex_colors.empty() && vertex_colors.size() != vertices.size()) {
    message << "TriangleMesh: " << vertex_colors.size() << " vertex colours for " << vertices.size() << " vertices";
  } else if (!vertex_uvs.empty() && vertex_uvs.size() != vertices.size()) {
    message << "TriangleMesh: " << vertex_uvs.size() << " texture coordinates for " << vertices.size() << " vertices";
  } else {
    for (size_t i = 0; i < vertices.size() && message.tellp() == 0; ++i) {
      if (!vertices[i].allFinite()) message << "TriangleMesh: vertex " << i << " is not finite";
    }
    for (size_t i = 0; i < vertex_uvs.size() && message.tellp() == 0; ++i) {
      if (!vertex_uvs[i].allFinite()) message << "TriangleMesh: texture coordinate " << i << " is not finite";
    }
    for (size_t t = 0; t < triangles.size() && message.tellp() == 0; ++t) {
      for (int k = 0; k < 3; ++k) {
        if (triangles[t][k] < 0 || static_cast<size_t>(triangles[t][k]) >= vertices.size()) {
          message << "TriangleMesh: triangle " << t << " uses vertex " << triangles[t][k] << " of " << vertices.size();
          break;
        }
      }
      if (message.tellp() == 0 && triangle_materials[t] >= materials.size()) {
        message << "TriangleMesh: triangle " << t << " uses material " << triangle_materials[t] << " of "
                << materials.size();
      }
    }
    for (size_t m = 0; m < materials.size() && message.tellp() == 0; ++m) {
      if (materials[m].pattern != Pattern::kSolid &&
          !(materials[m].period > 0.0f && std::isfinite(materials[m].period))) {
        message << "TriangleMesh: material " << m << " has period " << materials[m].period << ", must be > 0";
      }
      const Texture* texture = materials[m].texture.get();
      if (message.tellp() == 0 && texture != nullptr &&
          (texture->width <= 0 || texture->height <= 0 ||
           texture->texels.size() != static_cast<size_t>(texture->width) * texture->height)) {
        message << "TriangleMesh: material " << m << " has a " << texture->width << "x" << texture->height
                << " texture of " << texture->texels.size() << " texels";
      }
    }
  }
  if (message.tellp() != 0) throw InputError(message.str());
}

Rgb TriangleMesh::ColorAt(int triangle, float u, float v, const Eigen::Vector3f& point) const {
  if (!vertex_colors.empty()) {
    const Eigen::Vector3i& t = triangles[triangle];
    const Eigen::Vector3f c = vertex_colors[t[0]].cast<float>() * (1.0f - u - v) +
                              vertex_colors[t[1]].cast<float>() * u + vertex_colors[t[2]].cast<float>() * v;
    return (c.array() + 0.5f).min(255.0f).max(0.0f).matrix().cast<uint8_t>();
  }
  const Material& material = materials[triangle_materials[triangle]];
  if (material.texture && !vertex_uvs.empty()) {
    const Eigen::Vector3i& t = triangles[triangle];
    return material.texture->Sample(vertex_uvs[t[0]] * (1.0f - u - v) + vertex_uvs[t[1]] * u + vertex_uvs[t[2]] * v);
  }
  return material.ColorAt(point);
}

void AddBox(TriangleMesh* mesh, const Eigen::Vector3f& size, uint16_t material, const Rigid3d& mesh_from_shape) {
  CheckBuilderMaterial(*mesh, material, "AddBox");
  if (!(size.array() > 0.0f).all() || !size.allFinite()) throw InputError("AddBox: every size must be > 0");
  const Eigen::Vector3f h = 0.5f * size;
  std::vector<Eigen::Vector3f> corners;
  // Corner i has x, y, z at +h where bit 0, 1, 2 of i is set.
  for (int i = 0; i < 8; ++i) {
    corners.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  }
  const int first = AppendVertices(&mesh->vertices, corners, mesh_from_shape);
  // Each face as a quad a, b, c, d counter-clockwise seen from outside.
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    AppendTriangle(mesh, first, f[0], f[1], f[2], material);
    AppendTriangle(mesh, first, f[0], f[2], f[3], material);
  }
}

void AddCylinder(TriangleMesh* mesh, float bottom_radius, float top_radius, float height, int segments,
                 uint16_t material, const Rigid3d& mesh_from_shape) {
  CheckBuilderMaterial(*mesh, material, "AddCylinder");
  if (!(bottom_radius >= 0.0f && top_radius >= 0.0f && bottom_radius + top_radius > 0.0f) ||
      !std::isfinite(bottom_radius + top_radius)) {
    throw InputError("AddCylinder: radii must be >= 0 and not both 0");
  }
  if (!(height > 0.0f && std::isfinite(height))) throw InputError("AddCylinder: height must be > 0");
  if (segments < 3) throw InputError("AddCylinder: segments must be >= 3");
  // Vertices: bottom ring, top ring, then the centre of each capped end; a zero radius end is one apex vertex.
  const bool bottom_ring = bottom_radius > 0.0f, top_ring = top_radius > 0.0f;
  std::vector<Eigen::Vector3f> points;
  auto add_end = [&](float radius, float z, bool ring) {
    const int start = static_cast<int>(points.size());
    for (int i = 0; i < (ring ? segments : 1); ++i) {
      const double a = 2.0 * kPi * i / segments;
      points.emplace_back(static_cast<float>(radius * std::cos(a)), static_cast<float>(radius * std::sin(a)), z);
    }
    return start;
  };
  const int bottom = add_end(bottom_radius, 0.0f, bottom_ring);
  const int top = add_end(top_radius, height, top_ring);
  const int bottom_centre = bottom_ring ? add_end(0.0f, 0.0f, false) : -1;
  const int top_centre = top_ring ? add_end(0.0f, height, false) : -1;
  const int first = AppendVertices(&mesh->vertices, points, mesh_from_shape);
  auto b = [&](int i) { return bottom_ring ? bottom + i % segments : bottom; };
  auto t = [&](int i) { return top_ring ? top + i % segments : top; };
  for (int i = 0; i < segments; ++i) {
    if (bottom_ring) {
      AppendTriangle(mesh, first, b(i), b(i + 1), t(i + 1), material);
      AppendTriangle(mesh, first, bottom_centre, b(i + 1), b(i), material);
    }
    if (top_ring) {
      AppendTriangle(mesh, first, b(i), t(i + 1), t(i), material);
      AppendTriangle(mesh, first, top_centre, t(i), t(i + 1), material);
    }
  }
}

void AddEllipsoid(TriangleMesh* mesh, const Eigen::Vector3f& radii, int rings, int segments, uint16_t material,
                  const Rigid3d& mesh_from_shape) {
  CheckBuilderMaterial(*mesh, material, "AddEllipsoid");
  if (!(radii.array() > 0.0f).all() || !radii.allFinite()) throw InputError("AddEllipsoid: every radius must be > 0");
  if (rings < 2) throw InputError("AddEllipsoid: rings must be >= 2");
  if (segments < 3) throw InputError("AddEllipsoid: segments must be >= 3");
  // Vertices: north pole, rings - 1 latitude rings of `segments` from north to south, south pole.
  std::vector<Eigen::Vector3f> points;
  points.emplace_back(0.0f, 0.0f, radii.z());
  for (int k = 1; k < rings; ++k) {
    const double theta = kPi * k / rings;
    for (int i = 0; i < segments; ++i) {
      const double phi = 2.0 * kPi * i / segments;
      points.emplace_back(static_cast<float>(radii.x() * std::sin(theta) * std::cos(phi)),
                          static_cast<float>(radii.y() * std::sin(theta) * std::sin(phi)),
                          static_cast<float>(radii.z() * std::cos(theta)));
    }
  }
  const int south = static_cast<int>(points.size());
  points.emplace_back(0.0f, 0.0f, -radii.z());
  const int first = AppendVertices(&mesh->vertices, points, mesh_from_shape);
  auto ring = [&](int k, int i) { return 1 + (k - 1) * segments + i % segments; };
  for (int i = 0; i < segments; ++i) {
    AppendTriangle(mesh, first, 0, ring(1, i), ring(1, i + 1), material);
    for (int k = 1; k + 1 < rings; ++k) {
      AppendTriangle(mesh, first, ring(k, i), ring(k + 1, i), ring(k + 1, i + 1), material);
      AppendTriangle(mesh, first, ring(k, i), ring(k + 1, i + 1), ring(k, i + 1), material);
    }
    AppendTriangle(mesh, first, south, ring(rings - 1, i + 1), ring(rings - 1, i), material);
  }
}

}  // namespace smnet::sim
