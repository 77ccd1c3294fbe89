// Loading triangle meshes from model files (OBJ, PLY, glTF 2, ...) with Assimp.
#pragma once

#include <string>

#include "sim/mesh.h"

namespace smnet::sim {

// The triangles of every mesh in the model file `path`, with node transforms applied and identical vertices
// joined, in the file's own axes and units (no up-axis or scale conversion). Per-vertex colours are kept
// when the file has them; otherwise each file material's diffuse colour becomes a solid Material.
// Throws InputError naming `path` when Assimp cannot read the file or it holds no triangles.
TriangleMesh LoadMeshFile(const std::string& path);

}  // namespace smnet::sim
