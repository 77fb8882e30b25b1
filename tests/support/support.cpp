#include "support/support.hpp"

#include <gtest/gtest.h>
#include <meshoptimizer.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iterator>
#include <fstream>

#include "support/implicit.hpp"

namespace tg::test {
namespace fs = std::filesystem;

std::optional<fs::path> sharedData(const std::string& relative) {
  fs::path root = TG_SHARED_DATA;
  if (const char* env = std::getenv("TG_SHARED_DATA")) root = env;
  const fs::path p = root / relative;
  if (fs::exists(p)) return p;
  return std::nullopt;
}

fs::path scratchDir(const std::string& name) {
  // CTest runs each test in its own process, in parallel: a folder per running test, so that
  // one test's set-up never removes another's files
  fs::path p = fs::path(TG_BINARY_DIR) / "test-scratch" / name;
  if (const auto* info = ::testing::UnitTest::GetInstance()->current_test_info()) {
    std::string t = std::string(info->test_suite_name()) + "." + info->name();
    for (char& c : t)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-')) c = '_';
    p /= t;
  }
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

fs::path sourceDir() { return TG_SOURCE_DIR; }

std::string readFile(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
fs::path theatergenExe() { return fs::path(TG_BINARY_DIR) / "src" / "cli" / "theatergen"; }

int run(const std::vector<std::string>& argv, std::string* output) {
  int pipefd[2];
  if (pipe(pipefd) != 0) return -1;
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(pipefd[1], 1);
    dup2(pipefd[1], 2);
    close(pipefd[0]);
    close(pipefd[1]);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execvp(args[0], args.data());
    _exit(127);
  }
  close(pipefd[1]);
  std::string out;
  std::array<char, 4096> buf{};
  ssize_t n;
  while ((n = read(pipefd[0], buf.data(), buf.size())) > 0) out.append(buf.data(), static_cast<std::size_t>(n));
  close(pipefd[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (output) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

ValidatorReport validateGltf(const fs::path& file) {
  ValidatorReport r;
  std::string out;
  const int rc = run({"node", TG_VALIDATOR, file.string()}, &out);
  if (rc != 0 && rc != 1) {
    ADD_FAILURE() << "glTF validator could not run on " << file << " (exit " << rc << "): " << out
                  << "\nrun scripts/setup.sh to install it";
    return r;
  }
  try {
    r.json = nlohmann::json::parse(out);
    const auto& issues = r.json.at("issues");
    r.errors = issues.at("numErrors").get<int>();
    r.warnings = issues.at("numWarnings").get<int>();
    r.infos = issues.at("numInfos").get<int>();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "cannot read validator report for " << file << ": " << e.what() << "\n" << out.substr(0, 2000);
  }
  return r;
}

}  // namespace tg::test

namespace tg::test {

namespace {
std::vector<unsigned char> base64Decode(const std::string& in) {
  static const std::string chars = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::vector<unsigned char> out;
  int val = 0, bits = -8;
  for (unsigned char c : in) {
    const auto pos = chars.find(static_cast<char>(c));
    if (pos == std::string::npos) continue;
    val = (val << 6) + static_cast<int>(pos);
    bits += 6;
    if (bits >= 0) {
      out.push_back(static_cast<unsigned char>((val >> bits) & 0xFF));
      bits -= 8;
    }
  }
  return out;
}

// Decodes one EXT_meshopt_compression view into `g.decoded`; false (and a failure) when it cannot.
bool decodeMeshoptView(Gltf& g, const nlohmann::json& view) {
  const auto& ext = view.at("extensions").at("EXT_meshopt_compression");
  const std::size_t count = ext.at("count").get<std::size_t>(), stride = ext.at("byteStride").get<std::size_t>();
  const std::size_t from = ext.value("byteOffset", std::size_t{0}), length = ext.at("byteLength").get<std::size_t>();
  const std::size_t buffer = view.at("buffer").get<std::size_t>(), at = view.value("byteOffset", std::size_t{0});
  const std::string mode = ext.at("mode").get<std::string>(), filter = ext.value("filter", std::string("NONE"));
  EXPECT_EQ(ext.at("buffer").get<int>(), 0) << "compressed data in the GLB buffer";
  EXPECT_EQ(view.at("byteLength").get<std::size_t>(), count * stride) << "EXT_meshopt_compression: byteLength = byteStride x count";
  auto& out = g.decoded[buffer];
  out.resize(std::max(out.size(), g.json.at("buffers").at(buffer).at("byteLength").get<std::size_t>()));
  if (from + length > g.bin.size() || at + count * stride > out.size()) {
    ADD_FAILURE() << "EXT_meshopt_compression view out of its buffers: " << view.dump();
    return false;
  }
  const unsigned char* src = g.bin.data() + from;
  unsigned char* dst = out.data() + at;
  int rc = -1;
  if (mode == "ATTRIBUTES") rc = meshopt_decodeVertexBuffer(dst, count, stride, src, length);
  if (mode == "TRIANGLES") rc = meshopt_decodeIndexBuffer(dst, count, stride, src, length);
  if (mode == "INDICES") rc = meshopt_decodeIndexSequence(dst, count, stride, src, length);
  if (rc != 0) {
    ADD_FAILURE() << "meshoptimizer cannot decode view (" << mode << ", error " << rc << "): " << view.dump();
    return false;
  }
  if (filter == "OCTAHEDRAL") meshopt_decodeFilterOct(dst, count, stride);
  if (filter == "QUATERNION") meshopt_decodeFilterQuat(dst, count, stride);
  if (filter == "EXPONENTIAL") meshopt_decodeFilterExp(dst, count, stride);
  return true;
}

void decodeMeshopt(Gltf& g) {
  for (const auto& view : g.json.value("bufferViews", nlohmann::json::array()))
    if (view.contains("extensions") && view["extensions"].contains("EXT_meshopt_compression") && !decodeMeshoptView(g, view)) return;
}

// One component of an accessor at `p`, widened (and dequantized when normalized).
double component(const unsigned char* p, int ct, bool normalized) {
  auto read = [p](auto v) {
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
  };
  switch (ct) {
    case 5126: return read(float{});
    case 5125: return read(std::uint32_t{});
    case 5123: return normalized ? read(std::uint16_t{}) / 65535.0 : read(std::uint16_t{});
    case 5122: return normalized ? std::max(read(std::int16_t{}) / 32767.0, -1.0) : read(std::int16_t{});
    case 5121: return normalized ? read(std::uint8_t{}) / 255.0 : read(std::uint8_t{});
    case 5120: return normalized ? std::max(read(std::int8_t{}) / 127.0, -1.0) : read(std::int8_t{});
    default: ADD_FAILURE() << "unknown componentType " << ct; return 0;
  }
}

}  // namespace

Gltf readGltf(const fs::path& file) {
  Gltf g;
  std::ifstream in(file, std::ios::binary);
  std::vector<unsigned char> data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto u32 = [&](std::size_t off) {
    return static_cast<std::uint32_t>(data[off]) | (static_cast<std::uint32_t>(data[off + 1]) << 8) |
           (static_cast<std::uint32_t>(data[off + 2]) << 16) | (static_cast<std::uint32_t>(data[off + 3]) << 24);
  };
  try {
    if (data.size() >= 20 && u32(0) == 0x46546C67u) {  // "glTF"
      const std::uint32_t jsonLen = u32(12);
      g.json = nlohmann::json::parse(data.begin() + 20, data.begin() + 20 + jsonLen);
      const std::size_t binOff = 20 + jsonLen;
      if (binOff + 8 <= data.size()) {
        const std::uint32_t binLen = u32(binOff);
        g.bin.assign(data.begin() + static_cast<long>(binOff + 8), data.begin() + static_cast<long>(binOff + 8 + binLen));
      }
    } else {
      g.json = nlohmann::json::parse(data.begin(), data.end());
      const std::string uri = g.json.at("buffers").at(0).at("uri").get<std::string>();
      const auto comma = uri.find(',');
      g.bin = base64Decode(uri.substr(comma + 1));
    }
    decodeMeshopt(g);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "cannot read glTF " << file << ": " << e.what();
  }
  return g;
}

const std::vector<unsigned char>& Gltf::bufferBytes(std::size_t buffer) const {
  static const std::vector<unsigned char> none;
  if (buffer == 0) return bin;
  auto it = decoded.find(buffer);
  return it == decoded.end() ? none : it->second;
}

const nlohmann::json* Gltf::nodeOf(int mesh) const {
  if (!json.contains("nodes")) return nullptr;
  for (const auto& node : json.at("nodes"))
    if (node.contains("mesh") && node["mesh"].get<int>() == mesh) return &node;
  return nullptr;
}

std::vector<double> Gltf::accessor(int index) const {
  const auto& acc = json.at("accessors").at(static_cast<std::size_t>(index));
  const auto& view = json.at("bufferViews").at(acc.at("bufferView").get<std::size_t>());
  const std::size_t count = acc.at("count").get<std::size_t>();
  const std::string type = acc.at("type").get<std::string>();
  const std::size_t comps = type == "SCALAR" ? 1 : type == "VEC2" ? 2 : type == "VEC3" ? 3 : 4;
  const int ct = acc.at("componentType").get<int>();
  const bool normalized = acc.value("normalized", false);
  const std::size_t csize = ct == 5126 || ct == 5125 ? 4 : ct == 5123 || ct == 5122 ? 2 : 1;
  const std::size_t stride = view.value("byteStride", comps * csize);
  const std::size_t base = view.value("byteOffset", std::size_t{0}) + acc.value("byteOffset", std::size_t{0});
  const auto& bytes = bufferBytes(view.value("buffer", std::size_t{0}));
  if (count > 0 && base + (count - 1) * stride + comps * csize > bytes.size()) {
    ADD_FAILURE() << "accessor " << index << " reads past its buffer";
    return {};
  }
  std::vector<double> out;
  out.reserve(count * comps);
  for (std::size_t i = 0; i < count; ++i)
    for (std::size_t c = 0; c < comps; ++c) out.push_back(component(bytes.data() + base + i * stride + c * csize, ct, normalized));
  return out;
}

std::vector<double> Gltf::positions(int mesh, int prim) const {
  const auto& p = json.at("meshes").at(static_cast<std::size_t>(mesh)).at("primitives").at(static_cast<std::size_t>(prim));
  std::vector<double> pos = accessor(p.at("attributes").at("POSITION").get<int>());
  const nlohmann::json* node = nodeOf(mesh);
  if (!node) return pos;
  EXPECT_FALSE(node->contains("rotation") || node->contains("matrix")) << "the writer sets scale and translation only";
  std::array<double, 3> s{1, 1, 1}, t{0, 0, 0};
  for (std::size_t k = 0; k < 3; ++k) {
    if (node->contains("scale")) s[k] = node->at("scale").at(k).get<double>();
    if (node->contains("translation")) t[k] = node->at("translation").at(k).get<double>();
  }
  for (std::size_t i = 0; i < pos.size(); ++i) pos[i] = pos[i] * s[i % 3] + t[i % 3];
  return pos;
}

std::vector<double> Gltf::indices(int mesh, int prim) const {
  const auto& p = json.at("meshes").at(static_cast<std::size_t>(mesh)).at("primitives").at(static_cast<std::size_t>(prim));
  return accessor(p.at("indices").get<int>());
}

}  // namespace tg::test

namespace tg::test {

namespace {

void collectTiles(const nlohmann::json& tile, const fs::path& dir, int depth, bool leavesOnly, std::vector<LeafContent>& out) {
  const bool leaf = !tile.contains("children") || tile.at("children").empty();
  if (!leaf)
    for (const auto& c : tile.at("children")) collectTiles(c, dir, depth + 1, leavesOnly, out);
  if (!leaf && leavesOnly) return;
  std::vector<std::string> uris;
  if (tile.contains("content")) uris.push_back(tile.at("content").at("uri").get<std::string>());
  if (tile.contains("contents"))
    for (const auto& c : tile.at("contents")) uris.push_back(c.at("uri").get<std::string>());
  for (const auto& uri : uris) {
    LeafContent lc;
    lc.file = dir / uri;
    lc.depth = depth;
    lc.leaf = leaf;
    lc.box = tile.at("boundingVolume").at("box");
    const Gltf g = readGltf(lc.file);
    for (const auto& node : g.json.value("nodes", nlohmann::json::array())) {
      if (!node.contains("mesh")) continue;
      const int m = node.at("mesh").get<int>();
      EnuMesh& em = lc.meshes[node.value("name", std::string())];
      if (node.contains("scale")) em.step = std::max(em.step, node.at("scale").at(0).get<double>());
      const std::size_t prims = g.json.at("meshes").at(static_cast<std::size_t>(m)).at("primitives").size();
      for (std::size_t p = 0; p < prims; ++p) {
        const auto& prim = g.json.at("meshes").at(static_cast<std::size_t>(m)).at("primitives").at(p);
        if (prim.value("mode", 4) != 4) continue;  // triangles only
        const auto pos = g.positions(m, static_cast<int>(p));
        const auto idx = g.indices(m, static_cast<int>(p));
        const auto base = static_cast<std::uint32_t>(em.v.size());
        for (std::size_t i = 0; i + 2 < pos.size(); i += 3) em.v.push_back({pos[i], -pos[i + 2], pos[i + 1]});  // positions(): node applied
        for (double x : idx) em.idx.push_back(base + static_cast<std::uint32_t>(x));
      }
    }
    out.push_back(std::move(lc));
  }
}

}  // namespace

std::vector<LeafContent> readTileContents(const fs::path& tileset, bool leavesOnly) {
  std::vector<LeafContent> out;
  std::ifstream in(tileset);
  try {
    const nlohmann::json ts = explicitTileset(nlohmann::json::parse(in), tileset.parent_path());  // an implicit one expanded
    collectTiles(ts.at("root"), tileset.parent_path(), 0, leavesOnly, out);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "cannot read tileset " << tileset << ": " << e.what();
  }
  return out;
}

std::vector<LeafContent> readLeafContents(const fs::path& tileset) { return readTileContents(tileset, true); }

}  // namespace tg::test
