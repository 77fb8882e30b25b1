// Semantic validation of descriptions: the rules of paper section 3.1 (formulas 1-9):
//   D = S+ A [A ∪ O]* E+  (at least one source, one acquisition, one export);
//   S: unique source ids (3.1.1); A: declared source, new data id, bbox inside the source (3.1.2);
//   O: d1 declared earlier, d2 new (3.1.3); E: format, data ids, format constraints (3.1.4).
// Every problem is reported in one pass with its JSON pointer, the id involved and a hint.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "core/strings.hpp"
#include "geo/crs.hpp"
#include "scene/expr.hpp"
#include "scene/keys.hpp"
#include "scene/parse.hpp"

namespace tg {

namespace {

using scene_keys::Key;

std::string boxText(const std::array<double, 4>& b) {
  return Extent{b[0], b[1], b[2], b[3]}.str();
}

// Kinds and probing shared by validateScene and inferDataKinds.
class Prober {
 public:
  Prober(const Scene& scene, const Catalog& catalog) : scene_(scene), catalog_(catalog) {}

  // Probes (once) a local source; problems go to `diags` when given.
  const std::optional<SourceInfo>& info(std::size_t i, Diagnostics* diags, const std::string& pathPointer) {
    auto it = cache_.find(i);
    if (it != cache_.end()) return it->second;
    std::optional<SourceInfo> out;
    const SourceDecl& s = scene_.sources[i];
    if (catalog_.probe && s.type == SourceDecl::Type::Local && !s.path.empty()) {
      try {
        out = catalog_.probe(s);
        if (diags)
          for (const Diagnostic& w : out->warnings) diags->add(w);
      } catch (const Error& e) {
        if (diags)
          for (Diagnostic d : e.diagnostics().items()) {
            if (d.pointer.empty()) d.pointer = pathPointer;
            if (d.id.empty()) d.id = s.id;
            if (d.hint.empty()) d.hint = "check the path and the format of source '" + s.id + "'";
            diags->add(d);
          }
      } catch (const std::exception& e) {
        if (diags)
          diags->error(pathPointer, s.id, std::string("cannot read source '") + s.id + "': " + e.what(),
                       "check the path and the format");
      }
    }
    return cache_[i] = out;
  }

  DataKind sourceKind(std::size_t i, Diagnostics* diags, const std::string& pathPointer) {
    const SourceDecl& s = scene_.sources[i];
    if (s.args.is_object() && s.args.contains("kind") && s.args["kind"].is_string())
      if (auto k = dataKindFromName(s.args["kind"].get<std::string>())) return *k;
    if (s.type == SourceDecl::Type::Geoserver) {
      const std::string p = toLower(s.protocol);
      if (p == "wms") return DataKind::Image;
      if (p == "wcs") return DataKind::Elevation;
      if (p == "wfs") return DataKind::Features;
      return DataKind::Any;
    }
    const auto& inf = info(i, diags, pathPointer);
    return inf ? inf->kind : DataKind::Any;
  }

  std::optional<std::size_t> sourceIndex(const std::string& id) const {
    for (std::size_t i = 0; i < scene_.sources.size(); ++i)
      if (scene_.sources[i].id == id) return i;
    return std::nullopt;
  }

 private:
  const Scene& scene_;
  const Catalog& catalog_;
  std::map<std::size_t, std::optional<SourceInfo>> cache_;
};

struct Declared {
  std::size_t position;  // acquisitions first, then operations in flattened order
  std::string pointer;
  DataKind kind = DataKind::Any;
};

class Validator {
 public:
  Validator(const Scene& scene, const Catalog& catalog, Diagnostics& diags)
      : s_(scene), c_(catalog), d_(diags), probe_(scene, catalog) {}

  void run() {
    counts();
    sources();
    declareData();
    acquisitions();
    operations();
    outputs();
    conditions();
  }

 private:
  // Pointer of key `canonical` in the block at `block`, using the spelling the user wrote.
  std::string keyPtr(const std::string& block, const std::vector<Key>& table, const std::string& canonical) const {
    if (s_.json.is_object()) {
      try {
        const Json& b = s_.json.at(Json::json_pointer(block));
        if (b.is_object())
          for (const auto& sp : scene_keys::spellings(table, canonical))
            if (b.contains(sp)) return block + "/" + pointerSegment(sp);
      } catch (const std::exception&) {
      }
    }
    return block + "/" + canonical;
  }
  bool written(const std::string& block, const std::vector<Key>& table, const std::string& canonical) const {
    if (!s_.json.is_object()) return false;
    try {
      const Json& b = s_.json.at(Json::json_pointer(block));
      for (const auto& sp : scene_keys::spellings(table, canonical))
        if (b.contains(sp)) return true;
    } catch (const std::exception&) {
    }
    return false;
  }

  void counts() {
    if (s_.sources.empty())
      d_.error("/Sources", {}, "a description needs at least one source (paper: D = S+ A [A ∪ O]* E+)",
               "add \"Sources\": [ { \"id\": \"...\", \"type\": \"localAccess\", \"path\": \"...\" } ]");
    if (s_.acquisitions.empty())
      d_.error("/Populate", {}, "a description needs at least one acquisition",
               "add \"Populate\": [ { \"source\": \"<source id>\", \"id\": \"<data id>\", \"bbox\": [xmin, ymin, xmax, ymax] } ]");
    if (s_.outputs.empty())
      d_.error("/Outputs", {}, "a description needs at least one output",
               "add \"Outputs\": [ { \"format\": \"GLTF\", \"data\": [\"<data id>\"], \"file\": \"theater.glb\" } ]");
  }

  bool crsOk(const std::string& crs, const std::string& pointer, const std::string& id) {
    if (crs.empty()) return true;
    auto it = crsCache_.find(crs);
    if (it == crsCache_.end()) {
      std::string why;
      const bool ok = Crs::tryFromUser(crs, &why).has_value();
      it = crsCache_.emplace(crs, ok ? std::string{} : (why.empty() ? std::string("not understood") : why)).first;
    }
    if (it->second.empty()) return true;
    d_.error(pointer, id, "CRS '" + crs + "' cannot be understood: " + it->second,
             "write an authority code such as \"EPSG:3946\", a WKT or a PROJ string");
    return false;
  }

  void sources() {
    const auto& T = scene_keys::sourceKeys();
    std::map<std::string, std::string> seen;
    for (std::size_t i = 0; i < s_.sources.size(); ++i) {
      const SourceDecl& src = s_.sources[i];
      const std::string& p = src.pointer;
      if (src.id.empty()) {
        d_.error(p, {}, "source has no 'id'", "give it an \"id\" used by Populate blocks");
      } else if (auto it = seen.find(src.id); it != seen.end()) {
        d_.error(keyPtr(p, T, "id"), src.id, "source id '" + src.id + "' is already declared at " + it->second,
                 "give each source its own id");
      } else {
        seen[src.id] = p;
      }
      crsOk(src.crs, keyPtr(p, T, "crs"), src.id);
      crsOk(src.overrideCrs, keyPtr(p, T, "override_crs"), src.id);
      if (!src.crs.empty() && !src.overrideCrs.empty())
        d_.error(keyPtr(p, T, "override_crs"), src.id, "source '" + src.id + "' gives both \"crs\" and \"override_crs\"",
                 "keep \"override_crs\" to force a CRS over the file's, or \"crs\" for a file without one");
      if (src.type == SourceDecl::Type::Geoserver && !src.overrideCrs.empty())
        d_.error(keyPtr(p, T, "override_crs"), src.id, "\"override_crs\" is for local files", "give a geoserver source the CRS to ask for in \"crs\"");
      if (src.type == SourceDecl::Type::Local) {
        if (src.path.empty())
          d_.error(p, src.id, "local source has no 'path'", "give the data file in \"path\" (relative to the description)");
        else
          probe_.info(i, &d_, keyPtr(p, T, "path"));
      } else {
        if (src.url.empty())
          d_.error(p, src.id, "geoserver source has no 'url'", "give the service address, e.g. \"url\": \"https://host/geoserver/ows\"");
        else if (src.url.rfind("http://", 0) != 0 && src.url.rfind("https://", 0) != 0)
          d_.error(keyPtr(p, T, "url"), src.id, "geoserver url '" + src.url + "' is not an http(s) address",
                   "write \"http://...\" or \"https://...\"");
        const auto& protos = scene_keys::protocols();
        if (src.protocol.empty())
          d_.error(p, src.id, "geoserver source has no 'protocol'", "give \"protocol\": one of " + join(protos, ", "));
        else if (std::none_of(protos.begin(), protos.end(), [&](const std::string& x) { return iequals(x, src.protocol); }))
          d_.error(keyPtr(p, T, "protocol"), src.id, "unknown geoserver protocol '" + src.protocol + "'",
                   didYouMean(src.protocol, protos));
      }
    }
  }

  void declare(const std::string& id, const std::string& pointer, const std::string& idPointer, std::size_t position) {
    if (id.empty()) return;
    if (auto it = data_.find(id); it != data_.end()) {
      d_.error(idPointer, id, "data id '" + id + "' is already declared at " + it->second.pointer,
               "each acquisition and operation makes new data: give it a new id");
      return;
    }
    if (auto si = probe_.sourceIndex(id)) {
      d_.error(idPointer, id, "data id '" + id + "' is already the id of source " + s_.sources[*si].pointer,
               "data and sources need different ids, e.g. 'Loaded" + id + "'");
      return;
    }
    data_[id] = {position, pointer, DataKind::Any};
  }

  void declareData() {
    for (std::size_t i = 0; i < s_.acquisitions.size(); ++i) {
      const auto& a = s_.acquisitions[i];
      declare(a.id, a.pointer, keyPtr(a.pointer, scene_keys::acquisitionKeys(), "id"), i);
    }
    for (std::size_t j = 0; j < s_.operations.size(); ++j) {
      const auto& o = s_.operations[j];
      declare(o.id, o.pointer, keyPtr(o.pointer, scene_keys::operationKeys(), "id"), s_.acquisitions.size() + j);
    }
  }

  // Checks a reference from the block at `position` (whose own data id is `selfId`); problems
  // are reported with `diagId`. Returns the referenced data's kind when usable.
  std::optional<DataKind> ref(const std::string& target, std::size_t position, const std::string& selfId,
                              const std::string& pointer, const std::string& blockPointer, const std::string& diagId) {
    if (target.empty()) {
      d_.error(pointer, diagId, "empty data id", "name a data declared before this block");
      return std::nullopt;
    }
    const auto it = data_.find(target);
    if (it != data_.end() && it->second.position < position) return it->second.kind;
    if (target == selfId) {
      d_.error(pointer, diagId, "'" + target + "' uses itself as input", "use data declared before this block");
      return std::nullopt;
    }
    if (it != data_.end()) {
      d_.error(pointer, diagId, "data '" + target + "' is declared later, at " + it->second.pointer,
               "move " + it->second.pointer + " before " + blockPointer + ": data can only use data declared before it");
      return std::nullopt;
    }
    if (probe_.sourceIndex(target)) {
      d_.error(pointer, diagId, "'" + target + "' is a source, not data",
               "acquire it in Populate ({\"source\": \"" + target + "\", \"id\": \"...\"}) and use that data id");
      return std::nullopt;
    }
    std::vector<std::string> earlier;
    for (const auto& [id, decl] : data_)
      if (decl.position < position) earlier.push_back(id);
    const std::string near = closestMatch(target, earlier);
    d_.error(pointer, diagId, "unknown data id '" + target + "'",
             !near.empty() ? "did you mean '" + near + "'?"
             : blockPointer.rfind("/Outputs", 0) == 0 ? std::string("declare it in Populate or Build")
                                                       : "declare it in Populate or Build before " + blockPointer);
    return std::nullopt;
  }

  void checkKind(std::optional<DataKind> got, DataKind expected, const std::string& target, const std::string& what,
                 const std::string& pointer, const std::string& id) {
    if (!got || *got == DataKind::Any || expected == DataKind::Any || *got == expected) return;
    d_.error(pointer, id, what + " expects " + toString(expected) + ", but '" + target + "' is " + toString(*got),
             std::string("give data that is ") + toString(expected));
  }

  void acquisitions() {
    const auto& T = scene_keys::acquisitionKeys();
    for (std::size_t i = 0; i < s_.acquisitions.size(); ++i) {
      const AcquisitionDecl& a = s_.acquisitions[i];
      const std::string& p = a.pointer;
      if (a.id.empty()) d_.error(p, {}, "acquisition has no 'id'", "give the new data an \"id\"");
      crsOk(a.crs, keyPtr(p, T, "crs"), a.id);
      std::optional<std::size_t> si;
      if (a.source.empty()) {
        if (!written(p, T, "source"))  // a wrongly typed 'source' was reported by the parser
          d_.error(p, a.id, "acquisition has no 'source'", "name a source declared in \"Sources\"");
      } else if (!(si = probe_.sourceIndex(a.source))) {
        std::vector<std::string> ids;
        for (const auto& s : s_.sources)
          if (std::find(ids.begin(), ids.end(), s.id) == ids.end()) ids.push_back(s.id);
        std::string hint = didYouMean(a.source, ids);
        if (data_.count(a.source)) hint = "'" + a.source + "' is data; Populate reads sources: " + hint;
        d_.error(keyPtr(p, T, "source"), a.id, "unknown source '" + a.source + "'", hint);
      }
      if (si) {
        const SourceDecl& src = s_.sources[*si];
        const std::string pathPtr = keyPtr(src.pointer, scene_keys::sourceKeys(), "path");
        if (!a.id.empty() && data_.count(a.id) && data_[a.id].pointer == p)
          data_[a.id].kind = probe_.sourceKind(*si, &d_, pathPtr);
        // Geoserver acquisitions pass their args to the server (validated when requested).
        if (src.type == SourceDecl::Type::Local)
          validateOptions(a.args, c_.acquisitionArgs, keyPtr(p, T, "args"), "acquisition", a.id, d_);
        // what build refuses from the header alone: reading a source without a CRS in another one
        const auto& inf = probe_.info(*si, nullptr, {});
        if (!a.crs.empty() && inf && inf->crs.empty() && inf->kind != DataKind::PointCloud)
          d_.error(keyPtr(p, T, "crs"), a.id,
                   "source '" + src.id + "' has no CRS (its file gives none and the source declares none), so it cannot be read in " + a.crs,
                   "declare \"crs\" on source '" + src.id + "' (at " + src.pointer + "), or drop the acquisition's \"crs\"");
      }
      if (a.bbox) bbox(a, si, keyPtr(p, T, "bbox"));
    }
  }

  void bbox(const AcquisitionDecl& a, std::optional<std::size_t> si, const std::string& ptr) {
    const auto& b = *a.bbox;
    if (!std::all_of(b.begin(), b.end(), [](double v) { return std::isfinite(v); })) {
      d_.error(ptr, a.id, "bbox must be 4 finite numbers", "write [xmin, ymin, xmax, ymax]");
      return;
    }
    if (!(b[0] < b[2]) || !(b[1] < b[3])) {
      d_.error(ptr, a.id, "bbox " + boxText(b) + " is empty or reversed: it needs xmin < xmax and ymin < ymax",
               "write [xmin, ymin, xmax, ymax]" +
                   std::string(b[0] >= b[2] && b[1] >= b[3] ? "" : (b[0] >= b[2] ? " (swap the x values)" : " (swap the y values)")));
      return;
    }
    if (!si) return;
    const SourceDecl& src = s_.sources[*si];
    const auto& inf = probe_.info(*si, nullptr, {});
    if (!inf || !inf->extent.valid()) return;
    const std::string extentCrs = inf->crs;  // the effective CRS (the file's, or the declared one it uses)
    const std::string bboxCrs = !a.crs.empty() ? a.crs : extentCrs;
    Extent box{b[0], b[1], b[2], b[3]};
    std::string transformedNote;
    if (!bboxCrs.empty() && !extentCrs.empty() && bboxCrs != extentCrs) {
      const auto from = Crs::tryFromUser(bboxCrs);
      const auto to = Crs::tryFromUser(extentCrs);
      if (!from || !to) return;  // reported where written
      if (!from->equivalentTo(*to)) {
        try {
          box = Transformer(*from, *to).transformExtent(box);
        } catch (const Error& e) {
          d_.error(ptr, a.id, "bbox cannot be transformed from " + bboxCrs + " to the CRS of source '" + src.id + "'",
                   e.what());
          return;
        }
        if (!box.valid() || !std::isfinite(box.xmin) || !std::isfinite(box.xmax) || !std::isfinite(box.ymin) ||
            !std::isfinite(box.ymax)) {
          d_.error(ptr, a.id, "bbox " + boxText(b) + " cannot be transformed from " + bboxCrs + " to the CRS of source '" + src.id + "'",
                   "check that the coordinates are in " + bboxCrs + " (x = easting or longitude first)");
          return;
        }
        const auto code = to->epsgCode();
        transformedNote = " (" + box.str() + " in " + (code ? *code : std::string("the source's CRS")) + ")";
      }
    }
    const Extent& e = inf->extent;
    const double tol = 1e-6 * std::max(e.width(), e.height());
    if (e.contains(box, tol)) return;
    // A vector layer's or point cloud's extent is the bounding box of its content, not a coverage:
    // asking for the features of a larger area is normal, so overlapping is enough there.
    if ((inf->kind == DataKind::Features || inf->kind == DataKind::PointCloud) && e.intersects(box)) return;
    std::string hint;
    if (e.intersects(box))
      hint = "the part inside the source is " + e.intersection(box).str() + (transformedNote.empty() ? "" : " in the source's CRS") +
             "; shrink the bbox";
    else
      hint = "it does not overlap the source at all: check the coordinates, their order (x = easting or longitude first) and the CRS";
    d_.error(ptr, a.id, "bbox " + boxText(b) + transformedNote + " is not inside the extent of source '" + src.id +
                            "' " + e.str(), hint);
  }

  void operations() {
    const auto& T = scene_keys::operationKeys();
    for (std::size_t j = 0; j < s_.operations.size(); ++j) {
      const OperationDecl& o = s_.operations[j];
      const std::size_t position = s_.acquisitions.size() + j;
      const std::string& p = o.pointer;
      if (o.id.empty()) d_.error(p, {}, "Build block has no 'id'", "give the new data an \"id\"");
      const OperationSignature* sig = nullptr;
      if (!o.operation.empty() && !o.process.empty()) {
        d_.error(p, o.id, "a Build block has either 'operation' (internal) or 'process' (external command), not both",
                 "split it into two blocks");
      } else if (o.operation.empty() && o.process.empty()) {
        d_.error(p, o.id, "Build block has neither 'operation' nor 'process'",
                 "give an internal \"operation\" name or an external \"process\" command line");
      }
      if (!o.operation.empty()) {
        sig = c_.findOperation(o.operation);
        const std::string op = keyPtr(p, T, "operation");
        if (!sig) {
          d_.error(op, o.id, "unknown operation '" + o.operation + "'", didYouMean(o.operation, c_.operationNames()));
        } else if (o.operation != sig->name &&
                   std::find(sig->aliases.begin(), sig->aliases.end(), o.operation) == sig->aliases.end()) {
          d_.warning(op, o.id, "operation '" + o.operation + "' is spelled '" + sig->name + "'", "write '" + sig->name + "'");
        }
        for (const char* key : {"result", "format"})
          if (written(p, T, key))
            d_.error(keyPtr(p, T, key), o.id, std::string("'") + key + "' only applies to external process blocks",
                     "remove it, or use \"process\" for an external command");
      } else if (!o.process.empty()) {
        if (o.result.empty())
          d_.error(p, o.id, "process block has no 'result'", "give the file the command writes in \"result\"");
        if (o.format.empty())
          d_.error(p, o.id, "process block has no 'format'", "give the format of the result file, e.g. \"GPKG\" or \"PNG\"");
      }
      // Inputs.
      const bool needInputs = !o.process.empty() || (sig && !sig->inputs.empty());
      if (o.inputs.empty() && needInputs && !written(p, T, "input"))
        d_.error(p, o.id, "Build block has no 'input'", "name the data it works on, declared before it");
      const std::string inPtr = keyPtr(p, T, "input");
      const bool inputArray = [&] {
        try {
          return s_.json.at(Json::json_pointer(inPtr)).is_array();
        } catch (const std::exception&) {
          return false;
        }
      }();
      const std::size_t implicit = o.parent.empty() ? 0 : 1;
      for (std::size_t k = 0; k < o.inputs.size(); ++k) {
        std::string ptr = p;
        if (k >= implicit) ptr = inputArray ? inPtr + "/" + std::to_string(k - implicit) : inPtr;
        const auto kind = ref(o.inputs[k], position, o.id, ptr, p, o.id);
        if (sig && !sig->inputs.empty() && k < sig->inputs.size())
          checkKind(kind, sig->inputs[k], o.inputs[k], "operation " + sig->name + " input " + std::to_string(k + 1), ptr, o.id);
      }
      if (sig && !sig->inputs.empty() && !o.inputs.empty() && o.inputs.size() != sig->inputs.size()) {
        const std::size_t n = sig->inputs.size();
        std::string kinds;
        for (std::size_t k = 0; k < n; ++k) kinds += (k ? ", " : "") + std::string(toString(sig->inputs[k]));
        d_.error(o.inputs.size() > implicit ? inPtr : p, o.id,
                 "operation " + sig->name + " takes " + std::to_string(n) + " input" + (n == 1 ? "" : "s") + " (" + kinds +
                     "), got " + std::to_string(o.inputs.size()) + (implicit ? " (counting the parent block's data)" : ""),
                 n == 1 && implicit ? "inside 'then' the parent's data is the input: remove \"input\"" : "give exactly " + std::to_string(n));
      }
      // Arguments.
      if (sig) {
        const std::string ap = keyPtr(p, T, "args");
        Diagnostics local;
        const Json given = validateOptions(o.args, sig->options, ap, "operation " + sig->name, o.id, local);
        const bool valid = !local.hasErrors();
        d_.append(local);
        if (valid && sig->checkArgs) sig->checkArgs(Args(given), ap, o.id, d_);
        if (o.args.is_object()) dataRefArgs(o, *sig, ap, position);
      }
      if (!o.id.empty() && data_.count(o.id) && data_[o.id].pointer == p) {
        data_[o.id].kind = sig ? sig->output : DataKind::Any;
        if (sig && sig->outputKindOfInputs) data_[o.id].kind = sharedKind(o.inputs);
      }
    }
  }

  // The kind every id of `ids` has (Any when they differ or one is unknown).
  DataKind sharedKind(const std::vector<std::string>& ids) const {
    std::optional<DataKind> k;
    for (const auto& id : ids) {
      const auto it = data_.find(id);
      const DataKind x = it == data_.end() ? DataKind::Any : it->second.kind;
      if (k && *k != x) return DataKind::Any;
      k = x;
    }
    return k.value_or(DataKind::Any);
  }

  // One condition or criterion (scene/expr.hpp): syntax, names, types, data declared before
  // the block at `position` (every data for outputs: SIZE_MAX).
  void expression(const std::string& text, const std::string& ptr, const std::string& id, std::size_t position,
                  std::optional<DataKind> candidateKind, ExprType want) {
    std::string err;
    std::size_t at = 0;
    const Expr e = parseExpr(text, &err, &at);
    const char* what = candidateKind ? "criterion" : "condition";
    if (!e) {
      d_.error(ptr, id, std::string(what) + " syntax error at column " + std::to_string(at + 1) + " of \"" + text + "\": " + err,
               "the grammar is in docs/language.md, \"Conditions\"");
      return;
    }
    ExprScope scope;
    scope.variables = &s_.variables;
    scope.candidateKind = candidateKind;
    scope.data = [this, position](const std::string& ref, std::string* later) -> std::optional<DataKind> {
      const auto it = data_.find(ref);
      if (it == data_.end()) return std::nullopt;
      if (it->second.position >= position) {
        *later = it->second.pointer;
        return std::nullopt;
      }
      return it->second.kind;
    };
    scope.trusted = [this](const std::string& ref) {
      for (const auto& a : s_.acquisitions)
        if (a.id == ref) {
          if (a.trusted) return true;
          for (const auto& src : s_.sources)
            if (src.id == a.source && src.trusted) return true;
        }
      return false;
    };
    const auto t = checkExpr(e, text, scope, ptr, id, d_);
    if (t && *t != want)
      d_.error(ptr, id, std::string(what) + " \"" + text + "\" is a " + toString(*t) + ", not a " + toString(want),
               candidateKind ? "give a number to minimise or maximise, e.g. nodata_share or rmse_vs:Trusted"
                             : "give a comparison, e.g. quality(Dem).nodata_share < 0.05 and detail == \"high\"");
  }

  void conditions() {
    const std::size_t n = s_.acquisitions.size();
    for (std::size_t j = 0; j < s_.operations.size(); ++j) {
      const auto& o = s_.operations[j];
      if (!o.when.empty()) expression(o.when, keyPtr(o.pointer, scene_keys::operationKeys(), "when"), o.id, n + j, std::nullopt, ExprType::Bool);
      const OperationSignature* sig = o.operation.empty() ? nullptr : c_.findOperation(o.operation);
      if (sig && !sig->criterionArg.empty() && o.inputs.size() < 2)
        d_.error(keyPtr(o.pointer, scene_keys::operationKeys(), "input"), o.id,
                 "operation " + sig->name + " chooses among its inputs, and has " + std::to_string(o.inputs.size()),
                 "give two or more candidate data ids in \"input\": [\"A\", \"B\"]");
      if (!sig || sig->criterionArg.empty() || !o.args.is_object() || !o.args.contains(sig->criterionArg) || !o.args[sig->criterionArg].is_string())
        continue;
      DataKind k = sharedKind(o.inputs);
      if (k == DataKind::Image || k == DataKind::Model)
        d_.error(keyPtr(o.pointer, scene_keys::operationKeys(), "input"), o.id,
                 "operation " + sig->name + ": its candidates are " + toString(k) + "s, which have no quality measures",
                 "choose among elevation rasters, feature sets or point clouds");
      expression(o.args[sig->criterionArg].get<std::string>(), keyPtr(o.pointer, scene_keys::operationKeys(), "args") + "/" + sig->criterionArg, o.id,
                 n + j, k, ExprType::Number);
    }
    for (const auto& out : s_.outputs)
      if (!out.when.empty())
        expression(out.when, keyPtr(out.pointer, scene_keys::outputKeys(), "when"), out.file.string(), SIZE_MAX, std::nullopt, ExprType::Bool);
  }

  void dataRefArgs(const OperationDecl& o, const OperationSignature& sig, const std::string& ap, std::size_t position) {
    for (const auto& spec : sig.options) {
      if (spec.type != OptionType::DataRef && spec.type != OptionType::DataRefList) continue;
      for (const auto& [key, value] : o.args.items()) {
        const bool match = key == spec.name || std::find(spec.aliases.begin(), spec.aliases.end(), key) != spec.aliases.end();
        if (!match) continue;
        const std::string kp = ap + "/" + pointerSegment(key);
        std::vector<std::pair<std::string, std::string>> refs;  // id, pointer
        if (value.is_string()) refs.emplace_back(value.get<std::string>(), kp);
        else if (value.is_array() && spec.type == OptionType::DataRefList)
          for (std::size_t i = 0; i < value.size(); ++i)
            if (value[i].is_string()) refs.emplace_back(value[i].get<std::string>(), kp + "/" + std::to_string(i));
        const auto want = spec.dataKind.empty() ? std::optional<DataKind>{} : dataKindFromName(spec.dataKind);
        for (const auto& [target, ptr] : refs) {
          if (target.empty()) continue;  // validateOptions reported it
          const auto kind = ref(target, position, o.id, ptr, o.pointer, o.id);
          if (want) checkKind(kind, *want, target, "argument '" + spec.name + "' of operation " + sig.name, ptr, o.id);
        }
      }
    }
  }

  // Why an output's file would be written outside the output folder or over what theatergen
  // owns there ("" = fine): absolute, climbing out with '..', control characters (a NUL would
  // cut the name), or inside the build cache.
  static std::string outputPathProblem(const std::filesystem::path& file) {
    const std::string text = file.string();
    if (std::any_of(text.begin(), text.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; }))
      return "has a control character in its name";
    if (file.is_absolute() || file.has_root_name() || file.has_root_directory()) return "is an absolute path, outside the output folder";
    const std::filesystem::path norm = file.lexically_normal();
    if (!norm.empty() && *norm.begin() == "..") return "climbs out of the output folder";
    if (norm.empty() || norm == "." || norm.filename().empty()) return "names a folder, not a file";
    if (!norm.empty() && *norm.begin() == ".theatergen-cache") return "is inside the build cache (.theatergen-cache)";
    return "";
  }
  static std::string printable(const std::string& s) {
    std::string out;
    for (char c : s) {
      if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
        static const char* hex = "0123456789abcdef";
        out += "\\x";
        out += hex[(static_cast<unsigned char>(c) >> 4) & 15];
        out += hex[static_cast<unsigned char>(c) & 15];
      } else {
        out += c;
      }
    }
    return out;
  }

  // The acquisitions the data `id` is made of through positional inputs (the terrain's lineage;
  // data given in args, e.g. building footprints, are not followed).
  void lineage(const std::string& id, std::set<std::string>& seen, std::vector<const AcquisitionDecl*>& out) const {
    if (!seen.insert(id).second) return;
    for (const AcquisitionDecl& a : s_.acquisitions)
      if (a.id == id) out.push_back(&a);
    for (const OperationDecl& o : s_.operations)
      if (o.id == id && !o.external())
        for (const std::string& in : o.inputs) lineage(in, seen, out);
  }

  // Whether an operation in the lineage of `id` (through positional inputs) provides `what`
  // (OperationSignature::provides); also true when the lineage has an external process or an
  // operation check does not know (its content cannot be told from the description).
  bool mayProvide(const std::string& id, const std::string& what, std::set<std::string>& seen) const {
    if (!seen.insert(id).second) return false;
    bool declared = false;
    for (const AcquisitionDecl& a : s_.acquisitions) declared = declared || a.id == id;
    for (const OperationDecl& o : s_.operations) {
      if (o.id != id) continue;
      declared = true;
      if (o.external()) return true;
      const OperationSignature* sig = o.operation.empty() ? nullptr : c_.findOperation(o.operation);
      if (!sig) return true;  // reported as unknown elsewhere
      if (std::find(sig->provides.begin(), sig->provides.end(), what) != sig->provides.end()) return true;
      for (const std::string& in : o.inputs)
        if (mayProvide(in, what, seen)) return true;
    }
    return !declared;  // an unknown id is reported as such
  }

  // What build refuses for an output whose data hold none of what it needs (OPENDRIVE: roads).
  void requireNeeded(const OutputDecl& out, const OutputSignature& sig, const std::string& dataPointer, const std::string& label) {
    if (sig.needsContent.empty() || out.data.empty()) return;
    std::set<std::string> seen;
    for (const std::string& id : out.data)
      if (mayProvide(id, sig.needsContent, seen)) return;
    std::string providers;
    for (const OperationSignature& op : c_.operations)
      if (std::find(op.provides.begin(), op.provides.end(), sig.needsContent) != op.provides.end()) providers += (providers.empty() ? "" : ", ") + op.name;
    d_.error(dataPointer, label,
             "output " + sig.format + " needs " + sig.needsContent + ", and none of its data (" + join(out.data, ", ") + ") has them: no " +
                 (providers.empty() ? std::string("operation providing them") : providers) + " in their lineage",
             sig.needsContentHint.empty() ? "list data made by " + providers : sig.needsContentHint);
  }

  // What build refuses for a tiled output, from the headers: an elevation without CRS under it.
  void requirePlacedTerrain(const OutputDecl& out, const OutputSignature& sig, const std::string& label) {
    std::set<std::string> seen;
    std::vector<const AcquisitionDecl*> acquired;
    for (const std::string& id : out.data) lineage(id, seen, acquired);
    for (const AcquisitionDecl* a : acquired) {
      const auto si = probe_.sourceIndex(a->source);
      if (!si || !a->crs.empty()) continue;  // an acquisition "crs" on a source without one is reported there
      const auto& inf = probe_.info(*si, nullptr, {});
      if (!inf || inf->kind != DataKind::Elevation || !inf->crs.empty()) continue;
      const SourceDecl& src = s_.sources[*si];
      d_.error(out.pointer, label,
               "output " + sig.format + " places its terrain's tiles on the globe, but elevation '" + a->id + "' (at " + a->pointer +
                   ") comes from source '" + src.id + "', which has no CRS (its file gives none and the source declares none)",
               "declare \"crs\" on source '" + src.id + "' (at " + src.pointer + ")");
    }
  }

  static std::string article(const std::string& noun) { return noun.find_first_of("aeiou") == 0 ? "an " : "a "; }

  // What the format cannot hold (OutputSignature::holds) and what it cannot be written without
  // (OutputSignature::needs), from the listed data's known kinds.
  void dataKinds(const OutputDecl& out, const OutputSignature& sig, const std::vector<std::optional<DataKind>>& kinds,
                 const std::string& itemBase, const std::string& dp, const std::string& label) {
    bool allKnown = !kinds.empty(), found = false;
    for (std::size_t k = 0; k < kinds.size(); ++k) {
      const std::optional<DataKind>& kind = kinds[k];
      if (!kind || *kind == DataKind::Any) {
        allKnown = false;
        continue;
      }
      found = found || *kind == sig.needs;
      if (sig.holds.empty() || std::find(sig.holds.begin(), sig.holds.end(), *kind) != sig.holds.end()) continue;
      std::string can;
      for (DataKind h : sig.holds) can += std::string(can.empty() ? "" : " or ") + toString(h);
      d_.error(itemBase.empty() ? dp : itemBase + "/" + std::to_string(k), label,
               "output " + sig.format + " holds " + can + "; '" + out.data[k] + "' is " + article(toString(*kind)) + toString(*kind),
               sig.needs == DataKind::Model ? "mesh it first with HeightMapToMesh and list that model" : "leave it out of \"data\"");
    }
    if (sig.maxData > 0 && out.data.size() > sig.maxData)
      d_.error(dp, label, "output " + sig.format + " writes " + std::to_string(sig.maxData) + " data, but \"data\" lists " +
                              std::to_string(out.data.size()), "write one output per data");
    if (sig.needs != DataKind::Any && allKnown && !found)
      d_.error(dp, label, "output " + sig.format + " needs " + std::string(sig.needs == DataKind::Model ? "a terrain model" : toString(sig.needs)) +
                              " in \"data\", and none of the listed data is one",
               sig.needs == DataKind::Model ? "list a model made by HeightMapToMesh" : "list one");
  }

  void outputs() {
    const auto& T = scene_keys::outputKeys();
    std::map<std::string, std::string> files;  // normalised file -> pointer of the output writing it
    const std::size_t end = s_.acquisitions.size() + s_.operations.size();
    for (const OutputDecl& out : s_.outputs) {
      const std::string& p = out.pointer;
      const std::string label = out.file.string();
      const OutputSignature* sig = nullptr;
      if (out.format.empty()) {
        d_.error(p, label, "output has no 'format'", "give one of: " + join(c_.outputNames(), ", "));
      } else if (!(sig = c_.findOutput(out.format))) {
        d_.error(keyPtr(p, T, "format"), label, "unknown output format '" + out.format + "'",
                 didYouMean(out.format, c_.outputNames()));
      }
      const std::string dp = keyPtr(p, T, "data");
      if (out.data.empty()) {
        bool wrongType = false;  // reported by the parser
        try {
          const Json& v = s_.json.at(Json::json_pointer(dp));
          wrongType = !(v.is_array() && v.empty());
        } catch (const std::exception&) {
        }
        if (!wrongType) d_.error(p, label, "output has no 'data'", "list the data ids to export in \"data\"");
      }
      const bool dataArray = [&] {
        try {
          return s_.json.at(Json::json_pointer(dp)).is_array();
        } catch (const std::exception&) {
          return false;
        }
      }();
      std::vector<std::optional<DataKind>> kinds;
      for (std::size_t k = 0; k < out.data.size(); ++k)
        kinds.push_back(ref(out.data[k], end, {}, dataArray ? dp + "/" + std::to_string(k) : dp, p, label));
      if (sig) dataKinds(out, *sig, kinds, dataArray ? dp : std::string(), dp, label);
      if (out.file.empty()) {
        d_.error(p, label, "output has no 'file'", "give the file to write, e.g. \"file\": \"theater.glb\"");
      } else if (const std::string why = outputPathProblem(out.file); !why.empty()) {
        d_.error(keyPtr(p, T, "file"), label, "output file '" + printable(out.file.string()) + "' " + why,
                 "give a path relative to the output folder (-o), without '..', e.g. \"tiles/tileset.json\"");
      } else if (auto [it, fresh] = files.emplace(out.file.lexically_normal().generic_string(), p); !fresh) {
        d_.error(keyPtr(p, T, "file"), label, "output file '" + label + "' is also written by the output at " + it->second,
                 "give each output its own file");
      } else if (sig && !sig->extensions.empty()) {
        const std::string ext = toLower(out.file.extension().string());
        bool ok = false;
        for (const auto& e : sig->extensions) ok = ok || toLower(e) == ext;
        if (!ok)
          d_.error(keyPtr(p, T, "file"), label,
                   "output file '" + label + "' " + (ext.empty() ? "has no extension" : "has extension '" + ext + "'") +
                       ", which format " + sig->format + " does not write",
                   "use one of: " + join(sig->extensions, ", "));
      }
      if (sig) {
        const std::string cp = keyPtr(p, T, "constraints");
        Diagnostics local;
        const Json given = validateOptions(out.constraints, sig->constraints, cp, "output " + sig->format, label, local);
        const bool valid = !local.hasErrors();
        d_.append(local);
        if (valid && sig->checkConstraints) sig->checkConstraints(Args(given), cp, label, d_);
        if (valid && sig->tilesTerrain && sig->tilesTerrain(Args(given))) requirePlacedTerrain(out, *sig, label);
        requireNeeded(out, *sig, dp, label);
      }
    }
  }

  const Scene& s_;
  const Catalog& c_;
  Diagnostics& d_;
  Prober probe_;
  std::map<std::string, Declared> data_;
  std::map<std::string, std::string> crsCache_;  // definition -> why it failed ("" = fine)
};

}  // namespace

void validateScene(const Scene& scene, const Catalog& catalog, Diagnostics& diags) {
  Diagnostics local;
  Validator(scene, catalog, local).run();
  local.setFile(scene.file.string());
  diags.append(local);
}

std::map<std::string, DataKind> inferDataKinds(const Scene& scene, const Catalog& catalog) {
  std::map<std::string, DataKind> out;
  Prober probe(scene, catalog);
  for (const auto& a : scene.acquisitions) {
    DataKind k = DataKind::Any;
    if (auto si = probe.sourceIndex(a.source)) k = probe.sourceKind(*si, nullptr, {});
    out.emplace(a.id, k);
  }
  for (const auto& o : scene.operations) {
    DataKind k = DataKind::Any;
    if (!o.operation.empty())
      if (const auto* sig = catalog.findOperation(o.operation)) k = sig->output;
    out.emplace(o.id, k);
  }
  return out;
}

}  // namespace tg
