#pragma once
// The incremental-build cache (docs/incremental.md): every data node, and every output file, is
// keyed by a content hash of how it is made, so an unchanged description rebuilds nothing and a
// changed argument recomputes only the nodes that depend on it.
//
// Node key = XXH3-128 of: the cache format version, the code identity (size + mtime of the
// running executable and of loaded plugins: new code invalidates everything), the node's id,
// origin, operation, its validated arguments (defaults filled, keys sorted), the keys of its
// inputs and of the data named in its arguments (in order), and
//   - acquisitions: the Populate block (bbox, crs, args) and the source block (type, path,
//     format, crs, url, protocol, args), and for local sources the contents of the source file
//     and its sidecars (files in its folder named `<stem>.*`, e.g. .shp/.dbf/.prj, .tif.aux.xml,
//     or every file below it for a folder). Geoserver sources hash what makes their request
//     (url, protocol, args, bbox, crs), as the download cache does.
//   - external processes: the command line, result file name and format.
// File contents are hashed once per (path, size, mtime in ns) and remembered in files.json, so a
// rebuild stats the sources instead of reading them; a file modified less than 2 s before it was
// hashed is not remembered (it could change again within the same mtime tick).
//
// Entries: <dir>/nodes/<key>.tgc = "TGNODE01" + byte-order mark + payload size + payload
// (data/codec.hpp) + XXH3-128 of the payload; written atomically (core/atomic_file), verified
// on every read (size, magic, byte order, hash, full decode); a bad entry is removed and
// reported, never used. Outputs: <dir>/outputs/<hash of the absolute file path>.json with the
// output key, the written file's size and XXH3-128, and its report; an output is up to date when
// the key matches and the file on disk has that size and hash.
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>

#include "core/options.hpp"
#include "data/value.hpp"

namespace tg {

class DataGraph;

class NodeCache {
 public:
  // `dir` is created when something is first stored. `codeIdentity` is folded into every key
  // (see codeIdentity()). Reads <dir>/files.json (ignored when unreadable).
  NodeCache(std::filesystem::path dir, const DataGraph& graph, std::string codeIdentity);
  ~NodeCache();  // saves the file-hash index (errors ignored; call saveIndex() to see them)
  NodeCache(const NodeCache&) = delete;
  NodeCache& operator=(const NodeCache&) = delete;

  [[nodiscard]] const std::filesystem::path& dir() const { return dir_; }

  // The key of data `id` (memoised). Throws tg::Error (naming the node and file) when a source
  // file cannot be read.
  std::string key(const std::string& id);
  // XXH3-128 of a file's contents, through the (path, size, mtime) index.
  std::string fileHash(const std::filesystem::path& file);

  // The value stored under `key`: nullopt when absent, or when the entry is damaged, in which
  // case it is deleted and `problem` says what was wrong.
  std::optional<DataValue> load(const std::string& key, std::string* problem = nullptr);
  [[nodiscard]] bool has(const std::string& key) const;
  // Stores atomically. Throws tg::Error when the cache folder cannot be written.
  void store(const std::string& key, const DataValue& value);

  // The report recorded for output `file` when its key is `key`, the file on disk still has the
  // recorded size and hash, and every extra file recorded with it (e.g. the tiles of a tileset)
  // still has its recorded size and mtime (not re-hashed: thousands of tiles would cost more than
  // the 5 % an unchanged rebuild may take); nullopt otherwise (then it must be rebuilt).
  std::optional<Json> upToDateOutput(const std::filesystem::path& file, const std::string& key);
  // Records a freshly written output (hashes `file`; stats `extraFiles`, the other files the
  // same output wrote). Throws tg::Error on write failure.
  void recordOutput(const std::filesystem::path& file, const std::string& key, const Json& report,
                    const std::vector<std::filesystem::path>& extraFiles = {});

  // Saves files.json and ids.json: {data id: key} of every node whose key this cache computed and
  // whose entry is stored (merged into the file's earlier ids: the latest build's win), so that
  // a built theater's data can be found by id without its description (loadNamed).
  void saveIndex();

  // The value the cache folder `dir` holds for data `id` (by its ids.json, as the last build that
  // stored it keyed it): nullopt when ids.json names no such id or the entry is gone; a damaged
  // entry is deleted and `problem` says what was wrong. (`theatergen query DIR`.)
  static std::optional<DataValue> loadNamed(const std::filesystem::path& dir, const std::string& id, std::string* problem = nullptr);

  // The quality measures of a node (graph/quality.hpp) under `key` (the node's key with what
  // else they depend on: graph/decisions.cpp), <dir>/nodes/<key>.quality.json, so that a
  // rebuild reports them, and decides, without reading the node. nullopt when absent or bad.
  std::optional<Json> loadQuality(const std::string& key) const;
  void storeQuality(const std::string& key, const Json& measures);  // throws tg::Error

  // Decisions (`choose`, graph/decisions.cpp): `decider(id)` gives the candidate a decision node
  // chose ("" for every other node). A decision's key is then that of its chosen candidate (with
  // its own id), not of its criterion: changing a criterion or a condition rebuilds only what
  // the changed outcome reaches.
  void setDecider(std::function<std::string(const std::string& id)> decider) { decider_ = std::move(decider); }

  [[nodiscard]] std::filesystem::path entryPath(const std::string& key) const;

 private:
  std::string sourceHash(const std::filesystem::path& path);
  void saveIds();
  [[nodiscard]] std::filesystem::path outputRecordPath(const std::filesystem::path& file) const;

  std::filesystem::path dir_;
  const DataGraph& graph_;
  std::string code_;
  std::map<std::string, std::string> keys_;
  std::vector<std::string> computing_;
  struct FileStamp {
    std::uintmax_t size = 0;
    long long mtimeNs = 0;
    std::string hash;
  };
  std::map<std::string, FileStamp> index_;
  bool indexDirty_ = false;
  std::function<std::string(const std::string&)> decider_;
};

// Identity of the running code for cache keys: path, size and mtime of /proc/self/exe plus
// those of `extraFiles` (e.g. loaded plugins). Rebuilding theatergen invalidates the cache.
std::string codeIdentity(const std::vector<std::filesystem::path>& extraFiles = {});

}  // namespace tg
