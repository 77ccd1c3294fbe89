// Triangle meshes with procedural materials, and scenes of placed meshes: what the episode generator renders.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/point_cloud.h"
#include "common/rigid_transform.h"

namespace smnet::sim {

// How a material varies its colour over a surface, evaluated in the mesh's own frame.
enum class Pattern : uint8_t { kSolid, kStripes, kChecker, kNoise };

// An RGB image sampled by texture coordinates, u to the right and v up from the bottom-left corner,
// repeating outside [0, 1].
struct Texture {
  int width = 0;
  int height = 0;
  // Row-major texels, top row first (as images are stored).
  std::vector<Rgb> texels;
  // The nearest texel to (u, v).
  Rgb Sample(const Eigen::Vector2f& uv) const;
};

struct Material {
  Rgb base = Rgb(160, 160, 160);
  Rgb accent = Rgb(80, 80, 80);
  Pattern pattern = Pattern::kSolid;
  // Period of the pattern, metres.
  float period = 0.1f;
  // Optional image shared by meshes; where set (and the mesh has texture coordinates) it replaces the pattern.
  std::shared_ptr<const Texture> texture = nullptr;
  // Colour at `point` (mesh frame, metres) on this material.
  Rgb ColorAt(const Eigen::Vector3f& point) const;
};

// An indexed triangle mesh in its own frame, metres, z up.
struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  // Vertex indices of each triangle, counter-clockwise seen from outside.
  std::vector<Eigen::Vector3i> triangles;
  // Material index of each triangle (same length as `triangles`).
  std::vector<uint16_t> triangle_materials;
  std::vector<Material> materials;
  // Optional per-vertex colours (meshes loaded from files); when present they replace materials.
  std::vector<Rgb> vertex_colors;
  // Optional per-vertex texture coordinates (same length as `vertices`), used by textured materials.
  std::vector<Eigen::Vector2f> vertex_uvs;

  size_t num_triangles() const { return triangles.size(); }
  // Adds `material` and returns its index.
  uint16_t AddMaterial(const Material& material);
  // Appends `other` moved by `this_from_other`, keeping its materials (and texture coordinates, (0, 0)
  // for the vertices of a mesh without them).
  void Append(const TriangleMesh& other, const Rigid3d& this_from_other = Rigid3d());
  // Axis-aligned bounds (min, max) of the vertices.
  Eigen::Vector3f MinBound() const;
  Eigen::Vector3f MaxBound() const;
  // Throws InputError naming the problem if an index is out of range, a vertex or texture coordinate is
  // not finite, per-triangle / per-vertex arrays have the wrong length, or a texture's texels do not
  // match its size.
  void Check() const;
  // Colour of the surface at `point` (mesh frame) on `triangle` with barycentric (u, v): the vertex
  // colours, else the texel of a textured material, else the material's pattern.
  Rgb ColorAt(int triangle, float u, float v, const Eigen::Vector3f& point) const;
};

// Mesh builders; every shape is appended to `mesh` with `material`, placed by `mesh_from_shape`.
// An axis-aligned box of full extents `size` centred at the shape origin.
void AddBox(TriangleMesh* mesh, const Eigen::Vector3f& size, uint16_t material,
            const Rigid3d& mesh_from_shape = Rigid3d());
// A closed cylinder (or a cone frustum when radii differ) along +z from z = 0 to `height`.
void AddCylinder(TriangleMesh* mesh, float bottom_radius, float top_radius, float height, int segments,
                 uint16_t material, const Rigid3d& mesh_from_shape = Rigid3d());
// A closed ellipsoid with semi-axes `radii` centred at the shape origin.
void AddEllipsoid(TriangleMesh* mesh, const Eigen::Vector3f& radii, int rings, int segments, uint16_t material,
                  const Rigid3d& mesh_from_shape = Rigid3d());

// One mesh placed in the world.
struct SceneInstance {
  std::shared_ptr<const TriangleMesh> mesh;
  // Placement of the mesh's frame in the world (gravity-aligned).
  Yaw3d world_from_mesh;
  // uid of the target object this instance is, or -1 for static structure, furniture and clutter.
  int64_t object_uid = -1;
  // Ceilings are left out of top-down maps and navigation.
  bool is_ceiling = false;
};

struct Scene {
  std::vector<SceneInstance> instances;
};

}  // namespace smnet::sim
