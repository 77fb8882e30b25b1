// Decisions in the language (paper section 5, perspectives: "conditional branching structures
// ... letting the implementation take decisions based on formula or metadata", "choosing
// automatically the best of two sources under an objective criterion"): the quality measures
// of evaluated data, the choice of a `choose` block and the conditions of "when".
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/hash.hpp"
#include "core/strings.hpp"
#include "graph/node_cache.hpp"
#include "graph/graph.hpp"
#include "graph/quality.hpp"
#include "scene/expr.hpp"

namespace tg {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const SourceDecl* sourceOf(const Scene& scene, const AcquisitionDecl& a) {
  for (const auto& s : scene.sources)
    if (s.id == a.source) return &s;
  return nullptr;
}

std::string number(double v) {
  if (std::isnan(v)) return "unknown";
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}

// "quality(Dem).nodata_share = 0.12, detail = \"low\"": the values a condition looked at.
void describe(const Expr& e, Evaluator& eval, const std::map<std::string, std::string>& vars, std::vector<std::string>& out) {
  if (e->kind == ExprNode::Kind::Measure) {
    out.push_back("quality(" + e->data + ")." + e->measure + " = " + number(eval.measure(e->data, e->measure)));
  } else if (e->kind == ExprNode::Kind::Variable) {
    const auto it = vars.find(e->text);
    out.push_back(e->text + " = " + (it == vars.end() ? std::string("?") : "\"" + it->second + "\""));
  }
  for (const auto& a : e->args) describe(a, eval, vars, out);
}

}  // namespace

std::vector<std::string> Evaluator::trustedIds() const {
  std::vector<std::string> out;
  for (const auto& n : graph_.nodes()) {
    if (n.origin != DataNode::Origin::Acquisition || !n.acquisition) continue;
    const SourceDecl* s = sourceOf(graph_.scene(), *n.acquisition);
    if (n.acquisition->trusted || (s && s->trusted)) out.push_back(n.id);
  }
  return out;
}

namespace {

// The PROJ operation an acquisition's reprojection goes through (nullopt when it does not
// reproject): the most accurate one PROJ knows over its bbox.
std::optional<OperationInfo> reprojection(const DataNode& n, const Scene& scene, const std::function<std::string(const SourceDecl&)>& sourceCrs) {
  if (n.origin != DataNode::Origin::Acquisition || !n.acquisition || n.acquisition->crs.empty()) return std::nullopt;
  const SourceDecl* s = sourceOf(scene, *n.acquisition);
  if (!s) return std::nullopt;
  std::string from = sourceCrs ? sourceCrs(*s) : std::string();
  if (from.empty()) from = !s->overrideCrs.empty() ? s->overrideCrs : s->crs;
  OperationInfo unknown;
  unknown.name = "unknown (the source's CRS is not known)";
  if (from.empty()) return unknown;
  try {
    const Crs src = Crs::fromUser(from), dst = Crs::fromUser(n.acquisition->crs);
    if (src.equivalentTo(dst)) return std::nullopt;
    Extent area;
    if (n.acquisition->bbox) {
      const auto& b = *n.acquisition->bbox;
      Extent e;
      e.expand(b[0], b[1]);
      e.expand(b[2], b[3]);
      area = Transformer(dst, src).transformExtent(e);
    }
    return Transformer::best(src, dst, false, area).operation();
  } catch (const std::exception& e) {
    unknown.name = std::string("unknown (") + e.what() + ")";
    return unknown;
  }
}

}  // namespace

const Json& Evaluator::quality(const std::string& id) {
  if (auto it = quality_.find(id); it != quality_.end()) return it->second;
  const DataNode* node = graph_.find(id);
  if (!node) throw Error("data '" + id + "' is not declared", "name a data id of Populate or Build");
  if (std::find(measuring_.begin(), measuring_.end(), id) != measuring_.end()) return quality_[id] = nullptr;
  measuring_.push_back(id);
  struct Pop {
    std::vector<std::string>& v;
    ~Pop() { v.pop_back(); }
  } pop{measuring_};
  QualityInputs in;
  in.bbox = node->bbox;
  in.bboxCrs = node->bboxCrs;
  in.reprojection = reprojection(*node, graph_.scene(), sourceCrs_);
  if (!in.reprojection && node->origin != DataNode::Origin::Acquisition) {
    // Computed data: the worst reprojection among the acquisitions it is made from.
    for (const auto& a : graph_.ancestors(id)) {
      const DataNode* an = graph_.find(a);
      if (!an) continue;
      auto r = reprojection(*an, graph_.scene(), sourceCrs_);
      if (!r) continue;
      const bool worse = !in.reprojection || r->ballpark || r->accuracy < 0 ||
                         (!in.reprojection->ballpark && in.reprojection->accuracy >= 0 && r->accuracy > in.reprojection->accuracy);
      if (worse) in.reprojection = r;
    }
  }
  for (const auto& n : graph_.nodes()) {
      if (std::find(n.parents.begin(), n.parents.end(), id) == n.parents.end() || !n.args.is_object()) continue;
      for (const auto& [k, v] : n.args.items()) {
        const auto endsWith = [&k](const std::string& e) { return k.size() >= e.size() && k.compare(k.size() - e.size(), e.size(), e) == 0; };
        if (!v.is_string() || !(endsWith("attribute") || endsWith("_attributes"))) continue;
        for (const std::string& a : splitList(v.get<std::string>()))  // "_attributes": a list (addLandCover's class_attributes)
          if (std::find(in.usedAttributes.begin(), in.usedAttributes.end(), a) == in.usedAttributes.end())
            in.usedAttributes.push_back(a);
      }
  }
  // The measures stored with the node's cache entry, when nothing they depend on changed.
  std::string qualityKey;
  if (nodeCache_) {
    Hasher h;
    h.add("theatergen-quality-v1").add(nodeCache_->key(id)).add(Json(in.usedAttributes).dump());
    for (const auto& t : trustedIds())
      if (t != id) h.add(t).add(nodeCache_->key(t));
    qualityKey = h.hex();
    if (!evaluated(id))
      if (auto stored = nodeCache_->loadQuality(qualityKey)) {
        addRepairs(id, *stored);
        return quality_[id] = std::move(*stored);
      }
  }
  const DataValue value = get(id);
  if (kindOf(value) == DataKind::Elevation)
    for (const auto& t : trustedIds()) {
      if (t == id) continue;
      const DataValue tv = get(t);
      if (const auto* r = std::get_if<std::shared_ptr<const ElevationRaster>>(&tv)) in.trusted.emplace_back(t, *r);
    }
  if (kindOf(value) != DataKind::Features) in.usedAttributes.clear();
  Json q = measureQuality(value, in);
  if (nodeCache_) {
    try {
      nodeCache_->storeQuality(qualityKey, q);
    } catch (const std::exception& e) {
      diags_.warning(node->pointer, id, std::string("could not store the quality of '") + id + "' in the build cache: " + e.what());
    }
  }
  addRepairs(id, q);
  return quality_[id] = std::move(q);
}

namespace {
std::string repairsKey(const std::string& nodeKey) { return Hasher().add("theatergen-repairs-v1").add(nodeKey).hex(); }
}  // namespace

void Evaluator::noteRepaired(const std::string& features, const std::string& by, std::size_t n) {
  repairsBy_[by][features] = n;
  if (nodeCache_) {
    try {
      nodeCache_->storeQuality(repairsKey(nodeCache_->key(by)), Json(repairsBy_[by]));
    } catch (const std::exception& e) {
      diags_.warning({}, by, std::string("could not store the repairs of '") + by + "' in the build cache: " + e.what());
    }
  }
  if (auto it = quality_.find(features); it != quality_.end() && it->second.is_object()) addRepairs(features, it->second);
}

// "repaired" and "repaired_by" of feature set `features`: what the operations made from it
// repaired, from this build or the build cache.
void Evaluator::addRepairs(const std::string& features, Json& q) {
  if (!q.is_object() || q.value("kind", std::string()) != "features") return;
  std::size_t total = 0;
  Json by = Json::object();
  for (const auto& n : graph_.nodes()) {
    if (n.origin != DataNode::Origin::Operation || std::find(n.parents.begin(), n.parents.end(), features) == n.parents.end()) continue;
    std::optional<std::size_t> count;
    if (auto it = repairsBy_.find(n.id); it != repairsBy_.end()) {
      if (auto f = it->second.find(features); f != it->second.end()) count = f->second;
    } else if (nodeCache_) {
      if (auto stored = nodeCache_->loadQuality(repairsKey(nodeCache_->key(n.id))); stored && stored->contains(features))
        count = (*stored)[features].get<std::size_t>();
    }
    if (!count) continue;
    total += *count;
    by[n.id] = *count;
  }
  q["repaired"] = total;
  q["repaired_by"] = by;
}

double Evaluator::measure(const std::string& id, const std::string& m) { return qualityValue(quality(id), m); }

const Evaluator::Decision* Evaluator::decision(const std::string& id) {
  if (auto it = decisions_.find(id); it != decisions_.end()) return &it->second;
  const DataNode* node = graph_.find(id);
  if (!node || node->origin != DataNode::Origin::Operation) return nullptr;
  const OperationDef* def = ops_.find(node->operation);
  if (!def || def->signature.criterionArg.empty()) return nullptr;
  Decision d;
  d.criterion = node->args.value(def->signature.criterionArg, std::string());
  d.goal = node->args.value("goal", std::string("minimise"));
  const bool maximise = d.goal == "maximise" || d.goal == "maximize";
  std::string err;
  std::size_t pos = 0;
  const Expr e = parseExpr(d.criterion, &err, &pos);
  if (!e)
    throw Error(Diagnostic{Severity::Error, {}, node->pointer + "/args/" + def->signature.criterionArg, id,
                           "criterion syntax error at column " + std::to_string(pos + 1) + ": " + err, {}});
  ExprEnv env;
  env.variable = [this](const std::string& name) -> std::optional<std::string> {
    const auto& vars = graph_.scene().variables;
    const auto it = vars.find(name);
    if (it == vars.end()) return std::nullopt;
    return it->second;
  };
  env.quality = [this](const std::string& data, const std::string& m) { return measure(data, m); };
  double best = kNaN;
  for (const auto& c : node->inputs) {
    if (skipped(c)) continue;
    env.candidate = c;
    const ExprValue v = evaluateExpr(e, env);
    const double x = v.type == ExprType::Number ? v.number : kNaN;
    d.values.emplace_back(c, x);
    const bool better = d.chosen.empty() || (!std::isnan(x) && (std::isnan(best) || (maximise ? x > best : x < best)));
    if (better) {
      d.chosen = c;
      best = x;
    }
  }
  return &(decisions_[id] = std::move(d));
}

bool Evaluator::condition(const std::string& when, const std::string& pointer, const std::string& id, std::string* why) {
  if (when.empty()) return true;
  std::string err;
  std::size_t pos = 0;
  const Expr e = parseExpr(when, &err, &pos);
  if (!e) throw Error(Diagnostic{Severity::Error, {}, pointer, id, "condition syntax error at column " + std::to_string(pos + 1) + ": " + err, {}});
  const auto& vars = graph_.scene().variables;
  ExprEnv env;
  env.variable = [&vars](const std::string& name) -> std::optional<std::string> {
    const auto it = vars.find(name);
    if (it == vars.end()) return std::nullopt;
    return it->second;
  };
  env.quality = [this](const std::string& data, const std::string& m) { return measure(data, m); };
  const bool holds = evaluateExpr(e, env).flag;
  if (!holds && why) {
    std::vector<std::string> values;
    describe(e, *this, vars, values);
    *why = "its condition \"" + when + "\" is false" + (values.empty() ? std::string() : " (" + join(values, ", ") + ")");
  }
  return holds;
}

std::optional<std::string> Evaluator::skipped(const std::string& id) {
  if (auto it = skipped_.find(id); it != skipped_.end()) return it->second;
  const DataNode* node = graph_.find(id);
  if (!node) return std::nullopt;
  skipped_[id] = std::nullopt;  // a cycle is no skip (check refuses cycles)
  std::optional<std::string> why;
  if (node->declaration && !node->declaration->when.empty()) {
    std::string reason;
    if (!condition(node->declaration->when, node->pointer + "/when", id, &reason)) why = reason;
  }
  const OperationDef* def = node->origin == DataNode::Origin::Operation ? ops_.find(node->operation) : nullptr;
  if (!why && def && !def->signature.criterionArg.empty()) {
    if (std::all_of(node->inputs.begin(), node->inputs.end(), [this](const std::string& c) { return skipped(c).has_value(); }))
      why = "every candidate is skipped";
  } else if (!why) {
    for (const auto& p : node->parents)
      if (skipped(p)) {
        why = "it is made from '" + p + "', which is skipped";
        break;
      }
  }
  return skipped_[id] = why;
}

}  // namespace tg
