#pragma once
// What the model writers that keep textures in files beside the model (OBJ; OpenFlight and
// COLLADA through OpenSceneGraph, src/osg) share: the group a mesh belongs to, its material's
// name and colour, the checks a mesh must pass, and the texture files.
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "core/atomic_file.hpp"
#include "data/mesh.hpp"
#include "export/image_encode.hpp"

namespace tg {

// The group of a role: "terrain", "buildings", "roads" or "other".
std::string groupName(MeshRole role);

// `name` with every character outside [A-Za-z0-9_.-] replaced by '_' (names in OBJ/MTL statements
// end at white space; COLLADA ids and OpenFlight ids are kept to the same set). Never empty.
std::string safeName(const std::string& name);

// The diffuse colour (linear RGB, 0..1) of an untextured mesh of `role`, as the glTF writer gives
// it: buildings light grey (0.8, 0.8, 0.78), roads dark grey (0.35), the rest white.
struct Rgb { float r = 1, g = 1, b = 1; };
Rgb roleColour(MeshRole role);

// Throws tg::Error naming `what` (the file being written) and the mesh for a mesh the writers
// cannot write: a position count not a multiple of 3, no triangles and no lines, indices out of
// range, non-finite positions, normal or uv counts that do not match the vertices.
void checkWritableMesh(const Mesh& mesh, std::size_t index, const std::string& what);

struct TextureFileOptions {
  std::string format = "png";  // "png" or "jpeg"
  int jpegQuality = 90;        // 1..100
  int maxSize = 8192;          // pixels, either side; larger textures are downsampled (0 = never)
  Publish publish = Publish::Now;
};

struct TextureFile {
  std::filesystem::path path;  // where it was written
  int width = 0, height = 0;   // pixels, as written
  AlphaUse alpha = AlphaUse::Opaque;  // of the file as written (JPEG: always Opaque)
};

// The textures of `model` written as `<folder>/<stem>_<mesh name>.png|.jpg`, one file per distinct
// image (meshes sharing an image share the file). Returns, per mesh, the index of its file in
// `files` (-1: untextured, or no uvs). Throws tg::Error naming the mesh.
std::vector<int> writeTextureFiles(const Model& model, const std::filesystem::path& folder, const std::string& stem,
                                   const TextureFileOptions& options, std::vector<TextureFile>& files);

}  // namespace tg
