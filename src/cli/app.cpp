#include "cli/app.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>

#include "cli/process.hpp"
#include "core/hash.hpp"
#include "core/parallel.hpp"
#include "core/strings.hpp"
#include "graph/node_cache.hpp"
#include "io/sources.hpp"
#include "ops/registry.hpp"
#include "scene/parse.hpp"

namespace tg {
namespace fs = std::filesystem;

App::App() {
  registerAllOperations(ops_);
  registerAllOutputs(outputs_);
  catalog_.operations = ops_.signatures();
  catalog_.outputs = outputs_.signatures();
  catalog_.acquisitionArgs = acquisitionOptions();
  catalog_.probe = [](const SourceDecl& s) { return probeSource(s); };
}

void App::addOutputFormat(OutputFormatDef def) {
  outputs_.add(std::move(def));
  catalog_.outputs = outputs_.signatures();
}

void App::loadPlugins(const std::vector<fs::path>& dirs, const std::vector<fs::path>& explicitDirs, Diagnostics& diags) {
  for (auto& p : tg::loadPlugins(dirs, explicitDirs, ops_, diags)) plugins_.push_back(std::move(p));
  catalog_.operations = ops_.signatures();
}

fs::path App::pluginOf(const std::string& operation) const {
  for (const auto& p : plugins_)
    if (std::find(p.operations.begin(), p.operations.end(), operation) != p.operations.end()) return p.file;
  return {};
}

Scene App::check(const fs::path& file, const Variables& vars, Diagnostics& diags, bool probe) const {
  return checkScene(file, vars, diags, probe, false);
}

Scene App::checkScene(const fs::path& file, const Variables& vars, Diagnostics& diags, bool probe, bool strictProcesses) const {
  Scene scene = loadScene(file, diags, vars);
  if (!scene.json.is_null()) {
    Catalog c = catalog_;
    if (!probe) c.probe = nullptr;
    validateScene(scene, c, diags);
    if (std::any_of(scene.operations.begin(), scene.operations.end(), [](const OperationDecl& o) { return o.external(); })) {
      try {
        checkProcesses(scene, loadExecPolicy(allowExec_), strictProcesses, diags);
      } catch (const Error& e) {
        diags.append(e.diagnostics());
      }
    }
  }
  diags.setFile(file.string());
  return scene;
}

namespace {

// The cgroup v2 memory limit of this process, 0 when there is none ("max") or it cannot be read.
std::uint64_t cgroupMemoryLimit() {
  std::ifstream self("/proc/self/cgroup");
  std::string line, group;
  while (std::getline(self, line))
    if (line.rfind("0::", 0) == 0) group = line.substr(3);
  std::ifstream max("/sys/fs/cgroup" + group + "/memory.max");
  std::string v;
  if (!(max >> v) || v == "max") return 0;
  try {
    return std::stoull(v);
  } catch (const std::exception&) {
    return 0;
  }
}

long peakRss() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss;
}

}  // namespace

std::uint64_t App::defaultMaxMemory() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  std::uint64_t ram = pages > 0 && page > 0 ? static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page) : 0;
  if (const std::uint64_t cg = cgroupMemoryLimit(); cg > 0 && (ram == 0 || cg < ram)) ram = cg;
  return ram / 4 * 3;
}

App::BuildReport App::build(const fs::path& file, const fs::path& outDir, const Variables& vars, Diagnostics& diags) const {
  return build(file, outDir, vars, diags, BuildOptions{});
}

namespace {

// The output's cache key: what it is made of (data keys) and everything written into it.
std::string outputKey(NodeCache& cache, const std::string& code, const fs::path& description, const fs::path& file,
                      const OutputSignature& sig, const Args& constraints, const OutputDecl& out) {
  Hasher h;
  h.add("theatergen-output-v1").add(code).add(fs::absolute(description).lexically_normal().string());
  h.add(fs::absolute(file).lexically_normal().string()).add(sig.format).add(constraints.json().dump()).add(out.constraints.dump());
  for (const auto& id : out.data) h.add(id).add(cache.key(id));
  return h.hex();
}

// An up-to-date output's report, from its cache record.
App::OutputReport keptOutput(App::OutputReport rep, const Json& kept) {
  rep.triangles = kept.value("triangles", std::size_t{0});
  rep.vertices = kept.value("vertices", std::size_t{0});
  rep.bytes = kept.value("bytes", std::uintmax_t{0});
  rep.maxError = kept.value("max_error_m", 0.0);
  rep.note = kept.value("note", std::string());
  rep.reused = true;
  return rep;
}

// The diagnostics of `from` that `to` does not hold yet (the same pointer and message), added to it.
void addNew(const Diagnostics& from, Diagnostics& to) {
  for (const Diagnostic& d : from.items())
    if (std::none_of(to.items().begin(), to.items().end(), [&d](const Diagnostic& e) { return e.pointer == d.pointer && e.message == d.message; }))
      to.add(d);
}

// Elevation data `id` window by window, when it is an acquisition whose source can be read so.
// Its warnings go to `diags` unless the same one is there already (the acquisition was also
// read whole, or another tiled output opened it).
ElevationWindows openWindows(const Scene& scene, const DataGraph& graph, const std::string& id, Diagnostics& diags) {
  ElevationWindows w;
  w.whyNot = "it is computed, not acquired";
  const DataNode* n = graph.find(id);
  if (!n || n->origin != DataNode::Origin::Acquisition || !n->acquisition) return w;
  auto src = std::find_if(scene.sources.begin(), scene.sources.end(), [&](const SourceDecl& s) { return s.id == n->acquisition->source; });
  if (src == scene.sources.end()) return w;
  Diagnostics opened;
  w.sampler = openElevationSampler(*n->acquisition, *src, &w.whyNot, &opened);
  addNew(opened, diags);
  return w;
}

// The CRS a local source's data are in (the file's own, or the block's), for crs_accuracy.
std::string effectiveSourceCrs(const SourceDecl& s) {
  if (s.type != SourceDecl::Type::Local) return s.crs;
  try {
    return probeSource(s).crs;
  } catch (const std::exception&) {
    return s.crs;
  }
}

// Which nodes were rebuilt or reused: every node the outputs depend on, in declaration order.
// A decision's report: the chosen candidate and every candidate's value and measures; null for other nodes.
Json decisionJson(Evaluator& eval, const std::string& id) {
  const Evaluator::Decision* d = eval.decision(id);
  if (!d) return nullptr;
  Json j{{"chosen", d->chosen}, {"criterion", d->criterion}, {"goal", d->goal}, {"candidates", Json::array()}};
  for (const auto& [c, v] : d->values)
    j["candidates"].push_back({{"id", c}, {"value", std::isnan(v) ? Json("unknown") : Json(v)}, {"measures", eval.quality(c)}});
  return j;
}

std::vector<App::NodeReport> nodeReports(const Scene& scene, const DataGraph& graph, Evaluator& eval, NodeCache* cache,
                                         const std::vector<Evaluator::Timing>& timings) {
  std::set<std::string> needed;
  for (const auto& out : scene.outputs)
    for (const auto& id : out.data) {
      needed.insert(id);
      for (const auto& a : graph.ancestors(id)) needed.insert(a);
    }
  std::vector<App::NodeReport> nodes;
  for (const auto& n : graph.nodes()) {
    if (!needed.count(n.id) && !eval.evaluated(n.id)) continue;  // evaluated: e.g. trusted data compared with
    App::NodeReport nr;
    nr.id = n.id;
    if (cache) nr.key = cache->key(n.id);
    if (auto why = eval.skipped(n.id)) {
      nr.status = "skipped";
      nr.reason = *why;
      nodes.push_back(nr);
      continue;
    }
    nr.decision = decisionJson(eval, n.id);
    const auto t = std::find_if(timings.begin(), timings.end(), [&](const auto& x) { return x.id == n.id; });
    const auto& reused = eval.reused();
    if (t != timings.end()) {
      nr.status = "rebuilt";
      nr.seconds = t->seconds;
    } else if (std::find(reused.begin(), reused.end(), n.id) != reused.end()) {
      nr.status = "reused";
      nr.read = true;
    } else if (cache && cache->has(nr.key)) {
      nr.status = "reused";
    } else {
      nr.status = "not needed";
    }
    if (!nr.decision.is_null()) nr.status = "decided";
    if (nr.status != "not needed") nr.quality = eval.quality(n.id);
    nodes.push_back(nr);
  }
  return nodes;
}

// Refuses an output whose folder, through a symbolic link, lies outside the output folder.
void requireInside(const fs::path& base, const fs::path& file, const std::string& pointer) {
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(fs::absolute(base), ec);
  const fs::path where = fs::weakly_canonical(fs::absolute(file).parent_path(), ec);
  const auto [r, w] = std::mismatch(root.begin(), root.end(), where.begin(), where.end());
  if (ec || r != root.end())
    throw Error(Diagnostic{Severity::Error, {}, pointer + "/file", {},
                           "output file '" + file.string() + "' lies outside the output folder '" + base.string() +
                               "' through a symbolic link (to '" + where.string() + "')",
                           "remove the link, or choose another output folder"});
}

// parallelFor's warnings (threads that could not be started) collected as build warnings while
// this object lives.
class ParallelWarnings {
 public:
  ParallelWarnings() {
    parallelWarningSink() = [this](const std::string& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (std::find(messages_.begin(), messages_.end(), m) == messages_.end()) messages_.push_back(m);
    };
  }
  ~ParallelWarnings() { parallelWarningSink() = nullptr; }
  ParallelWarnings(const ParallelWarnings&) = delete;
  ParallelWarnings& operator=(const ParallelWarnings&) = delete;
  void moveTo(Diagnostics& diags) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& m : messages_) diags.warning({}, {}, m, "lower --threads, or raise the address-space or thread limit (ulimit -v, -u)");
    messages_.clear();
  }

 private:
  std::mutex mutex_;
  std::vector<std::string> messages_;
};

}  // namespace

// One E block: its constraints validated, its file resolved, kept when the cache says it is up
// to date, else written by its format's entry point (outputs/output.hpp) and recorded.
App::OutputReport App::writeOutput(const OutputJob& job, const OutputDecl& out) const {
  const OutputSignature* sig = catalog_.findOutput(out.format);
  const OutputFormatDef* format = sig ? outputs_.find(sig->format) : nullptr;
  if (!format) throw Error(Diagnostic{Severity::Error, {}, out.pointer + "/format", {}, "no output format '" + out.format + "'", {}});
  Diagnostics ignored;  // validated by check
  const Args constraints(validateOptions(out.constraints, sig->constraints, out.pointer + "/constraints", "output " + sig->format, {}, ignored));
  OutputReport rep;
  rep.file = job.base / out.file;  // relative, without '..' (checked by validateScene)
  requireInside(job.base, rep.file, out.pointer);
  rep.format = sig->format;
  std::string key;
  if (job.cache) {
    key = outputKey(*job.cache, job.code, job.description, rep.file, *sig, constraints, out);
    if (auto kept = job.cache->upToDateOutput(rep.file, key)) return keptOutput(rep, *kept);
  }
  OutputContext ctx{*sig, out, constraints, rep.file, fs::absolute(job.description), job.graph, job.eval, job.diags,
                    job.options.threads, nullptr, key, nullptr};
  ctx.shard = job.options.shard;
  ctx.shards = job.options.shards;
  if (job.options.progress)
    ctx.progress = [&progress = job.options.progress, label = out.file.string()](const TileProgress& p) { progress(label, p); };
  std::vector<std::shared_ptr<HeightSampler>> opened;  // their warnings name the cells the output read
  ctx.openElevation = [&scene = job.scene, &graph = job.graph, &diags = job.diags, &opened](const std::string& id) {
    ElevationWindows w = openWindows(scene, graph, id, diags);
    if (w.sampler) opened.push_back(w.sampler);
    return w;
  };
  rep = format->write(ctx);
  for (const auto& sampler : opened) {
    Diagnostics read;
    sampler->warnAboutReads(read);
    addNew(read, job.diags);
  }
  rep.cacheKey = key;
  return rep;
}

namespace {

// Records the published outputs in the build cache (after publish: the records hash the files).
void recordOutputs(NodeCache& cache, const Scene& scene, const std::vector<App::OutputReport>& reps, Diagnostics& diags) {
  for (std::size_t i = 0; i < reps.size(); ++i) {
    const auto& rep = reps[i];
    if (rep.reused || !rep.recordable || rep.cacheKey.empty()) continue;
    try {
      cache.recordOutput(rep.file, rep.cacheKey, {{"triangles", rep.triangles}, {"vertices", rep.vertices}, {"bytes", rep.bytes},
                                                  {"max_error_m", rep.maxError}, {"note", rep.note}},
                         rep.otherFiles);
    } catch (const std::exception& e) {
      diags.warning(scene.outputs[i].pointer, {}, std::string("could not record ") + rep.file.string() + " in the build cache: " + e.what());
    }
  }
}

// What a failed build left, said truthfully (docs/safety.md "all or nothing"): the tiles a
// tiled output wrote in place are counted under the output that wrote them (its folder).
Diagnostic whatWasKept(const PublishBatch& batch, const Scene& scene, const Catalog& catalog, const fs::path& base) {
  std::string m = "no output was replaced: every output file that existed before this build is as it was";
  std::vector<std::string> tiled;
  auto placed = batch.placed();
  for (const auto& out : scene.outputs) {
    const OutputSignature* sig = catalog.findOutput(out.format);
    if (!sig || sig->format != "3DTILES") continue;  // the one format whose files resume in place
    const fs::path root = fs::absolute(base / out.file).lexically_normal().parent_path();
    std::size_t n = 0;
    for (auto it = placed.begin(); it != placed.end();) {
      const auto [r, w] = std::mismatch(root.begin(), root.end(), it->first.begin(), it->first.end());
      if (r == root.end()) {
        n += it->second;
        it = placed.erase(it);
      } else {
        ++it;
      }
    }
    if (n > 0) tiled.push_back(std::to_string(n) + " tile file(s) of " + out.file.string());
  }
  if (!tiled.empty())
    m += ", except the tiles written in place (kept to resume the next build; each tileset.json is the old one, still naming the "
         "tiles of its last complete build, some of which may now hold this build's tiles of the same name): " + join(tiled, ", ");
  return Diagnostic{Severity::Note, {}, {}, {}, m, {}};
}

}  // namespace

struct App::Evaluation {
  Evaluation(const App& app, const Scene& scene, const DataGraph& graph, Diagnostics& diags, const BuildOptions& options)
      : eval(
            graph, app.ops_,
            [remote = options.remote, &diags](const AcquisitionDecl& a, const SourceDecl& s) { return acquire(a, s, remote, diags); },
            [&scene, policy = loadExecPolicy(app.allowExec_)](const DataNode& n, const std::vector<DataValue>& in) {
              return runProcess(n, in, scene, policy);
            }),
        budget(graph, app.ops_, estimateAcquisition, options.maxMemory) {}
  Evaluator eval;
  MemoryBudget budget;
  std::optional<NodeCache> cache;
  std::string code;  // the code identity of the cache keys (empty without a cache)
};

std::unique_ptr<App::Evaluation> App::startEvaluation(const Scene& scene, const DataGraph& graph, Diagnostics& diags,
                                                      const BuildOptions& options, const fs::path& cacheDir) const {
  auto e = std::make_unique<Evaluation>(*this, scene, graph, diags, options);
  if (options.maxMemory > 0) e->eval.setMemoryBudget(&e->budget);
  e->eval.setSourceCrs(effectiveSourceCrs);
  if (!cacheDir.empty()) {
    std::vector<fs::path> pluginFiles;
    for (const auto& p : plugins_) pluginFiles.push_back(p.file);
    e->code = codeIdentity(pluginFiles);
    e->cache.emplace(cacheDir, graph, e->code);
    e->eval.setCache(&*e->cache);
  }
  return e;
}

DataValue App::evaluate(const fs::path& file, const std::string& id, const Variables& vars, Diagnostics& diags, const BuildOptions& options,
                        std::string* chosen) const {
  Diagnostics checkDiags;
  const Scene scene = checkScene(file, vars, checkDiags, true, true);
  if (checkDiags.hasErrors()) throw Error(checkDiags);
  diags.append(checkDiags);
  const DataGraph graph = DataGraph::fromScene(scene, catalog_);
  std::string target = id;
  if (target.empty()) {
    // elevation data: declared so, or what a terrain is meshed from
    std::vector<std::string> elevations;
    const auto add = [&](const std::string& e) {
      if (std::find(elevations.begin(), elevations.end(), e) == elevations.end()) elevations.push_back(e);
    };
    for (const auto& n : graph.nodes()) {
      if (n.kind == DataKind::Elevation) add(n.id);
      if (n.origin == DataNode::Origin::Operation && n.operation == "HeightMapToMesh" && !n.inputs.empty()) add(n.inputs.front());
    }
    if (elevations.size() != 1)
      throw Error(elevations.empty() ? "the description has no elevation data to query" : "the description has several elevation data: " + join(elevations, ", "),
                  elevations.empty() ? "query a description with a Populate of a DEM" : "name one with --terrain");
    target = elevations.front();
  }
  if (!graph.find(target)) throw Error("no data '" + target + "' in " + file.string(), "give one of the ids of its Populate or Build blocks");
  const auto session = startEvaluation(scene, graph, diags, options, options.incremental ? options.cacheDir : fs::path());
  Evaluator& eval = session->eval;
  if (chosen) *chosen = target;
  DataValue value = eval.get(target);
  diags.append(eval.diagnostics());  // the operations' warnings and notes (e.g. fuseElevation's filled share)
  return value;
}

std::vector<std::string> App::featureModels(const fs::path& file, const Variables& vars, Diagnostics& diags) const {
  Diagnostics checkDiags;
  const Scene scene = checkScene(file, vars, checkDiags, true, true);
  if (checkDiags.hasErrors()) throw Error(checkDiags);
  diags.append(checkDiags);
  const DataGraph graph = DataGraph::fromScene(scene, catalog_);
  const auto featured = [&](const std::string& id) {
    const DataNode* n = graph.find(id);
    if (!n || (n->kind != DataKind::Model && n->kind != DataKind::Any)) return false;
    std::vector<std::string> lineage = graph.ancestors(id);
    lineage.insert(lineage.begin(), id);
    for (const auto& a : lineage)
      if (const DataNode* m = graph.find(a); m && m->origin == DataNode::Origin::Operation &&
                                              (m->operation == "addBuildingsToMesh" || m->operation == "addRoadsToMesh" ||
                                               m->operation == "addWaterToMesh"))
        return true;
    return false;
  };
  std::vector<std::string> out;
  for (const auto& o : scene.outputs)
    for (const auto& d : o.data)
      if (std::find(out.begin(), out.end(), d) == out.end() && featured(d)) out.push_back(d);
  return out;
}

Json App::measure(const fs::path& file, const Variables& vars, Diagnostics& diags, const BuildOptions& options) const {
  Diagnostics checkDiags;
  const Scene scene = checkScene(file, vars, checkDiags, true, true);
  if (checkDiags.hasErrors()) throw Error(checkDiags);
  diags.append(checkDiags);
  const DataGraph graph = DataGraph::fromScene(scene, catalog_);
  const auto session = startEvaluation(scene, graph, diags, options, options.incremental ? options.cacheDir : fs::path());
  Evaluator& eval = session->eval;
  Json out{{"nodes", Json::array()}};
  for (const auto& n : graph.nodes()) {
    if (n.kind == DataKind::Image || n.kind == DataKind::Model || n.origin == DataNode::Origin::Process) continue;
    Json j{{"id", n.id}};
    if (auto why = eval.skipped(n.id)) {
      j["status"] = "skipped";
      j["reason"] = *why;
    } else {
      const Json& q = eval.quality(n.id);
      if (q.is_null()) continue;  // an image or a model after all
      j["status"] = "measured";
      j["quality"] = q;
      if (Json d = decisionJson(eval, n.id); !d.is_null()) j["decision"] = d;
    }
    out["nodes"].push_back(j);
  }
  diags.append(eval.diagnostics());
  return out;
}

App::BuildReport App::build(const fs::path& file, const fs::path& outDir, const Variables& vars, Diagnostics& diags,
                            const BuildOptions& options) const {
  const auto t0 = std::chrono::steady_clock::now();
  Diagnostics checkDiags;
  const Scene scene = checkScene(file, vars, checkDiags, true, true);
  if (checkDiags.hasErrors()) throw Error(checkDiags);  // carries the warnings too (printed once)
  diags.append(checkDiags);

  const DataGraph graph = DataGraph::fromScene(scene, catalog_);
  const fs::path base = outDir.empty() ? scene.baseDir : outDir;
  BuildReport report;
  if (options.incremental) report.cacheDir = options.cacheDir.empty() ? base / ".theatergen-cache" : options.cacheDir;
  const auto session = startEvaluation(scene, graph, diags, options, report.cacheDir);
  Evaluator& eval = session->eval;
  std::optional<NodeCache>& cache = session->cache;
  const std::string& code = session->code;
  const OutputJob job{scene, graph, eval, diags, options, cache ? &*cache : nullptr, code, file, base};
  ParallelWarnings threadWarnings;
  {
    PublishBatch batch;  // every output is staged, then published together (or none is)
    try {
      for (const auto& out : scene.outputs) {
        const OutputSignature* sig = catalog_.findOutput(out.format);
        if (options.shards > 1 && (!sig || sig->format != "3DTILES")) continue;  // a share: its tiles only
        std::string why;
        if (!eval.condition(out.when, out.pointer + "/when", out.file.string(), &why)) {
          report.skipped.push_back({base / out.file, out.pointer, why});
          continue;
        }
        OutputDecl kept = out;  // the data that are not skipped
        kept.data.clear();
        std::vector<std::string> dropped;
        for (const auto& id : out.data) {
          if (auto w = eval.skipped(id)) dropped.push_back("'" + id + "' is skipped: " + *w);
          else kept.data.push_back(id);
        }
        if (kept.data.empty()) {
          report.skipped.push_back({base / out.file, out.pointer, join(dropped, "; ")});
          continue;
        }
        for (const auto& d : dropped) diags.warning(out.pointer + "/data", out.file.string(), "written without " + d);
        report.outputs.push_back(writeOutput(job, kept));
      }
      batch.publish();
    } catch (Error& e) {
      Diagnostics d = e.diagnostics();
      d.add(whatWasKept(batch, scene, catalog_, base));
      d.setFile(file.string());
      threadWarnings.moveTo(diags);
      diags.append(eval.diagnostics());
      diags.setFile(file.string());
      throw Error(d);
    }
  }
  threadWarnings.moveTo(diags);
  if (cache && options.shards <= 1) recordOutputs(*cache, scene, report.outputs, diags);  // a share records no output
  diags.append(eval.diagnostics());
  report.timings = eval.timings();
  report.nodes = nodeReports(scene, graph, eval, cache ? &*cache : nullptr, report.timings);
  if (cache) {
    try {
      cache->saveIndex();
    } catch (const std::exception& e) {
      diags.warning({}, {}, std::string("could not save the build cache's file index: ") + e.what());
    }
  }
  diags.setFile(file.string());
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  report.peakRssKiB = peakRss();
  return report;
}

Json App::BuildReport::toJson() const {
  Json j;
  j["seconds"] = seconds;
  j["peak_rss_mib"] = static_cast<double>(peakRssKiB) / 1024.0;
  for (const auto& t : timings) j["steps"].push_back({{"id", t.id}, {"seconds", t.seconds}});
  j["cache_dir"] = cacheDir.string();
  for (const auto& n : nodes) {
    Json nj{{"id", n.id}, {"status", n.status}, {"read", n.read}, {"seconds", n.seconds}, {"key", n.key}, {"quality", n.quality}};
    if (!n.reason.empty()) nj["reason"] = n.reason;
    if (!n.decision.is_null()) nj["decision"] = n.decision;
    j["nodes"].push_back(nj);
  }
  j["skipped_outputs"] = Json::array();
  for (const auto& sk : skipped) j["skipped_outputs"].push_back({{"file", sk.file.string()}, {"pointer", sk.pointer}, {"reason", sk.reason}});
  for (const auto& o : outputs)
    j["outputs"].push_back({{"file", o.file.string()}, {"format", o.format}, {"triangles", o.triangles}, {"vertices", o.vertices},
                            {"bytes", o.bytes}, {"max_error_m", o.maxError}, {"seconds", o.seconds}, {"note", o.note},
                            {"status", o.reused ? "reused" : "rebuilt"}});
  return j;
}

namespace {
// One line of measures: "resolution 2, nodata_share 0.0008, ..., vs T: rmse 1.02 ...". Of a
// feature set's attribute shares only those an operation uses (used_attributes); the JSON
// report keeps every field's.
std::string qualityText(const Json& q) {
  std::vector<std::string> parts;
  for (const auto& [k, v] : q.items()) {
    if (k == "kind" || k == "used_attributes") continue;
    if (k == "attributes" && v.is_object()) {
      const Json used = q.value("used_attributes", Json::array());
      std::size_t shown = 0;
      for (const auto& a : used)
        if (a.is_string() && v.contains(a.get<std::string>())) {
          parts.push_back("attribute_share:" + a.get<std::string>() + " " + v[a.get<std::string>()].dump());
          ++shown;
        }
      if (v.size() > shown) parts.push_back(std::to_string(v.size() - shown) + " other field(s) in the JSON report");
    } else if (k == "vs") {
      for (const auto& [t, m] : v.items()) {
        std::string s = "vs " + t + ":";
        for (const auto& [mk, mv] : m.items()) s += " " + mk + " " + mv.dump();
        parts.push_back(s);
      }
    } else {
      parts.push_back(k + " " + v.dump());
    }
  }
  return join(parts, ", ");
}
}  // namespace

std::string App::BuildReport::toText() const {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(3);
  for (const auto& n : nodes) {
    if (n.status == "skipped") o << "  skipped " << n.id << ": " << n.reason << "\n";
    if (n.decision.is_object()) {
      o << "  chose " << n.decision.value("chosen", std::string()) << " as " << n.id << " (" << n.decision.value("goal", std::string()) << " "
        << n.decision.value("criterion", std::string()) << "):";
      for (const auto& c : n.decision["candidates"]) o << " " << c.value("id", std::string()) << " = " << c["value"].dump();
      o << "\n";
    }
    if (n.quality.is_object()) o << "  quality " << n.id << ": " << qualityText(n.quality) << "\n";
  }
  for (const auto& sk : skipped) o << "  skipped " << sk.file.string() << ": " << sk.reason << "\n";
  if (cacheDir.empty()) {
    for (const auto& t : timings) o << "  step " << t.id << ": " << t.seconds << " s\n";
  } else {
    std::size_t rebuilt = 0;
    for (const auto& n : nodes) {
      o << "  node " << n.id << ": " << n.status;
      if (n.status == "rebuilt") ++rebuilt, o << " (" << n.seconds << " s)";
      else if (n.status == "reused") o << (n.read ? " (read from cache)" : " (cached, not read)");
      o << "\n";
    }
    o << "  cache " << cacheDir.string() << ": " << rebuilt << " of " << nodes.size() << " node(s) rebuilt\n";
  }
  for (const auto& out : outputs) {
    if (out.reused) {
      o << "  kept " << out.file.string() << " (up to date, " << out.format << ", " << out.triangles << " triangles, " << out.bytes / 1024
        << " KiB)\n";
      continue;
    }
    o << "  wrote " << out.file.string() << " (" << out.format << ", " << out.triangles << " triangles, " << out.vertices
      << " vertices, " << out.bytes / 1024 << " KiB, " << out.seconds << " s";
    if (out.maxError > 0) o << ", max error " << out.maxError << " m";
    o << ")\n";
    if (!out.note.empty()) o << "    " << out.note << "\n";
  }
  o << "  total " << seconds << " s, peak memory " << peakRssKiB / 1024 << " MiB\n";
  return o.str();
}

std::string App::operationsHelp(const std::string& name) const {
  std::ostringstream o;
  for (const auto& d : ops_.all()) {
    const auto& s = d.signature;
    if (!name.empty() && !iequals(s.name, name)) continue;
    o << s.name;
    if (!s.aliases.empty()) o << " (also: " << join(s.aliases, ", ") << ")";
    o << "\n    " << s.description << "\n";
    std::vector<std::string> ins;
    for (auto k : s.inputs) ins.push_back(toString(k));
    o << "    input: " << (ins.empty() ? "none" : join(ins, ", ")) << "  ->  output: " << toString(s.output) << "\n";
    if (!s.reference.empty()) o << "    implements: " << s.reference << "\n";
    if (const fs::path plugin = pluginOf(s.name); !plugin.empty()) o << "    plugin: " << plugin.string() << "\n";
    o << "  args:\n" << optionsHelp(s.options) << "\n";
  }
  if (!name.empty() && o.str().empty()) {
    std::vector<std::string> names;
    for (const auto& d : ops_.all()) names.push_back(d.signature.name);
    throw Error("no operation '" + name + "'", didYouMean(name, names));
  }
  return o.str();
}

std::string App::operationsMarkdown() const {
  std::ostringstream o;
  o << "# Operations and outputs\n\n_Generated by `theatergen docs` from the operation declarations; do not edit._\n\n";
  for (const auto& d : ops_.all()) {
    const auto& s = d.signature;
    if (!pluginOf(s.name).empty()) continue;  // the docs list built-in operations only
    o << "## " << s.name << "\n\n" << s.description << "\n\n";
    if (!s.aliases.empty()) o << "Also accepted: " << join(s.aliases, ", ") << ".\n\n";
    std::vector<std::string> ins;
    for (auto k : s.inputs) ins.push_back(toString(k));
    o << "- input: " << (ins.empty() ? "none" : join(ins, ", ")) << "\n- output: " << toString(s.output) << "\n";
    if (!s.reference.empty()) o << "- implements: " << s.reference << "\n";
    if (!s.provides.empty()) o << "- provides: " << join(s.provides, ", ") << " (what outputs may need)\n";
    o << "\n" << optionsMarkdown(s.options) << "\n";
  }
  o << "# Populate arguments\n\n" << optionsMarkdown(catalog_.acquisitionArgs) << "\n";
  for (const auto& out : catalog_.outputs) {
    o << "# Output " << out.format << "\n\n" << out.description << "\n\nFile extensions: " << join(out.extensions, ", ")
      << ". Also accepted as format: " << join(out.aliases, ", ") << ".\n\n";
    if (!out.needsContent.empty())
      o << "Needs " << out.needsContent << ": one of its data must come from an operation providing them (a `check` error at `/Outputs/<i>/data` otherwise).\n\n";
    o << "## Constraints\n\n" << optionsMarkdown(out.constraints) << "\n";
  }
  return o.str();
}

}  // namespace tg
