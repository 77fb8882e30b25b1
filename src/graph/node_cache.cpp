#include "graph/node_cache.hpp"

#include <fnmatch.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/atomic_file.hpp"
#include "core/diagnostics.hpp"
#include "core/hash.hpp"
#include "data/codec.hpp"
#include "graph/graph.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

constexpr char kMagic[8] = {'T', 'G', 'N', 'O', 'D', 'E', '0', '1'};
constexpr std::uint32_t kByteOrder = 0x01020304u;
constexpr std::size_t kHeader = 8 + 4 + 4 + 8;  // magic, byte order, reserved, payload size
constexpr std::size_t kTrailer = 32;            // hex XXH3-128 of the payload

long long mtimeNs(const fs::path& p, std::error_code& ec) {
  const auto t = fs::last_write_time(p, ec);
  return static_cast<long long>(std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count());
}

long long nowNs() {
  const auto t = fs::file_time_type::clock::now();
  return static_cast<long long>(std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count());
}

bool readWhole(const fs::path& p, std::string& out) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return false;
  std::ostringstream s;
  s << in.rdbuf();
  out = std::move(s).str();
  return !in.bad();
}

void writeAtomically(const fs::path& target, const std::string& bytes) {
  AtomicFile f(target);
  f.stream().write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  f.commit();
}

std::optional<DataValue> loadEntry(const fs::path& p, std::string* problem) {
  std::error_code ec;
  if (!fs::exists(p, ec)) return std::nullopt;
  std::string bytes;
  std::string why;
  if (!readWhole(p, bytes)) why = "unreadable";
  else if (bytes.size() < kHeader + kTrailer) why = "truncated (" + std::to_string(bytes.size()) + " bytes)";
  else if (std::memcmp(bytes.data(), kMagic, 8) != 0) why = "not a theatergen cache entry";
  else {
    std::uint32_t order = 0;
    std::uint64_t size = 0;
    std::memcpy(&order, bytes.data() + 8, 4);
    std::memcpy(&size, bytes.data() + 16, 8);
    if (order != kByteOrder) why = "written on a machine of another byte order";
    else if (size != bytes.size() - kHeader - kTrailer) why = "size mismatch (truncated or padded)";
    else if (hashBytes(std::string_view(bytes.data() + kHeader, size)) != std::string_view(bytes.data() + kHeader + size, kTrailer))
      why = "checksum mismatch (damaged)";
    else {
      try {
        return decodeValue(bytes.data() + kHeader, size);
      } catch (const std::exception& e) {
        why = e.what();
      }
    }
  }
  fs::remove(p, ec);
  if (problem) *problem = "cache entry " + p.string() + " is " + why;
  return std::nullopt;
}

}  // namespace

std::string codeIdentity(const std::vector<fs::path>& extraFiles) {
  Hasher h;
  auto stamp = [&](const fs::path& p) {
    std::error_code ec;
    h.add(p.string());
    h.addU64(fs::file_size(p, ec));
    h.addU64(static_cast<std::uint64_t>(mtimeNs(p, ec)));
  };
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  stamp(ec ? fs::path("unknown-executable") : self);
  for (const auto& f : extraFiles) stamp(f);
  return h.hex();
}

NodeCache::NodeCache(fs::path dir, const DataGraph& graph, std::string codeIdentity)
    : dir_(std::move(dir)), graph_(graph), code_(std::move(codeIdentity)) {
  std::string text;
  if (!readWhole(dir_ / "files.json", text)) return;
  try {
    const Json j = Json::parse(text);
    for (const auto& [path, v] : j.items())
      index_[path] = FileStamp{v.at("size").get<std::uintmax_t>(), v.at("mtime_ns").get<long long>(), v.at("hash").get<std::string>()};
  } catch (const std::exception&) {
    index_.clear();  // a damaged index only costs re-hashing
  }
}

NodeCache::~NodeCache() {
  try {
    saveIndex();
  } catch (...) {  // NOLINT: a destructor must not throw; the index is only a speed-up
  }
}

void NodeCache::saveIndex() {
  std::error_code ec;
  if (fs::is_directory(dir_ / "nodes", ec)) saveIds();
  if (!indexDirty_) return;
  Json j = Json::object();
  for (const auto& [path, s] : index_) j[path] = {{"size", s.size}, {"mtime_ns", s.mtimeNs}, {"hash", s.hash}};
  writeAtomically(dir_ / "files.json", j.dump() + "\n");
  indexDirty_ = false;
}

std::string NodeCache::fileHash(const fs::path& file) {
  std::error_code ec;
  const fs::path abs = fs::absolute(file, ec);
  const std::string name = (ec ? file : abs).lexically_normal().string();
  const std::uintmax_t size = fs::file_size(file, ec);
  if (ec) throw Error("cannot read '" + file.string() + "': " + ec.message(), "check the source path");
  const long long mtime = mtimeNs(file, ec);
  if (auto it = index_.find(name); it != index_.end() && it->second.size == size && it->second.mtimeNs == mtime) return it->second.hash;
  std::string h = hashFile(file);
  // Remember only files that have been still for 2 s: one written within the same mtime tick
  // after we hashed it would otherwise look unchanged.
  if (nowNs() - mtime > 2'000'000'000LL) {
    index_[name] = FileStamp{size, mtime, h};
    indexDirty_ = true;
  }
  return h;
}

std::string NodeCache::sourceHash(const fs::path& path) {
  Hasher h;
  std::error_code ec;
  std::vector<fs::path> files;
  if (fs::is_directory(path, ec)) {
    for (auto it = fs::recursive_directory_iterator(path, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
      if (it->is_regular_file(ec)) files.push_back(it->path());
  } else if (const std::string pattern = path.filename().string(); pattern.find_first_of("*?[") != std::string::npos) {
    // A pattern naming several files (LAS tiles of one survey, io/sources.cpp): every match.
    const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
    for (auto it = fs::directory_iterator(parent, ec); !ec && it != fs::directory_iterator(); it.increment(ec))
      if (::fnmatch(pattern.c_str(), it->path().filename().c_str(), 0) == 0 && it->is_regular_file(ec)) files.push_back(it->path());
  } else {
    // The file and its sidecars: <stem>.* in the same folder (.shp/.shx/.dbf/.prj/.cpg,
    // .tfw/.aux.xml, .pgw...). Extra matches only make invalidation more eager.
    const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
    const std::string stem = path.stem().string() + ".";
    for (auto it = fs::directory_iterator(parent, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
      const std::string name = it->path().filename().string();
      if (name.rfind(stem, 0) == 0 && it->is_regular_file(ec) && name.find(".partial-") == std::string::npos) files.push_back(it->path());
    }
    if (std::find(files.begin(), files.end(), path) == files.end()) files.push_back(path);  // reports it missing
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    h.add(f.lexically_relative(path.has_parent_path() ? path.parent_path() : fs::path(".")).string());
    h.add(fileHash(f));
  }
  return h.hex();
}

std::string NodeCache::key(const std::string& id) {
  if (auto it = keys_.find(id); it != keys_.end()) return it->second;
  const DataNode* node = graph_.find(id);
  if (!node) throw Error("data '" + id + "' is not declared", "declare it in Populate or Build before using it");
  if (std::find(computing_.begin(), computing_.end(), id) != computing_.end())
    throw Error(Diagnostic{Severity::Error, {}, node->pointer, id, "data '" + id + "' depends on itself", {}});
  computing_.push_back(id);
  struct Pop {
    std::vector<std::string>& v;
    ~Pop() { v.pop_back(); }
  } pop{computing_};

  if (decider_)
    if (const std::string chosen = decider_(id); !chosen.empty()) {
      const std::string k = key(chosen);
      return keys_[id] = Hasher().add("theatergen-decision-v1").add(code_).add(id).add(chosen).add(k).hex();
    }
  Hasher h;
  h.add("theatergen-node-v1").add(code_).add(node->id).addU64(static_cast<std::uint64_t>(node->origin)).add(node->operation);
  h.add(node->args.dump()).addU64(static_cast<std::uint64_t>(node->kind));
  h.addU64(node->inputs.size());
  for (const auto& in : node->inputs) h.add(in).add(key(in));
  h.addU64(node->parents.size());
  for (const auto& p : node->parents) h.add(p).add(key(p));
  if (node->origin == DataNode::Origin::Acquisition && node->acquisition) {
    const AcquisitionDecl& a = *node->acquisition;
    h.add(a.source).add(a.crs).add(a.args.dump()).addU64(a.bbox.has_value());
    if (a.bbox)
      for (double v : *a.bbox) h.addDouble(v);
    for (const auto& s : graph_.scene().sources) {
      if (s.id != a.source) continue;
      h.addU64(static_cast<std::uint64_t>(s.type)).add(s.path.string()).add(s.format).add(s.crs).add(s.url).add(s.protocol).add(s.args.dump());
      if (s.type == SourceDecl::Type::Local) {
        try {
          h.add(sourceHash(s.path));
        } catch (const Error& e) {
          Diagnostics d;
          for (Diagnostic x : e.diagnostics().items()) {
            x.pointer = s.pointer;
            x.id = s.id;
            d.add(x);
          }
          throw Error(d);
        }
      }
    }
  }
  if (node->origin == DataNode::Origin::Process && node->declaration)
    h.add(node->declaration->process).add(node->declaration->result).add(node->declaration->format);
  return keys_[id] = h.hex();
}

std::optional<Json> NodeCache::loadQuality(const std::string& key) const {
  std::string text;
  if (!readWhole(dir_ / "nodes" / (key + ".quality.json"), text)) return std::nullopt;
  try {
    Json j = Json::parse(text);
    if (j.is_object() && j.value("format", std::string()) == "theatergen-quality-v1" && j.contains("measures")) return j["measures"];
  } catch (const std::exception&) {
  }
  return std::nullopt;
}

void NodeCache::storeQuality(const std::string& key, const Json& measures) {
  std::error_code ec;
  fs::create_directories(dir_ / "nodes", ec);
  writeAtomically(dir_ / "nodes" / (key + ".quality.json"), Json{{"format", "theatergen-quality-v1"}, {"measures", measures}}.dump() + "\n");
}

fs::path NodeCache::entryPath(const std::string& key) const { return dir_ / "nodes" / (key + ".tgc"); }

bool NodeCache::has(const std::string& key) const {
  std::error_code ec;
  return fs::is_regular_file(entryPath(key), ec);
}

std::optional<DataValue> NodeCache::load(const std::string& key, std::string* problem) { return loadEntry(entryPath(key), problem); }

std::optional<DataValue> NodeCache::loadNamed(const fs::path& dir, const std::string& id, std::string* problem) {
  std::string text;
  if (!readWhole(dir / "ids.json", text)) return std::nullopt;
  std::string key;
  try {
    const Json j = Json::parse(text);
    if (!j.contains(id) || !j[id].is_string()) return std::nullopt;
    key = j[id].get<std::string>();
  } catch (const std::exception&) {
    if (problem) *problem = (dir / "ids.json").string() + " is not valid JSON";
    return std::nullopt;
  }
  if (key.find_first_not_of("0123456789abcdef") != std::string::npos) return std::nullopt;  // not a key: no path outside nodes/
  return loadEntry(dir / "nodes" / (key + ".tgc"), problem);
}

void NodeCache::saveIds() {
  std::string text;
  Json j = Json::object();
  if (readWhole(dir_ / "ids.json", text)) try {
      j = Json::parse(text);
      if (!j.is_object()) j = Json::object();
    } catch (const std::exception&) {
      j = Json::object();
    }
  const Json before = j;
  for (const auto& [id, key] : keys_)
    if (has(key)) j[id] = key;  // only stored entries: a decision's own key, or a key of other code, names none
  if (j != before) writeAtomically(dir_ / "ids.json", j.dump(1) + "\n");
}

void NodeCache::store(const std::string& key, const DataValue& value) {
  std::string bytes(kHeader, '\0');
  encodeValue(value, bytes);
  const std::uint64_t size = bytes.size() - kHeader;
  std::memcpy(bytes.data(), kMagic, 8);
  std::memcpy(bytes.data() + 8, &kByteOrder, 4);
  std::memcpy(bytes.data() + 16, &size, 8);
  bytes += hashBytes(std::string_view(bytes.data() + kHeader, size));
  writeAtomically(entryPath(key), bytes);
}

fs::path NodeCache::outputRecordPath(const fs::path& file) const {
  std::error_code ec;
  return dir_ / "outputs" / (hashBytes(fs::absolute(file, ec).lexically_normal().string()) + ".json");
}

std::optional<Json> NodeCache::upToDateOutput(const fs::path& file, const std::string& key) {
  std::string text;
  if (!readWhole(outputRecordPath(file), text)) return std::nullopt;
  try {
    const Json r = Json::parse(text);
    if (r.at("key").get<std::string>() != key) return std::nullopt;
    std::error_code ec;
    if (fs::file_size(file, ec) != r.at("size").get<std::uintmax_t>() || ec) return std::nullopt;
    for (const auto& x : r.value("extra_files", Json::array())) {
      const fs::path p = x.at("file").get<std::string>();
      if (fs::file_size(p, ec) != x.at("size").get<std::uintmax_t>() || ec) return std::nullopt;
      if (mtimeNs(p, ec) != x.at("mtime_ns").get<long long>() || ec) return std::nullopt;
    }
    if (hashFile(file) != r.at("hash").get<std::string>()) return std::nullopt;
    return r.at("report");
  } catch (const std::exception&) {
    return std::nullopt;  // damaged record or unreadable file: rebuild
  }
}

void NodeCache::recordOutput(const fs::path& file, const std::string& key, const Json& report, const std::vector<fs::path>& extraFiles) {
  std::error_code ec;
  Json extras = Json::array();
  for (const auto& x : extraFiles) {
    const long long mtime = mtimeNs(x, ec);
    if (ec) throw Error("cannot stat '" + x.string() + "' to record it in the build cache: " + ec.message());
    extras.push_back({{"file", fs::absolute(x).string()}, {"size", fs::file_size(x)}, {"mtime_ns", mtime}});
  }
  const Json r = {{"file", fs::absolute(file, ec).string()}, {"key", key}, {"size", fs::file_size(file)}, {"hash", hashFile(file)},
                  {"extra_files", extras}, {"report", report}};
  writeAtomically(outputRecordPath(file), r.dump(1) + "\n");
}

}  // namespace tg
