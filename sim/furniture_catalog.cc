#include "sim/furniture_catalog.h"

#include <assimp/material.h>
#include <assimp/mesh.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <unzip.h>

#include <algorithm>
#include <assimp/IOSystem.hpp>
#include <assimp/Importer.hpp>
#include <assimp/MemoryIOWrapper.h>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>
#include <unordered_map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/error.h"
#include "common/logging.h"
#include "common/options.h"
#include "sim/sampling.h"

namespace smnet::sim {
namespace {

constexpr char kPropertiesFile[] = "PluginFurnitureCatalog.properties";

void AppendUtf8(uint32_t code, std::string* out) {
  if (code < 0x80) {
    out->push_back(static_cast<char>(code));
  } else if (code < 0x800) {
    out->push_back(static_cast<char>(0xC0 | (code >> 6)));
    out->push_back(static_cast<char>(0x80 | (code & 0x3F)));
  } else if (code < 0x10000) {
    out->push_back(static_cast<char>(0xE0 | (code >> 12)));
    out->push_back(static_cast<char>(0x80 | ((code >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (code & 0x3F)));
  } else {
    out->push_back(static_cast<char>(0xF0 | (code >> 18)));
    out->push_back(static_cast<char>(0x80 | ((code >> 12) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | ((code >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (code & 0x3F)));
  }
}

// The code points of a properties key or value with its escapes resolved (bytes are ISO 8859-1).
std::vector<uint32_t> Unescape(const std::string& raw) {
  std::vector<uint32_t> codes;
  for (size_t i = 0; i < raw.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(raw[i]);
    if (c != '\\' || i + 1 == raw.size()) {
      codes.push_back(c);
      continue;
    }
    const char e = raw[++i];
    if (e == 'u' && i + 4 < raw.size() && std::isxdigit(static_cast<unsigned char>(raw[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(raw[i + 2])) && std::isxdigit(static_cast<unsigned char>(raw[i + 3])) &&
        std::isxdigit(static_cast<unsigned char>(raw[i + 4]))) {
      codes.push_back(static_cast<uint32_t>(std::stoul(raw.substr(i + 1, 4), nullptr, 16)));
      i += 4;
    } else {
      codes.push_back(e == 't' ? '\t' : e == 'n' ? '\n' : e == 'r' ? '\r' : e == 'f' ? '\f' : static_cast<unsigned char>(e));
    }
  }
  return codes;
}

// UTF-8 of code points, joining UTF-16 surrogate pairs.
std::string ToUtf8(const std::vector<uint32_t>& codes) {
  std::string out;
  for (size_t i = 0; i < codes.size(); ++i) {
    uint32_t code = codes[i];
    if (code >= 0xD800 && code < 0xDC00 && i + 1 < codes.size() && codes[i + 1] >= 0xDC00 && codes[i + 1] < 0xE000) {
      code = 0x10000 + ((code - 0xD800) << 10) + (codes[++i] - 0xDC00);
    }
    AppendUtf8(code, &out);
  }
  return out;
}

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\f'; }

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string Trim(const std::string& s) {
  const size_t begin = s.find_first_not_of(" \t");
  if (begin == std::string::npos) return "";
  return s.substr(begin, s.find_last_not_of(" \t") - begin + 1);
}

// The positive, finite number under `key`; `where` names the entry in errors.
double PositiveNumber(const std::map<std::string, std::string>& properties, const std::string& key,
                      const std::string& where) {
  const auto it = properties.find(key);
  if (it == properties.end()) throw InputError(where + ": " + key + " is missing");
  char* end = nullptr;
  const double value = std::strtod(it->second.c_str(), &end);
  if (end == it->second.c_str() || Trim(end) != "" || !std::isfinite(value) || value <= 0.0) {
    throw InputError(where + ": " + key + " = '" + it->second + "' is not a number > 0");
  }
  return value;
}

// "a/./b/../c" -> "a/c", backslashes as slashes, no leading slash: how archive entries are named.
std::string NormalizePath(const std::string& path) {
  std::vector<std::string> parts;
  std::string part;
  for (size_t i = 0; i <= path.size(); ++i) {
    const char c = i < path.size() ? path[i] : '/';
    if (c != '/' && c != '\\') {
      part.push_back(c);
      continue;
    }
    if (part == "..") {
      if (!parts.empty()) parts.pop_back();
    } else if (!part.empty() && part != ".") {
      parts.push_back(part);
    }
    part.clear();
  }
  std::string out;
  for (const std::string& p : parts) out += (out.empty() ? "" : "/") + p;
  return out;
}

// 64-bit FNV-1a of `text`, mixed.
uint64_t HashText(const std::string& text) {
  uint64_t h = 0xCBF29CE484222325ull;
  for (unsigned char c : text) h = (h ^ c) * 0x100000001B3ull;
  return Mix64(h);
}

uint8_t ToByte(float channel) {
  const float c = std::isfinite(channel) ? std::clamp(channel, 0.0f, 1.0f) : 0.0f;
  return static_cast<uint8_t>(std::lround(c * 255.0f));
}

// Merges the vertices of `mesh` in each cube of side `cell` (mesh units) into the first of them and drops the
// triangles that collapse; materials and the kept vertices' texture coordinates are unchanged.
TriangleMesh ClusterVertices(const TriangleMesh& mesh, float cell) {
  TriangleMesh out;
  out.materials = mesh.materials;
  std::unordered_map<uint64_t, int> cells;
  std::vector<int> remap(mesh.vertices.size());
  const Eigen::Vector3f lo = mesh.MinBound();
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3f c = ((mesh.vertices[i] - lo) / cell).array().floor();
    const uint64_t key = (static_cast<uint64_t>(c.x()) << 42) | (static_cast<uint64_t>(c.y()) << 21) |
                         static_cast<uint64_t>(c.z());
    const auto [it, added] = cells.emplace(key, static_cast<int>(out.vertices.size()));
    if (added) {
      out.vertices.push_back(mesh.vertices[i]);
      if (!mesh.vertex_uvs.empty()) out.vertex_uvs.push_back(mesh.vertex_uvs[i]);
    }
    remap[i] = it->second;
  }
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i tri(remap[mesh.triangles[t][0]], remap[mesh.triangles[t][1]], remap[mesh.triangles[t][2]]);
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) continue;
    out.triangles.push_back(tri);
    out.triangle_materials.push_back(mesh.triangle_materials[t]);
  }
  return out;
}

}  // namespace

std::map<std::string, std::string> ParseJavaProperties(const std::string& text) {
  std::map<std::string, std::string> properties;
  size_t pos = 0;
  while (pos < text.size()) {
    // One logical line: natural lines joined while they end in an odd number of backslashes.
    std::string line;
    bool first = true;
    while (pos < text.size()) {
      const size_t end = text.find_first_of("\r\n", pos);
      std::string natural = text.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
      pos = end == std::string::npos ? text.size() : end + ((text[end] == '\r' && end + 1 < text.size() && text[end + 1] == '\n') ? 2 : 1);
      size_t start = 0;
      while (start < natural.size() && IsBlank(natural[start])) ++start;
      natural = natural.substr(start);
      if (first && (natural.empty() || natural[0] == '#' || natural[0] == '!')) break;
      first = false;
      size_t backslashes = 0;
      while (backslashes < natural.size() && natural[natural.size() - 1 - backslashes] == '\\') ++backslashes;
      if (backslashes % 2 == 1) {
        line += natural.substr(0, natural.size() - 1);
        continue;
      }
      line += natural;
      break;
    }
    if (line.empty()) continue;
    size_t key_end = 0;
    while (key_end < line.size() && line[key_end] != '=' && line[key_end] != ':' && !IsBlank(line[key_end])) {
      key_end += line[key_end] == '\\' ? 2 : 1;
    }
    key_end = std::min(key_end, line.size());
    size_t value = key_end;
    while (value < line.size() && IsBlank(line[value])) ++value;
    if (value < line.size() && (line[value] == '=' || line[value] == ':')) ++value;
    while (value < line.size() && IsBlank(line[value])) ++value;
    properties[ToUtf8(Unescape(line.substr(0, key_end)))] = ToUtf8(Unescape(line.substr(value)));
  }
  return properties;
}

std::string FurnitureEntry::Label() const {
  return catalog + ": entry " + std::to_string(index) + " (" + name + ")";
}

std::vector<FurnitureEntry> ParseFurnitureEntries(const std::string& properties_text, const std::string& catalog) {
  const std::map<std::string, std::string> properties = ParseJavaProperties(properties_text);
  std::set<int> indices;
  for (const auto& [key, value] : properties) {
    const size_t hash = key.rfind('#');
    if (hash == std::string::npos || hash + 1 == key.size()) continue;
    const std::string number = key.substr(hash + 1);
    if (number.find_first_not_of("0123456789") != std::string::npos || number.size() > 9) continue;
    indices.insert(std::stoi(number));
  }
  if (indices.empty()) throw InputError(catalog + ": " + kPropertiesFile + " has no entries (name#N, model#N, ...)");
  const auto header = properties.find("license");
  std::vector<FurnitureEntry> entries;
  for (int n : indices) {
    const std::string suffix = "#" + std::to_string(n);
    auto field = [&](const char* name) {
      const auto it = properties.find(name + suffix);
      return it == properties.end() ? std::string() : it->second;
    };
    FurnitureEntry entry;
    entry.catalog = catalog;
    entry.index = n;
    entry.name = field("name");
    const std::string where = catalog + ": entry " + std::to_string(n) + (entry.name.empty() ? "" : " (" + entry.name + ")");
    if (entry.name.empty()) throw InputError(where + ": name" + suffix + " is missing");
    entry.id = field("id");
    entry.category = field("category");
    entry.tags = field("tags");
    entry.creator = field("creator");
    entry.license = header == properties.end() ? "" : header->second;
    entry.model = NormalizePath(field("model"));
    if (entry.model.empty()) throw InputError(where + ": model" + suffix + " is missing");
    entry.size_cm = Eigen::Vector3d(PositiveNumber(properties, "width" + suffix, where),
                                    PositiveNumber(properties, "depth" + suffix, where),
                                    PositiveNumber(properties, "height" + suffix, where));
    const std::string rotation = field("modelRotation");
    if (!rotation.empty()) {
      std::istringstream in(rotation);
      for (int k = 0; k < 9; ++k) {
        if (!(in >> entry.model_rotation(k / 3, k % 3)) || !std::isfinite(entry.model_rotation(k / 3, k % 3))) {
          throw InputError(where + ": modelRotation" + suffix + " = '" + rotation + "' is not 9 numbers");
        }
      }
    }
    entry.door_or_window = field("doorOrWindow") == "true";
    const std::string drop = field("dropOnTopElevation");
    entry.drop_on_top_cm = entry.size_cm.z();
    if (!drop.empty()) {
      char* end = nullptr;
      entry.drop_on_top_cm = std::strtod(drop.c_str(), &end);
      if (end == drop.c_str() || Trim(end) != "" || !std::isfinite(entry.drop_on_top_cm)) {
        throw InputError(where + ": dropOnTopElevation" + suffix + " = '" + drop + "' is not a number");
      }
    }
    entries.push_back(std::move(entry));
  }
  return entries;
}

void FurnitureModelOptions::Check() const {
  CheckOptionRange("FurnitureModelOptions", "max_triangles", max_triangles, 100, 10000000);
  CheckOptionRange("FurnitureModelOptions", "max_texture_size", max_texture_size, 1, 16384);
}

// The archive's member files, read under a lock (a minizip handle is not thread-safe).
struct FurnitureCatalog::Archive {
  std::string path;
  unzFile zip = nullptr;
  // Member name -> position, and lower-cased member name -> member name for file names of the wrong case.
  std::map<std::string, unz64_file_pos> files;
  std::map<std::string, std::string> lower_names;
  std::mutex mutex;

  ~Archive() {
    if (zip != nullptr) unzClose(zip);
  }
  // The member called `name` (ignoring case where no member matches exactly), or "" when none does.
  std::string Find(const std::string& name) const {
    const std::string normal = NormalizePath(name);
    if (files.count(normal)) return normal;
    const auto it = lower_names.find(Lower(normal));
    return it == lower_names.end() ? "" : it->second;
  }
  std::string Read(const std::string& member) {
    std::lock_guard<std::mutex> lock(mutex);
    const auto it = files.find(member);
    if (it == files.end()) throw InputError(path + ": has no file " + member);
    unz64_file_pos position = it->second;
    unz_file_info64 info;
    if (unzGoToFilePos64(zip, &position) != UNZ_OK ||
        unzGetCurrentFileInfo64(zip, &info, nullptr, 0, nullptr, 0, nullptr, 0) != UNZ_OK ||
        unzOpenCurrentFile(zip) != UNZ_OK) {
      throw InputError(path + ": cannot open " + member);
    }
    std::string data(info.uncompressed_size, '\0');
    const int read = data.empty() ? 0 : unzReadCurrentFile(zip, data.data(), static_cast<unsigned>(data.size()));
    const int closed = unzCloseCurrentFile(zip);
    if (read != static_cast<int>(data.size()) || closed != UNZ_OK) throw InputError(path + ": cannot read " + member);
    return data;
  }

  // Lets Assimp read a model and its material library out of the archive.
  class IOSystem : public Assimp::IOSystem {
   public:
    explicit IOSystem(Archive* archive) : archive_(archive) {}
    bool Exists(const char* path) const override { return !archive_->Find(path).empty(); }
    char getOsSeparator() const override { return '/'; }
    Assimp::IOStream* Open(const char* path, const char* mode) override {
      const std::string member = archive_->Find(path);
      if (member.empty() || std::strchr(mode, 'w') != nullptr) return nullptr;
      const std::string data = archive_->Read(member);
      auto* buffer = new uint8_t[data.size()];
      std::memcpy(buffer, data.data(), data.size());
      return new Assimp::MemoryIOStream(buffer, data.size(), /*own=*/true);
    }
    void Close(Assimp::IOStream* stream) override { delete stream; }

   private:
    Archive* archive_;
  };
};

FurnitureCatalog::FurnitureCatalog(const std::string& path)
    : file_name_(std::filesystem::path(path).filename().string()), archive_(std::make_shared<Archive>()) {
  archive_->path = path;
  archive_->zip = unzOpen64(path.c_str());
  if (archive_->zip == nullptr) throw InputError(path + ": cannot be opened as a ZIP archive (.sh3f)");
  for (int r = unzGoToFirstFile(archive_->zip); r == UNZ_OK; r = unzGoToNextFile(archive_->zip)) {
    char name[4096];
    unz_file_info64 info;
    unz64_file_pos position;
    if (unzGetCurrentFileInfo64(archive_->zip, &info, name, sizeof(name), nullptr, 0, nullptr, 0) != UNZ_OK ||
        unzGetFilePos64(archive_->zip, &position) != UNZ_OK) {
      throw InputError(path + ": a damaged ZIP directory");
    }
    archive_->files[name] = position;
    archive_->lower_names.emplace(Lower(name), name);
  }
  if (!archive_->files.count(kPropertiesFile)) throw InputError(path + ": has no " + std::string(kPropertiesFile));
  entries_ = ParseFurnitureEntries(archive_->Read(kPropertiesFile), file_name_);
}

TriangleMesh FurnitureCatalog::LoadModel(const FurnitureEntry& entry, const FurnitureModelOptions& options) const {
  options.Check();
  const std::string where = entry.Label() + ", " + entry.model;
  Assimp::Importer importer;
  importer.SetIOHandler(new Archive::IOSystem(archive_.get()));
  // Normals and vertex colours are not used (Sweet Home 3D ignores OBJ vertex colours); texture coordinates are kept.
  importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS, aiComponent_NORMALS | aiComponent_TANGENTS_AND_BITANGENTS |
                                                          aiComponent_COLORS | aiComponent_BONEWEIGHTS |
                                                          aiComponent_ANIMATIONS | aiComponent_LIGHTS |
                                                          aiComponent_CAMERAS);
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(entry.model, aiProcess_RemoveComponent | aiProcess_Triangulate |
                                                            aiProcess_SortByPType | aiProcess_JoinIdenticalVertices |
                                                            aiProcess_PreTransformVertices);
  if (scene == nullptr) throw InputError(where + ": " + importer.GetErrorString());
  // No aiProcess_ValidateDataStructure: the OBJ reader leaves line faces in meshes flagged as triangles
  // only, which it rejects; such faces are skipped below and Check() validates the result.

  // One Material per file material, with its diffuse colour and, where the archive has it, its texture.
  const std::string folder = entry.model.substr(0, entry.model.rfind('/') + 1);
  TriangleMesh mesh;
  for (unsigned m = 0; m < scene->mNumMaterials; ++m) {
    const aiMaterial& file_material = *scene->mMaterials[m];
    Material material;
    aiColor4D color;
    if (file_material.Get(AI_MATKEY_COLOR_DIFFUSE, color) == aiReturn_SUCCESS) {
      material.base = Rgb(ToByte(color.r), ToByte(color.g), ToByte(color.b));
      material.accent = material.base;
    }
    aiString texture_path;
    if (file_material.GetTexture(aiTextureType_DIFFUSE, 0, &texture_path) == aiReturn_SUCCESS) {
      const std::string member = archive_->Find(folder + texture_path.C_Str());
      if (member.empty()) {
        spdlog::debug("{}: texture {} is not in the archive; its diffuse colour stays", where, texture_path.C_Str());
      } else {
        const std::string bytes = archive_->Read(member);
        cv::Mat image = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data())),
                                     cv::IMREAD_COLOR);
        if (image.empty()) throw InputError(where + ": texture " + member + " cannot be decoded");
        const int longest = std::max(image.cols, image.rows);
        if (longest > options.max_texture_size) {
          const double s = static_cast<double>(options.max_texture_size) / longest;
          cv::resize(image, image, cv::Size(std::max(1, static_cast<int>(image.cols * s)), std::max(1, static_cast<int>(image.rows * s))),
                     0, 0, cv::INTER_AREA);
        }
        auto texture = std::make_shared<Texture>();
        texture->width = image.cols;
        texture->height = image.rows;
        texture->texels.reserve(static_cast<size_t>(image.cols) * image.rows);
        for (int y = 0; y < image.rows; ++y) {
          for (int x = 0; x < image.cols; ++x) {
            const cv::Vec3b bgr = image.at<cv::Vec3b>(y, x);
            texture->texels.emplace_back(bgr[2], bgr[1], bgr[0]);
          }
        }
        material.texture = std::move(texture);
      }
    }
    mesh.AddMaterial(material);
  }
  if (mesh.materials.empty()) mesh.AddMaterial(Material());
  bool textured = false;
  for (unsigned k = 0; k < scene->mNumMeshes; ++k) textured = textured || scene->mMeshes[k]->HasTextureCoords(0);
  for (unsigned k = 0; k < scene->mNumMeshes; ++k) {
    const aiMesh& part = *scene->mMeshes[k];
    const int first = static_cast<int>(mesh.vertices.size());
    for (unsigned i = 0; i < part.mNumVertices; ++i) {
      mesh.vertices.emplace_back(part.mVertices[i].x, part.mVertices[i].y, part.mVertices[i].z);
      if (textured) {
        mesh.vertex_uvs.push_back(part.HasTextureCoords(0)
                                      ? Eigen::Vector2f(part.mTextureCoords[0][i].x, part.mTextureCoords[0][i].y)
                                      : Eigen::Vector2f::Zero());
      }
    }
    const uint16_t material =
        static_cast<uint16_t>(std::min<size_t>(part.mMaterialIndex, mesh.materials.size() - 1));
    for (unsigned f = 0; f < part.mNumFaces; ++f) {
      const aiFace& face = part.mFaces[f];
      if (face.mNumIndices != 3) continue;
      mesh.triangles.emplace_back(first + face.mIndices[0], first + face.mIndices[1], first + face.mIndices[2]);
      mesh.triangle_materials.push_back(material);
    }
  }
  if (mesh.triangles.empty()) throw InputError(where + ": holds no triangles");

  // Coarser and coarser vertex clustering until the model fits the triangle budget (before scaling, so the
  // model keeps the catalogue's size exactly).
  if (static_cast<int>(mesh.num_triangles()) > options.max_triangles) {
    const float longest = (mesh.MaxBound() - mesh.MinBound()).maxCoeff();
    TriangleMesh simplified;
    for (float cells = 512.0f; cells >= 4.0f; cells *= 0.8f) {
      simplified = ClusterVertices(mesh, longest / cells);
      if (static_cast<int>(simplified.num_triangles()) <= options.max_triangles) break;
    }
    spdlog::debug("{}: {} triangles simplified to {}", where, mesh.num_triangles(), simplified.num_triangles());
    mesh = std::move(simplified);
  }
  // Rotate in the model's y-up axes, scale the bounding box to width (x), height (y), depth (z), then
  // turn y up into z up (+y becomes +z, +z becomes -y) with the base at z = 0, centred in x and y.
  const Eigen::Matrix3f rotation = entry.model_rotation.cast<float>();
  for (Eigen::Vector3f& v : mesh.vertices) v = rotation * v;
  const Eigen::Vector3f lo = mesh.MinBound(), hi = mesh.MaxBound();
  const Eigen::Vector3f target = 0.01f * Eigen::Vector3f(entry.size_cm.x(), entry.size_cm.z(), entry.size_cm.y()).cast<float>();
  const Eigen::Vector3f extent = hi - lo;
  Eigen::Vector3f scale;
  for (int a = 0; a < 3; ++a) scale[a] = extent[a] > 0.0f ? target[a] / extent[a] : 0.0f;
  const Eigen::Vector3f centre(0.5f * (lo.x() + hi.x()), lo.y(), 0.5f * (lo.z() + hi.z()));
  for (Eigen::Vector3f& v : mesh.vertices) {
    const Eigen::Vector3f p = (v - centre).cwiseProduct(scale);
    v = Eigen::Vector3f(p.x(), -p.z(), p.y());
  }
  // Rotations with a negative determinant (mirrors) flip the winding; turn it back.
  if (rotation.determinant() < 0.0f) {
    for (Eigen::Vector3i& t : mesh.triangles) std::swap(t[1], t[2]);
  }

  try {
    mesh.Check();
  } catch (const InputError& e) {
    throw InputError(where + ": " + e.what());
  }
  return mesh;
}

bool FindFlatTop(const TriangleMesh& mesh, double z, Box3* top) {
  constexpr int kGrid = 5;
  constexpr double kNear = 0.03, kFlat = 0.01;
  const Eigen::Vector3d lo = mesh.MinBound().cast<double>(), hi = mesh.MaxBound().cast<double>();
  const Eigen::Vector2d centre = 0.5 * (lo + hi).head<2>(), extent = (hi - lo).head<2>();
  // Height of the topmost surface over (x, y), or -infinity where nothing is under it.
  auto top_z = [&](const Eigen::Vector2d& p) {
    double best = -std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3i& t : mesh.triangles) {
      const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>(), b = mesh.vertices[t[1]].cast<double>(),
                            c = mesh.vertices[t[2]].cast<double>();
      const double area = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
      if (std::abs(area) < 1e-12) continue;
      const double u = ((b.x() - p.x()) * (c.y() - p.y()) - (c.x() - p.x()) * (b.y() - p.y())) / area;
      const double v = ((c.x() - p.x()) * (a.y() - p.y()) - (a.x() - p.x()) * (c.y() - p.y())) / area;
      if (u < 0.0 || v < 0.0 || u + v > 1.0) continue;
      best = std::max(best, u * a.z() + v * b.z() + (1.0 - u - v) * c.z());
    }
    return best;
  };
  for (const double fraction : {0.8, 0.6, 0.4}) {
    double low = std::numeric_limits<double>::infinity(), high = -low;
    for (int i = 0; i < kGrid; ++i) {
      for (int j = 0; j < kGrid; ++j) {
        const Eigen::Vector2d offset((i + 0.5) / kGrid - 0.5, (j + 0.5) / kGrid - 0.5);
        const double h = top_z(centre + fraction * extent.cwiseProduct(offset));
        low = std::min(low, h);
        high = std::max(high, h);
      }
    }
    if (std::abs(low - z) > kNear || std::abs(high - z) > kNear || high - low > kFlat) continue;
    top->center = Eigen::Vector3d(centre.x(), centre.y(), high - 0.01);
    top->size = Eigen::Vector3d(fraction * extent.x(), fraction * extent.y(), 0.02);
    top->yaw = 0.0;
    return true;
  }
  return false;
}

std::vector<FurnitureModel> LoadAllModels(const FurnitureCatalog& catalog, const FurnitureModelOptions& options) {
  std::vector<FurnitureModel> models;
  for (const FurnitureEntry& entry : catalog.entries()) {
    try {
      models.push_back(FurnitureModel{entry, std::make_shared<const TriangleMesh>(catalog.LoadModel(entry, options))});
    } catch (const InputError& e) {
      spdlog::warn("skipping a furniture model: {}", e.what());
    }
  }
  return models;
}

void FurnitureTableOptions::Check() const {
  std::set<std::string> seen;
  for (const std::vector<std::string>* list : {&classes, &roles}) {
    for (const std::string& name : *list) {
      if (name.empty()) throw OptionsError("FurnitureTableOptions.classes / roles: an empty name");
      if (!seen.insert(name).second) {
        throw OptionsError("FurnitureTableOptions.classes / roles: '" + name + "' is listed twice");
      }
    }
  }
  for (const auto& [name, target] : names) {
    if (!seen.count(target)) {
      throw OptionsError("FurnitureTableOptions.names: '" + name + "' maps to '" + target +
                         "', which is neither in classes nor in roles");
    }
  }
}

bool FurnitureTableOptions::IsClass(const std::string& name) const {
  return std::find(classes.begin(), classes.end(), name) != classes.end();
}

std::string FurnitureTableOptions::Map(const FurnitureEntry& entry) const {
  if (entry.door_or_window) return "";
  const std::string category = Lower(entry.category);
  for (const std::string& excluded : excluded_categories) {
    if (Lower(excluded) == category) return "";
  }
  const auto it = names.find(Lower(entry.name));
  return it == names.end() ? "" : it->second;
}

void ReadOptions(const OptionsNode& node, FurnitureTableOptions* options) {
  node.Get("classes", &options->classes);
  node.Get("roles", &options->roles);
  node.Get("excluded_categories", &options->excluded_categories);
  if (node.Has("names")) {
    const OptionsNode names = node.Child("names");
    options->names.clear();
    for (const std::string& key : names.Keys()) {
      std::string target;
      names.Get(key, &target);
      if (!options->names.emplace(Lower(key), target).second) {
        throw OptionsError(names.Where(key) + "the name is listed twice (names are compared ignoring case)");
      }
    }
  }
}

std::string ModelKey(const FurnitureEntry& entry) { return entry.catalog + ":" + entry.model; }

std::map<std::string, Split> SplitFurnitureModels(const std::vector<FurnitureEntry>& entries,
                                                  const FurnitureTableOptions& table, double val_fraction,
                                                  double test_fraction) {
  // The distinct models of each class or role, in hash order (ties by key).
  std::map<std::string, std::vector<std::pair<uint64_t, std::string>>> models;
  std::set<std::string> keys;
  for (const FurnitureEntry& entry : entries) {
    const std::string target = table.Map(entry);
    const std::string key = ModelKey(entry);
    if (target.empty() || !keys.insert(key).second) continue;
    models[target].emplace_back(HashText(key), key);
  }
  std::map<std::string, Split> splits;
  for (auto& [target, list] : models) {
    std::sort(list.begin(), list.end());
    const int n = static_cast<int>(list.size());
    const int at_least = n >= 3 ? 1 : 0;
    const int test = std::max(at_least, static_cast<int>(std::lround(test_fraction * n)));
    const int val = std::max(at_least, static_cast<int>(std::lround(val_fraction * n)));
    for (int i = 0; i < n; ++i) {
      splits[list[i].second] = i < test ? Split::kTest : i < test + val ? Split::kVal : Split::kTrain;
    }
  }
  return splits;
}

}  // namespace smnet::sim
