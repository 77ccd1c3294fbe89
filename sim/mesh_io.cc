#include "sim/mesh_io.h"

#include <assimp/material.h>
#include <assimp/mesh.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>

#include "common/error.h"

namespace smnet::sim {
namespace {

uint8_t ToByte(float channel) {
  const float c = std::isfinite(channel) ? std::clamp(channel, 0.0f, 1.0f) : 0.0f;
  return static_cast<uint8_t>(std::lround(c * 255.0f));
}

Rgb ToRgb(const aiColor4D& color) { return Rgb(ToByte(color.r), ToByte(color.g), ToByte(color.b)); }

// A solid Material with the diffuse (or, for PBR files, base) colour of `material`.
Material SolidMaterial(const aiMaterial& material) {
  Material out;
  aiColor4D color;
  if (material.Get(AI_MATKEY_COLOR_DIFFUSE, color) == aiReturn_SUCCESS ||
      material.Get(AI_MATKEY_BASE_COLOR, color) == aiReturn_SUCCESS) {
    out.base = ToRgb(color);
    out.accent = out.base;
  }
  return out;
}

// The triangles of one Assimp mesh, with its material or its vertex colours.
TriangleMesh ConvertMesh(const aiScene& scene, const aiMesh& mesh) {
  TriangleMesh out;
  out.vertices.reserve(mesh.mNumVertices);
  for (unsigned i = 0; i < mesh.mNumVertices; ++i) {
    out.vertices.emplace_back(mesh.mVertices[i].x, mesh.mVertices[i].y, mesh.mVertices[i].z);
  }
  if (mesh.HasVertexColors(0)) {
    out.vertex_colors.reserve(mesh.mNumVertices);
    for (unsigned i = 0; i < mesh.mNumVertices; ++i) out.vertex_colors.push_back(ToRgb(mesh.mColors[0][i]));
  }
  const uint16_t material = out.AddMaterial(
      mesh.mMaterialIndex < scene.mNumMaterials ? SolidMaterial(*scene.mMaterials[mesh.mMaterialIndex]) : Material());
  for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
    const aiFace& face = mesh.mFaces[f];
    // Points and lines that triangulation leaves are not surfaces.
    if (face.mNumIndices != 3) continue;
    out.triangles.emplace_back(face.mIndices[0], face.mIndices[1], face.mIndices[2]);
    out.triangle_materials.push_back(material);
  }
  return out;
}

}  // namespace

TriangleMesh LoadMeshFile(const std::string& path) {
  Assimp::Importer importer;
  // Normals and texture coordinates are not used; dropping them lets vertices that differ only in them join.
  importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS, aiComponent_NORMALS | aiComponent_TANGENTS_AND_BITANGENTS |
                                                          aiComponent_TEXCOORDS | aiComponent_BONEWEIGHTS |
                                                          aiComponent_ANIMATIONS | aiComponent_TEXTURES |
                                                          aiComponent_LIGHTS | aiComponent_CAMERAS);
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(path, aiProcess_RemoveComponent | aiProcess_Triangulate |
                                                     aiProcess_SortByPType | aiProcess_JoinIdenticalVertices |
                                                     aiProcess_PreTransformVertices | aiProcess_ValidateDataStructure);
  if (scene == nullptr) throw InputError("LoadMeshFile: cannot read " + path + ": " + importer.GetErrorString());
  TriangleMesh out;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) out.Append(ConvertMesh(*scene, *scene->mMeshes[m]));
  if (out.triangles.empty()) throw InputError("LoadMeshFile: " + path + " holds no triangles");
  try {
    out.Check();
  } catch (const InputError& e) {
    throw InputError("LoadMeshFile: " + path + ": " + e.what());
  }
  return out;
}

}  // namespace smnet::sim
