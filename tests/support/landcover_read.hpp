#pragma once
// Land cover read back from a written glTF (docs/landscape.md "Land cover"): the terrain
// primitive that lists the EXT_structural_metadata property texture, its positions, triangles and
// the texture coordinates the texture reads, the decoded PNG (one channel per layer), and per
// layer (property "<layer>_class" of the texture) its channel, the enum's names and the layer's
// property table. Shared by tests/ops/test_landcover.cpp and test_landscape_cesium.cpp.
#include <array>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/support.hpp"

namespace tg::test {

struct LandCoverRead {
  Gltf g;
  std::vector<double> pos, uv, idx;  // the terrain primitive's (scene positions: east = x, north = -z)
  int w = 0, h = 0, channels = 0;    // the PNG's size and channels (1, or 3 for several layers)
  std::vector<unsigned char> all;    // every channel, interleaved (w * h * channels)
  std::vector<unsigned char> px;     // channel 0 (the first layer), w * h
  struct Layer {
    std::string property;            // e.g. landcover_class, soil_class
    int channel = 0;
    std::map<int, std::string> names;  // the enum: value -> class name
    nlohmann::json table;            // the layer's property table (named after the layer)
  };
  std::vector<Layer> layers;
  std::map<int, std::string> names;  // layers[0]'s
  nlohmann::json table, klass;       // layers[0]'s table; the texel class

  // Layer `layer`'s value of the texel at uv (u, v).
  [[nodiscard]] int texel(double u, double v, std::size_t layer = 0) const;
  // Layer `layer`'s value at scene (east, north) (metres from the glTF origin) through the uvs
  // interpolated in the terrain triangle under it; -1 off the mesh.
  [[nodiscard]] int classAt(double east, double north, std::size_t layer = 0) const;
  // A FLOAT64 or STRING column of layer `layer`'s property table at row `r`.
  [[nodiscard]] double number(const std::string& prop, int r, std::size_t layer = 0) const;
  [[nodiscard]] std::string text(const std::string& prop, int r, std::size_t layer = 0) const;
};

// Points across every triangle of `c`'s terrain at barycentric (i/8, j/8), 0 < i, j, i + j < 8:
// fn(scene (east, north, up), u, v) with the uvs interpolated there.
void forEachSample(const LandCoverRead& c, const std::function<void(const std::array<double, 3>& p, double u, double v)>& fn);

// The `nth` primitive listing a property texture (0: the first). Checks (EXPECT) what every land
// cover texture is: NEAREST sampling, a PNG, SCALAR UINT8 properties, one enum per layer.
LandCoverRead readLandCover(const std::filesystem::path& glb, std::size_t nth = 0);

}  // namespace tg::test
