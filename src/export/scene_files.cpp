// Shared pieces of the file-per-texture model writers (export/scene_files.hpp).
#include "export/scene_files.hpp"

#include <cctype>
#include <cmath>
#include <map>
#include <set>

#include "core/diagnostics.hpp"
#include "data/image_ops.hpp"

namespace tg {

std::string groupName(MeshRole role) {
  switch (role) {
    case MeshRole::Terrain: return "terrain";
    case MeshRole::Buildings: return "buildings";
    case MeshRole::Roads: return "roads";
    case MeshRole::Water: return "water";
    case MeshRole::Vegetation: return "vegetation";
    case MeshRole::Other: break;
  }
  return "other";
}

std::string safeName(const std::string& name) {
  std::string s;
  for (char ch : name) {
    const auto u = static_cast<unsigned char>(ch);
    s.push_back((u < 128 && (std::isalnum(u) || ch == '_' || ch == '-' || ch == '.')) ? ch : '_');
  }
  return s.empty() ? std::string("unnamed") : s;
}

Rgb roleColour(MeshRole role) {
  if (role == MeshRole::Buildings) return {0.8f, 0.8f, 0.78f};
  if (role == MeshRole::Roads) return {0.35f, 0.35f, 0.35f};
  if (role == MeshRole::Water) return {0.12f, 0.35f, 0.55f};
  if (role == MeshRole::Vegetation) return {0.20f, 0.36f, 0.16f};
  return {};
}

void checkWritableMesh(const Mesh& mesh, std::size_t index, const std::string& what) {
  const std::string label = mesh.name.empty() ? "mesh_" + std::to_string(index) : mesh.name;
  const std::string where = "cannot write " + what + ": mesh '" + label + "' ";
  const std::size_t nv = mesh.vertexCount();
  if (mesh.positions.size() % 3 != 0) throw Error(where + "has a position count that is not a multiple of 3");
  if (mesh.indices.size() % 3 != 0) throw Error(where + "has an index count that is not a multiple of 3");
  if (mesh.lines.size() % 2 != 0) throw Error(where + "has a line index count that is not a multiple of 2");
  if ((mesh.triangleCount() == 0 && mesh.lines.empty()) || nv == 0)
    throw Error(where + "has no triangles", "remove empty meshes before writing, or check the step that built it");
  if (!mesh.normals.empty() && mesh.normals.size() != mesh.positions.size())
    throw Error(where + "has " + std::to_string(mesh.normals.size() / 3) + " normals for " + std::to_string(nv) + " vertices",
                "normals must be empty or one per vertex");
  if (!mesh.uvs.empty() && mesh.uvs.size() != 2 * nv)
    throw Error(where + "has " + std::to_string(mesh.uvs.size() / 2) + " uvs for " + std::to_string(nv) + " vertices",
                "uvs must be empty or one pair per vertex");
  for (std::uint32_t i : mesh.indices)
    if (i >= nv) throw Error(where + "has a triangle index " + std::to_string(i) + " out of range (" + std::to_string(nv) + " vertices)");
  for (std::uint32_t i : mesh.lines)
    if (i >= nv) throw Error(where + "has a line index " + std::to_string(i) + " out of range (" + std::to_string(nv) + " vertices)");
  for (float p : mesh.positions)
    if (!std::isfinite(p)) throw Error(where + "has a non-finite vertex position (NaN or infinity)", "fill NoData before meshing");
}

std::vector<int> writeTextureFiles(const Model& model, const std::filesystem::path& folder, const std::string& stem,
                                   const TextureFileOptions& options, std::vector<TextureFile>& files) {
  std::vector<int> of(model.meshes.size(), -1);
  std::map<const Image*, int> seen;
  std::set<std::string> names;
  const bool jpeg = options.format == "jpeg";
  for (std::size_t i = 0; i < model.meshes.size(); ++i) {
    const Mesh& m = model.meshes[i];
    if (!m.texture || m.uvs.empty()) continue;
    if (auto it = seen.find(m.texture.get()); it != seen.end()) {
      of[i] = it->second;
      continue;
    }
    const std::string label = m.name.empty() ? "mesh_" + std::to_string(i) : m.name;
    std::string name = safeName(stem + "_" + label);
    for (int k = 1; names.count(name); ++k) name = safeName(stem + "_" + label + "_" + std::to_string(k));
    names.insert(name);
    TextureFile f;
    f.path = folder / (name + (jpeg ? ".jpg" : ".png"));
    try {
      const Image img = downsampleToFit(*m.texture, options.maxSize);
      const std::vector<std::uint8_t> bytes = jpeg ? encodeJpeg(img, options.jpegQuality) : encodePng(img);
      f.alpha = jpeg ? AlphaUse::Opaque : alphaUse(img);
      AtomicFile out(f.path, options.publish);
      out.stream().write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
      out.commit();
      f.width = img.grid.width;
      f.height = img.grid.height;
    } catch (const Error& e) {
      throw Error("cannot write the texture of mesh '" + label + "' to '" + f.path.string() + "': " + e.what());
    }
    seen[m.texture.get()] = static_cast<int>(files.size());
    of[i] = static_cast<int>(files.size());
    files.push_back(f);
  }
  return of;
}

}  // namespace tg
