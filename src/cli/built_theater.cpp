// A built theater read back from its output folder (cli/built_theater.hpp).
#include "cli/built_theater.hpp"

#include <algorithm>
#include <cstring>
#include <fstream>

#include "core/diagnostics.hpp"
#include "core/strings.hpp"
#include "graph/node_cache.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

bool isModelFile(const fs::path& p) {
  const std::string ext = toLower(p.extension().string());
  return ext == ".glb" || ext == ".gltf";
}

// The file of folder `dir` that says what the theater is: tileset.json, else the first GLB / glTF.
fs::path theaterFile(const fs::path& dir) {
  std::error_code ec;
  if (fs::is_regular_file(dir / "tileset.json", ec)) return dir / "tileset.json";
  std::vector<fs::path> models;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file(ec) && isModelFile(e.path())) models.push_back(e.path());
  if (models.empty())
    throw Error("'" + dir.string() + "' holds no tileset.json and no .glb / .gltf file: it is not a built theater",
                "give the output folder of `theatergen build` (GLTF or 3DTILES output), or the description: theatergen query THEATER.json KIND -o DIR");
  std::sort(models.begin(), models.end());
  return models.front();
}

Json readJsonFile(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw Error("cannot read '" + file.string() + "'");
  try {
    return Json::parse(in);
  } catch (const Json::exception& e) {
    throw Error("'" + file.string() + "' is not valid JSON: " + e.what());
  }
}

}  // namespace

Json gltfJson(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error("cannot read '" + file.string() + "'");
  if (toLower(file.extension().string()) == ".gltf") return Json::parse(in);
  char header[20];
  in.read(header, 20);
  std::uint32_t magic = 0, length = 0, type = 0;
  std::memcpy(&magic, header, 4);
  std::memcpy(&length, header + 12, 4);
  std::memcpy(&type, header + 16, 4);
  if (!in || magic != 0x46546C67u || type != 0x4E4F534Au)
    throw Error("'" + file.string() + "' is not a GLB file (no glTF header and JSON chunk)", "give a .glb written by theatergen build");
  std::string json(length, '\0');
  in.read(json.data(), length);
  if (!in) throw Error("'" + file.string() + "' is truncated (its JSON chunk is incomplete)");
  return Json::parse(json);
}

bool isBuiltTheater(const std::string& arg) {
  std::error_code ec;
  const fs::path p(arg);
  return fs::is_directory(p, ec) || isModelFile(p) || p.filename() == "tileset.json";
}

BuiltTheater readBuiltTheater(const fs::path& arg) {
  std::error_code ec;
  if (!fs::exists(arg, ec)) throw Error("'" + arg.string() + "' does not exist", "give a built output folder, a .glb or a tileset.json, or a description");
  BuiltTheater b;
  b.file = fs::is_directory(arg, ec) ? theaterFile(arg) : arg;
  b.folder = b.file.parent_path().empty() ? fs::path(".") : b.file.parent_path();
  b.cacheDir = b.folder / ".theatergen-cache";
  fs::path up = fs::absolute(b.folder, ec).lexically_normal();
  for (int level = 0; level < 2 && !up.empty(); ++level, up = up.parent_path())  // tiles/tileset.json: the build's folder above
    if (fs::is_directory(up / ".theatergen-cache", ec)) {
      b.cacheDir = up / ".theatergen-cache";
      break;
    }
  Json extras;
  try {
    extras = b.file.filename() == "tileset.json" ? readJsonFile(b.file).value("extras", Json::object())
                                                 : gltfJson(b.file).value("asset", Json::object()).value("extras", Json::object());
  } catch (const Json::exception& e) {
    throw Error("'" + b.file.string() + "' has invalid JSON: " + e.what());
  }
  const Json tg = extras.is_object() ? extras.value("theatergen", Json::object()) : Json::object();
  if (!tg.is_object() || !tg.contains("data") || !tg["data"].is_object())
    throw Error("'" + b.file.string() + "' does not say what it was made of (no theatergen extras with its data)",
                "give a file written by theatergen build, or the description: theatergen query THEATER.json KIND -o DIR");
  for (const auto& [id, v] : tg["data"].items()) b.data.push_back(id);
  for (const auto& [id, v] : tg["data"].items())
    if (v.is_object() && v.contains("lineage") && v["lineage"].is_array())
      for (const auto& a : v["lineage"])
        if (a.is_string() && std::find(b.data.begin(), b.data.end(), a.get<std::string>()) == b.data.end()) b.data.push_back(a.get<std::string>());
  if (tg.contains("description") && tg["description"].is_string()) {
    const fs::path d = tg["description"].get<std::string>();
    b.description = d.is_absolute() ? d : b.folder / d;
  }
  for (const auto& id : b.data) {  // the first of the file's data that the cache holds as a model
    if (!fs::is_directory(b.cacheDir, ec)) break;
    const auto v = NodeCache::loadNamed(b.cacheDir, id);
    if (const auto* m = v ? std::get_if<std::shared_ptr<const Model>>(&*v) : nullptr; m && *m) {
      b.model = *m;
      b.modelId = id;
      break;
    }
  }
  return b;
}

}  // namespace tg
