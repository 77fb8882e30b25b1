#pragma once
// Wavefront OBJ output: `<name>.obj`, `<name>.mtl` beside it and one texture file per draped
// image (`<name>_<mesh>.png` or `.jpg`, export/scene_files.hpp), all in the .obj's folder.
//
// Axes as the glTF writer's (export/gltf.hpp; OBJ is conventionally y-up): x = east, y = up,
// z = -north, metres around the model's frame origin; positions are the mesh's float32 values
// written exactly (shortest round-trip decimal), so a reader gets the same bounding box as from
// the GLB of the same model. Each role is one object (`o` "terrain", "buildings", "roads",
// "other"), in the order of the meshes; each mesh is a group of it with its own material (`g`
// and `usemtl`, named after Mesh.name made safe, made unique). Materials: textured meshes white
// with `map_Kd`; buildings light grey, roads dark grey, the rest white; `illum 1` (diffuse, no
// specular). uvs are written as `vt u (1 - v)` (OBJ's v grows upwards). Mesh::lines become
// `l` statements. Per-feature ids and tables have no place in OBJ and are left out.
// The georeference is not in the file (OBJ has none): comment lines given in ObjOptions::header
// go at the top; the output format (src/outputs) writes the sidecars.
// Every file is written atomically (core/atomic_file.hpp). Throws tg::Error for an empty model
// or a mesh the writers refuse (export/scene_files.hpp checkWritableMesh).
#include <filesystem>
#include <string>
#include <vector>

#include "core/atomic_file.hpp"
#include "data/mesh.hpp"
#include "export/scene_files.hpp"

namespace tg {

struct ObjOptions {
  TextureFileOptions textures;      // encoding and size limit of the texture files
  std::vector<std::string> header;  // comment lines written first (without the leading "# ")
  Publish publish = Publish::Now;   // of the .obj and .mtl (textures: textures.publish)
};

struct ObjReport {
  std::filesystem::path obj, mtl;
  std::vector<TextureFile> textures;
  std::size_t triangles = 0, vertices = 0, lines = 0;
};

ObjReport writeObj(const Model& model, const std::filesystem::path& path, const ObjOptions& options = {});

}  // namespace tg
