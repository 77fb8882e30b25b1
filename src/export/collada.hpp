#pragma once
// COLLADA 1.4.1 output (.dae): one XML document of the model plus one texture file per draped
// image beside it (export/scene_files.hpp), linked by relative URIs.
//
// Written directly (collada.cpp says why not through OpenSceneGraph). Axes: x = east, y = north,
// z = up, metres around the model's frame origin (<up_axis>Z_UP</up_axis>, <unit meter="1"/>);
// positions are the mesh's float32 values written exactly (shortest round-trip decimal). The
// visual scene has one node per role ("terrain", "buildings", "roads", "other": id and name),
// each holding one node per mesh (named after Mesh.name made safe) instancing its geometry.
// Geometry: <triangles> (and <lines> for Mesh::lines) whose VERTEX, NORMAL and TEXCOORD inputs
// share one index (offset 0); texture coordinates are (u, 1 - v). Materials are profile_COMMON
// <lambert> effects: the texture through a surface + sampler2D (clamp, trilinear), or the role's
// colour (roleColour). Per-feature ids and tables are left out (COLLADA has no place for them).
// Every file is written atomically. Throws tg::Error for an empty model or a mesh the writers
// refuse (checkWritableMesh).
#include <filesystem>
#include <vector>

#include "core/atomic_file.hpp"
#include "data/mesh.hpp"
#include "export/scene_files.hpp"

namespace tg {

struct ColladaOptions {
  TextureFileOptions textures;     // encoding and size of the texture files (and their publish)
  Publish publish = Publish::Now;  // of the .dae
};

struct ColladaReport {
  std::filesystem::path file;
  std::vector<TextureFile> textures;
  std::size_t triangles = 0, vertices = 0;
};

ColladaReport writeCollada(const Model& model, const std::filesystem::path& path, const ColladaOptions& options = {});

}  // namespace tg
