#pragma once
// Helpers shared by the tests.
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tg::test {

// ../shared/data (or $TG_SHARED_DATA) / relative; nullopt when absent (the caller skips).
std::optional<std::filesystem::path> sharedData(const std::string& relative);
// Skips the current test with a clear message when the shared file is missing.
#define TG_REQUIRE_SHARED(var, rel)                                                             \
  auto var##_opt = ::tg::test::sharedData(rel);                                                 \
  if (!var##_opt) GTEST_SKIP() << "shared data '" << (rel) << "' not found (set TG_SHARED_DATA)"; \
  const std::filesystem::path var = *var##_opt

// A fresh empty folder under the build tree for one test.
std::filesystem::path scratchDir(const std::string& name);

struct ValidatorReport {
  int errors = -1, warnings = 0, infos = 0;
  nlohmann::json json;  // the validator's full report
};
// Runs the Khronos glTF-Validator (npm gltf-validator, via tools/validate-gltf.mjs) on a file.
// Fails the test (ADD_FAILURE) if the validator cannot be run.
ValidatorReport validateGltf(const std::filesystem::path& file);

// Runs a command (argument vector, no shell), returning exit status and captured stdout+stderr.
int run(const std::vector<std::string>& argv, std::string* output = nullptr);

std::filesystem::path sourceDir();
// The whole file as bytes (empty when unreadable).
std::string readFile(const std::filesystem::path& file);
std::filesystem::path theatergenExe();  // the built CLI

}  // namespace tg::test

namespace tg::test {

// A parsed .glb (or .gltf with a data: URI buffer): the JSON and the binary buffer, with the
// EXT_meshopt_compression views decoded (meshoptimizer's decoders and filters) into the buffers
// their bufferViews name (the fallback buffer, which holds no data in the file).
struct Gltf {
  nlohmann::json json;
  std::vector<unsigned char> bin;                              // buffer 0 as stored
  std::map<std::size_t, std::vector<unsigned char>> decoded;   // buffer index -> decoded views
  // Reads accessor `index` widened to double: floats (5126), integers (5120..5125), normalized
  // integers dequantized as KHR_mesh_quantization specifies (e.g. BYTE: max(c / 127, -1)).
  [[nodiscard]] std::vector<double> accessor(int index) const;
  // POSITION of mesh `mesh`, primitive `prim`, in the scene: through its node's scale and
  // translation (KHR_mesh_quantization's dequantization; the writer sets no rotation).
  [[nodiscard]] std::vector<double> positions(int mesh = 0, int prim = 0) const;
  [[nodiscard]] std::vector<double> indices(int mesh = 0, int prim = 0) const;
  // The first node drawing mesh `mesh` (null when none).
  [[nodiscard]] const nlohmann::json* nodeOf(int mesh) const;
  // The bytes of buffer `buffer` (0: bin, else its decoded views).
  [[nodiscard]] const std::vector<unsigned char>& bufferBytes(std::size_t buffer) const;
};
Gltf readGltf(const std::filesystem::path& file);  // ADD_FAILURE on malformed files

}  // namespace tg::test

namespace tg::test {

// `p` through a 3D Tiles `transform` (16 numbers, column-major), e.g. root frame -> ECEF.
inline std::array<double, 3> applyTransform(const nlohmann::json& m, const std::array<double, 3>& p) {
  std::array<double, 3> e{};
  for (std::size_t r = 0; r < 3; ++r)
    e[r] = m[r].get<double>() * p[0] + m[4 + r].get<double>() * p[1] + m[8 + r].get<double>() * p[2] + m[12 + r].get<double>();
  return e;
}

// A triangle mesh read back from a glTF, in (east, north, up): glTF's y-up undone.
struct EnuMesh {
  std::vector<std::array<double, 3>> v;
  std::vector<std::uint32_t> idx;  // triangles
  // The largest quantization step of its nodes (their scale: KHR_mesh_quantization), metres: each
  // vertex lies within step / 2 of where it was on every axis. 0: FLOAT positions.
  double step = 0;
};

// The contents of the leaf tiles (tiles without children) of a 3D Tiles tileset.json: one entry
// per content file, with its tile's bounding box (the 12 numbers of boundingVolume.box, in the
// root frame) and its meshes by node name in the root's ENU frame (tileset root.transform).
// Meshes of several primitives or nodes of one name are appended.
struct LeafContent {
  std::filesystem::path file;
  int depth = 0;      // the tile's depth in the tree (root 0)
  bool leaf = true;   // a tile without children
  nlohmann::json box;
  std::map<std::string, EnuMesh> meshes;
};
std::vector<LeafContent> readLeafContents(const std::filesystem::path& tileset);
// The same for every tile with content (leavesOnly false), parents after their children.
std::vector<LeafContent> readTileContents(const std::filesystem::path& tileset, bool leavesOnly = false);

}  // namespace tg::test
