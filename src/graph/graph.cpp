#include "graph/graph.hpp"

#include <algorithm>
#include <deque>
#include <set>
#include <sstream>

#include "core/strings.hpp"

namespace tg {

namespace {
void addUnique(std::vector<std::string>& v, const std::string& s) {
  if (!s.empty() && std::find(v.begin(), v.end(), s) == v.end()) v.push_back(s);
}
void addUnique(std::vector<std::filesystem::path>& v, const std::filesystem::path& p) {
  if (!p.empty() && std::find(v.begin(), v.end(), p) == v.end()) v.push_back(p);
}
}  // namespace

DataGraph DataGraph::fromScene(const Scene& scene, const Catalog& catalog) {
  DataGraph g;
  g.scene_ = &scene;
  auto add = [&](DataNode n) {
    if (g.index_.count(n.id)) return;  // duplicates are reported by validation
    g.index_[n.id] = g.nodes_.size();
    g.nodes_.push_back(std::move(n));
  };
  for (const auto& a : scene.acquisitions) {
    DataNode n;
    n.id = a.id;
    n.origin = DataNode::Origin::Acquisition;
    n.operation = a.source;
    n.args = a.args;
    n.pointer = a.pointer;
    n.acquisition = &a;
    for (const auto& s : scene.sources)
      if (s.id == a.source) {
        if (s.type == SourceDecl::Type::Local) addUnique(n.sourceFiles, s.path);
        else addUnique(n.sourceFiles, std::filesystem::path(s.url));
      }
    if (a.bbox) {
      n.bbox = Extent{(*a.bbox)[0], (*a.bbox)[1], (*a.bbox)[2], (*a.bbox)[3]};
      n.bboxCrs = a.crs;
    }
    add(std::move(n));
  }
  for (const auto& o : scene.operations) {
    DataNode n;
    n.id = o.id;
    n.origin = o.external() ? DataNode::Origin::Process : DataNode::Origin::Operation;
    n.operation = o.external() ? o.process : o.operation;
    n.inputs = o.inputs;
    n.pointer = o.pointer;
    n.declaration = &o;
    n.parents = o.inputs;
    n.args = o.args;
    if (!o.external()) {
      if (const auto* sig = catalog.findOperation(o.operation)) {
        n.operation = sig->name;
        n.kind = sig->output;
        Diagnostics ignored;  // validation reported these already
        n.args = validateOptions(o.args, sig->options, o.pointer + "/args", "operation " + sig->name, o.id, ignored);
        for (const auto& spec : sig->options) {
          if (spec.type != OptionType::DataRef && spec.type != OptionType::DataRefList) continue;
          if (!n.args.contains(spec.name)) continue;
          const Json& v = n.args[spec.name];
          if (v.is_string()) addUnique(n.parents, v.get<std::string>());
          else if (v.is_array())
            for (const auto& e : v)
              if (e.is_string()) addUnique(n.parents, e.get<std::string>());
        }
      }
    }
    for (const auto& p : n.parents) {
      if (const DataNode* parent = g.find(p)) {
        for (const auto& f : parent->sourceFiles) addUnique(n.sourceFiles, f);
        if (!n.bbox && parent->bbox) {
          n.bbox = parent->bbox;
          n.bboxCrs = parent->bboxCrs;
        }
      }
    }
    add(std::move(n));
  }
  return g;
}

const DataNode* DataGraph::find(const std::string& id) const {
  const auto it = index_.find(id);
  return it == index_.end() ? nullptr : &nodes_[it->second];
}

std::vector<std::string> DataGraph::ancestors(const std::string& id) const {
  std::vector<std::string> out;
  std::set<std::string> seen{id};
  std::deque<std::string> queue{id};
  while (!queue.empty()) {
    const std::string cur = queue.front();
    queue.pop_front();
    if (const DataNode* n = find(cur))
      for (const auto& p : n->parents)
        if (seen.insert(p).second) {
          out.push_back(p);
          queue.push_back(p);
        }
  }
  return out;
}

std::optional<std::string> DataGraph::findInLineage(const std::string& id, DataKind kind) const {
  if (const DataNode* n = find(id); n && n->kind == kind) return id;
  for (const auto& a : ancestors(id))
    if (const DataNode* n = find(a); n && n->kind == kind) return a;
  return std::nullopt;
}

std::string madeBy(const DataNode& n) {
  switch (n.origin) {
    case DataNode::Origin::Acquisition: return "an acquisition from source '" + n.operation + "'";
    case DataNode::Origin::Process: return "the external process `" + n.operation + "`";
    case DataNode::Origin::Operation: return n.operation;
  }
  return {};
}

namespace {
std::string describe(const DataNode& n) {
  switch (n.origin) {
    case DataNode::Origin::Acquisition: return "acquired from " + n.operation;
    case DataNode::Origin::Operation: return n.operation;
    case DataNode::Origin::Process: return "process `" + n.operation + "`";
  }
  return {};
}
}  // namespace

std::string DataGraph::toText() const {
  std::ostringstream o;
  std::function<void(const std::string&, const std::string&, std::set<std::string>&)> walk =
      [&](const std::string& id, const std::string& indent, std::set<std::string>& path) {
        const DataNode* n = find(id);
        o << indent << id;
        if (!n) { o << "  (undeclared)\n"; return; }
        o << "  <- " << describe(*n);
        if (n->origin == DataNode::Origin::Acquisition && n->bbox) o << " bbox " << n->bbox->str();
        if (n->origin == DataNode::Origin::Acquisition && !n->sourceFiles.empty()) o << " [" << n->sourceFiles.front().string() << "]";
        o << "\n";
        if (!path.insert(id).second) return;
        for (const auto& p : n->parents) walk(p, indent + "    ", path);
        path.erase(id);
      };
  for (std::size_t i = 0; i < scene_->outputs.size(); ++i) {
    const auto& out = scene_->outputs[i];
    o << "output " << i << ": " << out.format << " -> " << out.file.string() << "\n";
    for (const auto& d : out.data) {
      std::set<std::string> path;
      walk(d, "    ", path);
    }
  }
  // Data nothing exports, so the user sees them too.
  std::set<std::string> used;
  for (const auto& out : scene_->outputs)
    for (const auto& d : out.data) {
      used.insert(d);
      for (const auto& a : ancestors(d)) used.insert(a);
    }
  bool header = false;
  for (const auto& n : nodes_)
    if (!used.count(n.id)) {
      if (!header) { o << "not exported (never computed):\n"; header = true; }
      o << "    " << n.id << "  <- " << describe(n) << "\n";
    }
  return o.str();
}

std::string DataGraph::toDot() const {
  auto q = [](const std::string& s) {
    std::string r = "\"";
    for (char c : s) {
      if (c == '"' || c == '\\') r += '\\';
      r += c;
    }
    return r + "\"";
  };
  std::ostringstream o;
  o << "digraph theater {\n  rankdir=LR;\n  node [fontname=\"Helvetica\"];\n";
  for (const auto& s : scene_->sources)
    o << "  " << q("source:" + s.id) << " [shape=cylinder, label=" << q(s.id + "\n" + (s.type == SourceDecl::Type::Local ? s.path.filename().string() : s.protocol)) << "];\n";
  for (const auto& n : nodes_) {
    const char* shape = n.origin == DataNode::Origin::Acquisition ? "box" : (n.origin == DataNode::Origin::Process ? "hexagon" : "ellipse");
    o << "  " << q(n.id) << " [shape=" << shape << ", label=" << q(n.id + "\n" + describe(n)) << "];\n";
    if (n.origin == DataNode::Origin::Acquisition) o << "  " << q("source:" + n.operation) << " -> " << q(n.id) << ";\n";
    for (const auto& p : n.parents) {
      const bool positional = std::find(n.inputs.begin(), n.inputs.end(), p) != n.inputs.end();
      o << "  " << q(p) << " -> " << q(n.id) << (positional ? "" : " [style=dashed, label=\"arg\"]") << ";\n";
    }
  }
  for (std::size_t i = 0; i < scene_->outputs.size(); ++i) {
    const auto& out = scene_->outputs[i];
    const std::string oid = "output:" + std::to_string(i);
    o << "  " << q(oid) << " [shape=note, label=" << q(out.format + "\n" + out.file.string()) << "];\n";
    for (const auto& d : out.data) o << "  " << q(d) << " -> " << q(oid) << ";\n";
  }
  o << "}\n";
  return o.str();
}

void OperationRegistry::add(OperationDef def) { defs_.push_back(std::move(def)); }

const OperationDef* OperationRegistry::find(const std::string& name) const {
  for (const auto& d : defs_) {
    if (d.signature.name == name) return &d;
    for (const auto& a : d.signature.aliases)
      if (a == name) return &d;
  }
  for (const auto& d : defs_) {
    if (iequals(d.signature.name, name)) return &d;
    for (const auto& a : d.signature.aliases)
      if (iequals(a, name)) return &d;
  }
  return nullptr;
}

std::vector<OperationSignature> OperationRegistry::signatures() const {
  std::vector<OperationSignature> out;
  for (const auto& d : defs_) out.push_back(d.signature);
  return out;
}

}  // namespace tg
