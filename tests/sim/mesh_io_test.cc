#include "sim/mesh_io.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <utility>

#include "common/error.h"

namespace smnet::sim {
namespace {

const std::string kModels = "/usr/share/assimp/models/";

// A file under the test temp directory with `contents`, removed at scope exit.
class TempFile {
 public:
  TempFile(const std::string& name, const std::string& contents)
      : path_((std::filesystem::path(testing::TempDir()) / ("smnet_mesh_io_test_" + name)).string()) {
    std::ofstream(path_, std::ios::binary) << contents;
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  ~TempFile() {
    std::error_code error;
    std::filesystem::remove(path_, error);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

double SignedVolume(const TriangleMesh& mesh) {
  double volume = 0.0;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    volume += mesh.vertices[t[0]].cast<double>().dot(
                  mesh.vertices[t[1]].cast<double>().cross(mesh.vertices[t[2]].cast<double>())) /
              6.0;
  }
  return volume;
}

bool IsClosedAndConsistent(const TriangleMesh& mesh) {
  std::map<std::pair<int, int>, int> edges;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) ++edges[{t[k], t[(k + 1) % 3]}];
  }
  for (const auto& [edge, count] : edges) {
    if (count != 1 || edges.count({edge.second, edge.first}) != 1) return false;
  }
  return true;
}

std::string Base64(const std::string& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t chunk = 0;
    const size_t n = std::min<size_t>(3, bytes.size() - i);
    for (size_t k = 0; k < 3; ++k) chunk = (chunk << 8) | (k < n ? static_cast<uint8_t>(bytes[i + k]) : 0u);
    for (size_t k = 0; k < 4; ++k) out += k <= n ? kAlphabet[(chunk >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

TEST(LoadMeshFile, ObjBoxJoinsCornersIntoAClosedUnitCube) {
  const TriangleMesh mesh = LoadMeshFile(kModels + "OBJ/box.obj");
  mesh.Check();
  EXPECT_EQ(mesh.vertices.size(), 8u);
  EXPECT_EQ(mesh.num_triangles(), 12u);
  EXPECT_TRUE(mesh.MinBound().isApprox(Eigen::Vector3f(-0.5f, -0.5f, -0.5f)));
  EXPECT_TRUE(mesh.MaxBound().isApprox(Eigen::Vector3f(0.5f, 0.5f, 0.5f)));
  EXPECT_TRUE(IsClosedAndConsistent(mesh));
  EXPECT_NEAR(SignedVolume(mesh), 1.0, 1e-6);
  EXPECT_TRUE(mesh.vertex_colors.empty());
}

TEST(LoadMeshFile, PlyQuadsAreTriangulated) {
  const TriangleMesh mesh = LoadMeshFile(kModels + "PLY/cube.ply");
  EXPECT_EQ(mesh.vertices.size(), 8u);
  EXPECT_EQ(mesh.num_triangles(), 12u);
  EXPECT_TRUE(mesh.MinBound().isApprox(Eigen::Vector3f::Zero()));
  EXPECT_TRUE(mesh.MaxBound().isApprox(Eigen::Vector3f::Ones()));
  EXPECT_TRUE(IsClosedAndConsistent(mesh));
  EXPECT_NEAR(std::abs(SignedVolume(mesh)), 1.0, 1e-6);
}

TEST(LoadMeshFile, ObjVertexColoursAreKept) {
  const TriangleMesh mesh = LoadMeshFile(kModels + "OBJ/cube_with_vertexcolors.obj");
  mesh.Check();
  EXPECT_EQ(mesh.num_triangles(), 12u);
  // Normals are dropped, so each corner (one colour each) is one vertex.
  EXPECT_EQ(mesh.vertices.size(), 8u);
  ASSERT_EQ(mesh.vertex_colors.size(), mesh.vertices.size());
  int found = 0;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (mesh.vertices[i].isApprox(Eigen::Vector3f(0, 1, 1))) {
      // "v 0.0 1.0 1.0 0.87843 0.00000 0.03922" in the file.
      EXPECT_EQ(mesh.vertex_colors[i], Rgb(224, 0, 10));
      ++found;
    }
  }
  EXPECT_EQ(found, 1);
  EXPECT_TRUE(IsClosedAndConsistent(mesh));
}

TEST(LoadMeshFile, ObjMaterialsBecomeSolidDiffuseColours) {
  const TempFile mtl("two.mtl", "newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 0.5\n");
  const TempFile obj("two.obj",
                     "mtllib " + std::filesystem::path(mtl.path()).filename().string() +
                         "\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nusemtl red\nf 1 2 3\nusemtl blue\nf 1 3 4\n");
  const TriangleMesh mesh = LoadMeshFile(obj.path());
  mesh.Check();
  ASSERT_EQ(mesh.num_triangles(), 2u);
  EXPECT_TRUE(mesh.vertex_colors.empty());
  int red = 0, blue = 0;
  for (size_t t = 0; t < mesh.num_triangles(); ++t) {
    const Material& m = mesh.materials[mesh.triangle_materials[t]];
    EXPECT_EQ(m.pattern, Pattern::kSolid);
    red += m.base == Rgb(255, 0, 0);
    blue += m.base == Rgb(0, 0, 128);
  }
  EXPECT_EQ(red, 1);
  EXPECT_EQ(blue, 1);
}

TEST(LoadMeshFile, GltfNodeTransformsAreApplied) {
  // One triangle (0,0,0), (1,0,0), (0,1,0) under a node scaled by 2 inside a node translated by (10, 0, 3).
  std::string buffer(42, '\0');
  const float positions[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const uint16_t indices[3] = {0, 1, 2};
  std::memcpy(buffer.data(), positions, sizeof(positions));
  std::memcpy(buffer.data() + 36, indices, sizeof(indices));
  const std::string gltf = R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
    "nodes": [{"translation": [10, 0, 3], "children": [1]}, {"scale": [2, 2, 2], "mesh": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
    "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0, 1, 0, 1]}}],
    "buffers": [{"byteLength": 42, "uri": "data:application/octet-stream;base64,)" +
                           Base64(buffer) + R"("}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
                  {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}]})";
  const TempFile file("triangle.gltf", gltf);
  const TriangleMesh mesh = LoadMeshFile(file.path());
  ASSERT_EQ(mesh.num_triangles(), 1u);
  ASSERT_EQ(mesh.vertices.size(), 3u);
  EXPECT_TRUE(mesh.MinBound().isApprox(Eigen::Vector3f(10, 0, 3)));
  EXPECT_TRUE(mesh.MaxBound().isApprox(Eigen::Vector3f(12, 2, 3)));
  EXPECT_EQ(mesh.materials[mesh.triangle_materials[0]].base, Rgb(0, 255, 0));
}

TEST(LoadMeshFile, MissingNonMeshAndTriangleFreeFilesThrowInputErrorNamingThePath) {
  const std::string missing = testing::TempDir() + "/smnet_no_such_mesh.obj";
  try {
    LoadMeshFile(missing);
    FAIL() << "no error for a missing file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  const TempFile text("notes.txt", "This is not a mesh, just some words.\n");
  try {
    LoadMeshFile(text.path());
    FAIL() << "no error for a text file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(text.path()), std::string::npos) << e.what();
  }
  EXPECT_THROW(LoadMeshFile(kModels + "OBJ/point_cloud.obj"), InputError);
  const TempFile lines("lines.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nl 1 2\nl 2 3\n");
  EXPECT_THROW(LoadMeshFile(lines.path()), InputError);
}

}  // namespace
}  // namespace smnet::sim
