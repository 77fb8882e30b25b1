// Parsing of descriptions: the language of paper section 3.1 (D = S+ A [A ∪ O]* E+) written in
// JSON (section 4.1, Listing 1). See docs/language.md for the reference.
#include "scene/parse.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include "core/strings.hpp"
#include "scene/keys.hpp"

namespace tg {

namespace {

using scene_keys::Key;

std::string jsonTypeName(const Json& v) {
  if (v.is_boolean()) return "a boolean";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_array()) return "an array";
  if (v.is_object()) return "an object";
  return "null";
}

// ---------------------------------------------------------------------------------------------
// Syntax: nlohmann parsing plus duplicate-key detection (nlohmann keeps the last one silently).

struct Frame {
  bool array = false;
  std::size_t index = 0;
  std::string key;
  std::set<std::string> keys;
};

std::string framesPointer(const std::vector<Frame>& frames) {
  std::string p;
  for (const auto& f : frames) p += "/" + (f.array ? std::to_string(f.index) : pointerSegment(f.key));
  return p;
}

// The deepest nesting of objects and arrays a description may have (THEATERGEN_MAX_NESTING,
// default 256): checked while parsing, before anything recursive (variable substitution,
// validation) walks the document; about 30,000 levels used to overflow the stack.
std::size_t maxNesting() {
  static const std::size_t n = [] {
    if (const char* env = std::getenv("THEATERGEN_MAX_NESTING")) {
      char* end = nullptr;
      const unsigned long long v = std::strtoull(env, &end, 10);
      if (end != env && *end == '\0' && v > 0) return static_cast<std::size_t>(std::min<unsigned long long>(v, 100000));
    }
    return std::size_t{256};
  }();
  return n;
}

struct TooDeep {
  std::string pointer;
};

std::optional<Json> parseJson(const std::string& text, Diagnostics& diags) {
  std::vector<Frame> frames;
  auto advance = [&frames] {
    if (!frames.empty() && frames.back().array) ++frames.back().index;
  };
  auto open = [&frames](bool array) {
    if (frames.size() >= maxNesting()) throw TooDeep{framesPointer(frames)};  // the parser stops here: nothing deeper is built
    frames.push_back({array, 0, {}, {}});
  };
  Json::parser_callback_t cb = [&](int /*depth*/, Json::parse_event_t ev, Json& parsed) {
    switch (ev) {
      case Json::parse_event_t::object_start: open(false); break;
      case Json::parse_event_t::array_start: open(true); break;
      case Json::parse_event_t::object_end:
      case Json::parse_event_t::array_end:
        if (!frames.empty()) frames.pop_back();
        advance();
        break;
      case Json::parse_event_t::key:
        if (!frames.empty() && parsed.is_string()) {
          Frame& f = frames.back();
          f.key = parsed.get<std::string>();
          if (!f.keys.insert(f.key).second)
            diags.error(framesPointer(frames), {}, "key '" + f.key + "' appears twice in the same object",
                        "keep one: JSON keeps only the last value");
        }
        break;
      case Json::parse_event_t::value: advance(); break;
    }
    return true;
  };
  try {
    return Json::parse(text, cb, /*allow_exceptions=*/true, /*ignore_comments=*/true);
  } catch (const TooDeep& e) {
    diags.error(e.pointer.empty() ? "/" : e.pointer, {},
                "objects and arrays nest deeper than " + std::to_string(maxNesting()) + " levels here",
                "flatten the description (a deeper nesting is never needed), or raise the limit with THEATERGEN_MAX_NESTING");
    return std::nullopt;
  } catch (const Json::parse_error& e) {
    // Line and column of the byte where parsing stopped (e.byte is 1-based).
    std::size_t line = 1, col = 1;
    const std::size_t end = std::min<std::size_t>(e.byte > 0 ? e.byte - 1 : 0, text.size());
    for (std::size_t i = 0; i < end; ++i) {
      if (text[i] == '\n') { ++line; col = 1; }
      else ++col;
    }
    std::string detail = e.what();
    if (const auto p = detail.find(": "); p != std::string::npos) detail = detail.substr(p + 2);
    diags.error({}, {}, "JSON syntax error at line " + std::to_string(line) + ", column " + std::to_string(col) +
                            ": " + detail,
                "check for a missing comma, quote or bracket at or just before that point");
    return std::nullopt;
  } catch (const Json::exception& e) {  // e.g. out_of_range: a number too large for a double
    std::string detail = e.what();
    if (const auto p = detail.find("] "); p != std::string::npos) detail = detail.substr(p + 2);
    diags.error({}, {}, "JSON error: " + detail, "numbers must fit in a double (about 1.8e308)");
    return std::nullopt;
  }
}

// ---------------------------------------------------------------------------------------------
// Variables: ${name} in string values.

class VariableResolver {
 public:
  VariableResolver(const Json* block, const VariableMap& overrides, Diagnostics& diags)
      : block_(block), overrides_(overrides), diags_(diags) {}

  // Returns the substituted string; reports problems at `pointer`.
  std::string substitute(const std::string& s, const std::string& pointer, const std::string& id) {
    std::string out;
    std::size_t i = 0;
    while (i < s.size()) {
      if (s.compare(i, 3, "$${") == 0) { out += "${"; i += 3; continue; }
      if (s.compare(i, 2, "${") != 0) { out += s[i++]; continue; }
      const std::size_t close = s.find('}', i + 2);
      if (close == std::string::npos) {
        diags_.error(pointer, id, "unterminated variable reference in '" + s + "'", "write ${name}, or $${ for a literal ${");
        out += s.substr(i);
        break;
      }
      const std::string name = s.substr(i + 2, close - i - 2);
      referenced_.insert(name);
      out += value(name, pointer, id);
      i = close + 1;
      if (out.size() > maxLength()) {
        diags_.error(pointer, id,
                     "variables expand this value to more than " + std::to_string(maxLength()) + " characters",
                     "a variable repeating others grows exponentially; raise the limit with THEATERGEN_MAX_VARIABLE_CHARS if "
                     "this is meant");
        return out.substr(0, maxLength());
      }
    }
    return out;
  }

  // The longest value a variable may expand to (THEATERGEN_MAX_VARIABLE_CHARS, default 65,536).
  static std::size_t maxLength() {
    static const std::size_t n = [] {
      if (const char* env = std::getenv("THEATERGEN_MAX_VARIABLE_CHARS")) {
        char* end = nullptr;
        const unsigned long long v = std::strtoull(env, &end, 10);
        if (end != env && *end == '\0' && v > 0) return static_cast<std::size_t>(v);
      }
      return std::size_t{65536};
    }();
    return n;
  }

  // The command-line variables (--var) nothing refers to.
  [[nodiscard]] std::vector<std::string> unusedOverrides() const {
    std::vector<std::string> out;
    for (const auto& [k, v] : overrides_)
      if (!referenced_.count(k)) out.push_back(k);
    return out;
  }

  // All variables resolved (for Scene::variables).
  std::map<std::string, std::string> resolved() { return resolved_; }

  std::vector<std::string> knownNames() const {
    std::vector<std::string> n;
    for (const auto& [k, v] : overrides_) n.push_back(k);
    if (block_ && block_->is_object())
      for (const auto& [k, v] : block_->items()) n.push_back(k);
    return n;
  }

  void resolveAllDeclared() {
    if (block_ && block_->is_object())
      for (const auto& [k, v] : block_->items()) value(k, "/Variables/" + pointerSegment(k), k);
    for (const auto& [k, v] : overrides_) value(k, {}, k);
  }

 private:
  static bool validName(const std::string& n) {
    if (n.empty() || !(std::isalpha(static_cast<unsigned char>(n[0])) || n[0] == '_')) return false;
    for (char c : n)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) return false;
    return true;
  }

  std::string value(const std::string& name, const std::string& pointer, const std::string& id) {
    if (auto it = resolved_.find(name); it != resolved_.end()) return it->second;
    if (!validName(name)) {
      diags_.error(pointer, id, "'${" + name + "}' is not a valid variable reference",
                   "variable names are letters, digits, '_', '-' and '.', starting with a letter or '_'");
      return {};
    }
    if (inProgress_.count(name)) {
      diags_.error(pointer, id, "variable '" + name + "' refers to itself", "break the cycle in \"Variables\"");
      return {};
    }
    std::optional<std::string> raw;
    std::string where = pointer;
    if (auto it = overrides_.find(name); it != overrides_.end()) {
      raw = it->second;
    } else if (const char* env = std::getenv(("THEATERGEN_VAR_" + name).c_str())) {
      raw = std::string(env);
    } else if (block_ && block_->is_object() && block_->contains(name)) {
      const Json& v = (*block_)[name];
      where = "/Variables/" + pointerSegment(name);
      if (v.is_string()) raw = v.get<std::string>();
      else if (v.is_number() || v.is_boolean()) raw = v.dump();
      else {
        diags_.error(where, name, "variable '" + name + "' must be a string, got " + jsonTypeName(v));
        raw = std::string{};
      }
    }
    if (!raw) {
      std::string hint = "define it in \"Variables\", pass --var " + name + "=VALUE or set THEATERGEN_VAR_" + name;
      const std::string near = closestMatch(name, knownNames());
      if (!near.empty()) hint = "did you mean '" + near + "'? or " + hint;
      diags_.error(pointer, id, "unknown variable '" + name + "'", hint);
      return {};
    }
    inProgress_.insert(name);
    std::string v = substitute(*raw, where, name);
    inProgress_.erase(name);
    resolved_[name] = v;
    return v;
  }

  const Json* block_;
  const VariableMap& overrides_;
  Diagnostics& diags_;
  std::map<std::string, std::string> resolved_;
  std::set<std::string> inProgress_;
  std::set<std::string> referenced_;  // names some ${...} refers to
};

void substituteAll(Json& v, const std::string& pointer, VariableResolver& vars) {
  if (v.is_string()) {
    const std::string s = v.get<std::string>();
    if (s.find("${") != std::string::npos) v = vars.substitute(s, pointer, {});
  } else if (v.is_array()) {
    for (std::size_t i = 0; i < v.size(); ++i) substituteAll(v[i], pointer + "/" + std::to_string(i), vars);
  } else if (v.is_object()) {
    for (auto& [k, e] : v.items()) substituteAll(e, pointer + "/" + pointerSegment(k), vars);
  }
}

// ---------------------------------------------------------------------------------------------
// Blocks.

class Parser {
 public:
  Parser(Scene& scene, Diagnostics& diags) : scene_(scene), d_(diags) {}

  void document(const Json& doc) {
    if (!doc.is_object()) {
      d_.error("", {}, "a description must be a JSON object, got " + jsonTypeName(doc),
               "write { \"Sources\": [...], \"Populate\": [...], \"Build\": [...], \"Outputs\": [...] }");
      return;
    }
    std::vector<std::string> names = scene_keys::blockNames();
    for (const auto& [key, value] : doc.items()) {
      if (key == "$schema") continue;
      std::string block;
      for (const auto& n : names)
        if (n == key) block = n;
      const std::string ptr = "/" + pointerSegment(key);
      if (block.empty()) {
        for (const auto& n : names)
          if (iequals(n, key)) block = n;
        if (!block.empty()) {
          d_.error(ptr, {}, "block names are case-sensitive: '" + key + "' is not a block", "write '" + block + "'");
        } else {
          d_.error(ptr, {}, "unknown block '" + key + "'", didYouMean(key, names));
          continue;
        }
      }
      if (block == "Variables") {
        if (!value.is_object()) d_.error(ptr, {}, "\"Variables\" must be an object of name: value strings, got " + jsonTypeName(value));
        continue;
      }
      if (!value.is_array()) {
        d_.error(ptr, {}, "\"" + block + "\" must be an array of blocks, got " + jsonTypeName(value),
                 "wrap the block in [ ]");
        continue;
      }
      for (std::size_t i = 0; i < value.size(); ++i) {
        const std::string bp = ptr + "/" + std::to_string(i);
        const Json& b = value[i];
        if (!b.is_object()) {
          d_.error(bp, {}, "each entry of \"" + block + "\" must be an object, got " + jsonTypeName(b));
          continue;
        }
        if (block == "Sources") source(b, bp);
        else if (block == "Populate") acquisition(b, bp);
        else if (block == "Build") operation(b, bp, {});
        else if (block == "Outputs") output(b, bp);
      }
    }
  }

 private:
  // Maps the keys of `obj` to canonical names; reports unknown and duplicated (via alias) keys.
  std::map<std::string, std::pair<std::string, const Json*>> keys(const Json& obj, const std::vector<Key>& table,
                                                                  const std::string& ptr, const std::string& id,
                                                                  const std::string& what) {
    std::map<std::string, std::pair<std::string, const Json*>> out;  // canonical -> (written key, value)
    std::vector<std::string> all;
    for (const auto& k : table) {
      all.push_back(k.name);
      all.insert(all.end(), k.aliases.begin(), k.aliases.end());
    }
    for (const auto& [key, value] : obj.items()) {
      std::string canon;
      for (const auto& k : table) {
        if (k.name == key) canon = k.name;
        for (const auto& a : k.aliases)
          if (a == key) canon = k.name;
      }
      const std::string kp = ptr + "/" + pointerSegment(key);
      if (canon.empty()) {
        d_.error(kp, id, "unknown key '" + key + "' in " + what, didYouMean(key, all));
        continue;
      }
      if (out.count(canon)) {
        d_.error(kp, id, "'" + key + "' and '" + out[canon].first + "' are the same key in " + what, "keep one");
        continue;
      }
      out[canon] = {key, &value};
    }
    return out;
  }

  using KeyMap = std::map<std::string, std::pair<std::string, const Json*>>;

  static std::string idOf(const Json& obj, const std::vector<Key>& table) {
    for (const auto& sp : scene_keys::spellings(table, "id"))
      if (obj.contains(sp) && obj[sp].is_string()) return obj[sp].get<std::string>();
    return {};
  }

  std::string str(const KeyMap& k, const std::string& name, const std::string& ptr, const std::string& id) {
    auto it = k.find(name);
    if (it == k.end()) return {};
    const Json& v = *it->second.second;
    if (!v.is_string()) {
      d_.error(ptr + "/" + pointerSegment(it->second.first), id,
               "'" + it->second.first + "' must be a string, got " + jsonTypeName(v));
      return {};
    }
    return v.get<std::string>();
  }

  std::vector<std::string> ids(const KeyMap& k, const std::string& name, const std::string& ptr, const std::string& id) {
    auto it = k.find(name);
    if (it == k.end()) return {};
    const Json& v = *it->second.second;
    const std::string kp = ptr + "/" + pointerSegment(it->second.first);
    if (v.is_string()) return {v.get<std::string>()};
    std::vector<std::string> out;
    if (v.is_array()) {
      for (std::size_t i = 0; i < v.size(); ++i) {
        if (v[i].is_string()) out.push_back(v[i].get<std::string>());
        else d_.error(kp + "/" + std::to_string(i), id, "data ids must be strings, got " + jsonTypeName(v[i]));
      }
      return out;
    }
    d_.error(kp, id, "'" + it->second.first + "' must be a data id or an array of data ids, got " + jsonTypeName(v));
    return out;
  }

  bool flag(const KeyMap& k, const std::string& name, const std::string& ptr, const std::string& id) {
    auto it = k.find(name);
    if (it == k.end() || it->second.second->is_null()) return false;
    const Json& v = *it->second.second;
    if (!v.is_boolean()) {
      d_.error(ptr + "/" + pointerSegment(it->second.first), id, "'" + it->second.first + "' must be true or false, got " + jsonTypeName(v));
      return false;
    }
    return v.get<bool>();
  }

  Json object(const KeyMap& k, const std::string& name, const std::string& ptr, const std::string& id) {
    auto it = k.find(name);
    if (it == k.end() || it->second.second->is_null()) return Json::object();
    const Json& v = *it->second.second;
    if (!v.is_object()) {
      d_.error(ptr + "/" + pointerSegment(it->second.first), id,
               "'" + it->second.first + "' must be an object { \"name\": value }, got " + jsonTypeName(v));
      return Json::object();
    }
    return v;
  }

  std::filesystem::path resolve(const std::string& p) const {
    if (p.empty()) return {};
    const std::filesystem::path path(p);
    if (path.is_absolute()) return path.lexically_normal();
    return (scene_.baseDir / path).lexically_normal();
  }

  void source(const Json& b, const std::string& ptr) {
    const auto& table = scene_keys::sourceKeys();
    const std::string id = idOf(b, table);
    KeyMap k = keys(b, table, ptr, id, "a source");
    SourceDecl s;
    s.pointer = ptr;
    s.id = str(k, "id", ptr, id);
    const std::string type = str(k, "type", ptr, id);
    const std::string path = str(k, "path", ptr, id);
    s.format = str(k, "format", ptr, id);
    s.crs = str(k, "crs", ptr, id);
    s.overrideCrs = str(k, "override_crs", ptr, id);
    s.url = str(k, "url", ptr, id);
    s.protocol = str(k, "protocol", ptr, id);
    s.args = object(k, "args", ptr, id);
    s.trusted = flag(k, "trusted", ptr, id);
    const bool looksRemote = path.rfind("http://", 0) == 0 || path.rfind("https://", 0) == 0;
    if (type.empty()) {
      s.type = (!s.url.empty() || !s.protocol.empty() || looksRemote) ? SourceDecl::Type::Geoserver
                                                                       : SourceDecl::Type::Local;
    } else {
      bool known = false;
      for (const auto& n : scene_keys::localTypeNames())
        if (iequals(n, type)) { s.type = SourceDecl::Type::Local; known = true; }
      for (const auto& n : scene_keys::geoserverTypeNames())
        if (iequals(n, type)) { s.type = SourceDecl::Type::Geoserver; known = true; }
      if (!known) {
        std::vector<std::string> all = scene_keys::localTypeNames();
        all.insert(all.end(), scene_keys::geoserverTypeNames().begin(), scene_keys::geoserverTypeNames().end());
        d_.error(ptr + "/" + pointerSegment(k["type"].first), id, "unknown source type '" + type + "'",
                 didYouMean(type, all) + " (localAccess: a file; geoserver: an OGC web service)");
      }
    }
    // "address" (paper's a) is the path of a file or the URL of a geoserver.
    const bool viaAddress = k.count("path") && k["path"].first == "address";
    if (s.type == SourceDecl::Type::Geoserver) {
      if (viaAddress && s.url.empty()) s.url = path;
      else if (!path.empty())
        d_.error(ptr + "/" + pointerSegment(k["path"].first), id, "a geoserver source has no 'path'",
                 "give the service address in \"url\"");
      for (const auto& p : scene_keys::protocols())
        if (iequals(p, s.protocol)) s.protocol = p;
    } else {
      s.path = resolve(path);
      for (const char* key : {"url", "protocol"})
        if (k.count(key))
          d_.error(ptr + "/" + key, id, std::string("'") + key + "' only applies to geoserver sources",
                   "set \"type\": \"geoserver\", or give a local file in \"path\"");
    }
    scene_.sources.push_back(std::move(s));
  }

  void acquisition(const Json& b, const std::string& ptr) {
    const auto& table = scene_keys::acquisitionKeys();
    const std::string id = idOf(b, table);
    KeyMap k = keys(b, table, ptr, id, "an acquisition");
    AcquisitionDecl a;
    a.pointer = ptr;
    a.id = str(k, "id", ptr, id);
    a.source = str(k, "source", ptr, id);
    a.crs = str(k, "crs", ptr, id);
    a.args = object(k, "args", ptr, id);
    a.trusted = flag(k, "trusted", ptr, id);
    if (auto it = k.find("bbox"); it != k.end() && !it->second.second->is_null()) {
      const Json& v = *it->second.second;
      const std::string bp = ptr + "/" + it->second.first;
      bool ok = v.is_array() && v.size() == 4;
      std::array<double, 4> box{};
      for (std::size_t i = 0; ok && i < 4; ++i) {
        ok = v[i].is_number() && std::isfinite(v[i].get<double>());
        if (ok) box[i] = v[i].get<double>();
      }
      if (ok) a.bbox = box;
      else
        d_.error(bp, id, "bbox must be an array of 4 finite numbers, got " + v.dump(),
                 "write [xmin, ymin, xmax, ymax] in the acquisition's CRS");
    }
    scene_.acquisitions.push_back(std::move(a));
  }

  void operation(const Json& b, const std::string& ptr, const std::string& parent) {
    const auto& table = scene_keys::operationKeys();
    const std::string id = idOf(b, table);
    KeyMap k = keys(b, table, ptr, id, "a Build block");
    OperationDecl o;
    o.pointer = ptr;
    o.parent = parent;
    o.id = str(k, "id", ptr, id);
    o.operation = str(k, "operation", ptr, id);
    o.process = str(k, "process", ptr, id);
    if (!parent.empty()) o.inputs.push_back(parent);
    for (auto& in : ids(k, "input", ptr, id)) o.inputs.push_back(std::move(in));
    const std::string result = str(k, "result", ptr, id);
    o.result = result.empty() ? std::string{} : resolve(result).string();
    o.format = str(k, "format", ptr, id);
    o.args = object(k, "args", ptr, id);
    o.when = str(k, "when", ptr, id);
    const std::size_t self = scene_.operations.size();
    scene_.operations.push_back(std::move(o));
    if (auto it = k.find("then"); it != k.end()) {
      const Json& t = *it->second.second;
      const std::string tp = ptr + "/" + it->second.first;
      if (!t.is_array()) {
        d_.error(tp, id, "'then' must be an array of Build blocks, got " + jsonTypeName(t), "wrap the block in [ ]");
        return;
      }
      const std::string myId = scene_.operations[self].id;
      for (std::size_t i = 0; i < t.size(); ++i) {
        const std::string cp = tp + "/" + std::to_string(i);
        if (!t[i].is_object()) {
          d_.error(cp, id, "each entry of 'then' must be an object, got " + jsonTypeName(t[i]));
          continue;
        }
        operation(t[i], cp, myId);
      }
    }
  }

  void output(const Json& b, const std::string& ptr) {
    const auto& table = scene_keys::outputKeys();
    std::string label;
    for (const auto& sp : scene_keys::spellings(table, "file"))
      if (b.contains(sp) && b[sp].is_string()) label = b[sp].get<std::string>();
    KeyMap k = keys(b, table, ptr, label, "an output");
    OutputDecl o;
    o.pointer = ptr;
    o.format = str(k, "format", ptr, label);
    o.data = ids(k, "data", ptr, label);
    o.file = str(k, "file", ptr, label);
    o.constraints = object(k, "constraints", ptr, label);
    o.when = str(k, "when", ptr, label);
    scene_.outputs.push_back(std::move(o));
  }

  Scene& scene_;
  Diagnostics& d_;
};

}  // namespace

Scene parseScene(const std::string& text, const std::filesystem::path& file, Diagnostics& diags,
                 const VariableMap& overrides) {
  Scene scene;
  scene.file = file;
  std::error_code ec;
  if (!file.empty()) {
    const auto abs = std::filesystem::absolute(file, ec);
    scene.baseDir = (ec ? file : abs).parent_path().lexically_normal();
  } else {
    scene.baseDir = std::filesystem::current_path(ec);
  }
  Diagnostics local;
  if (auto doc = parseJson(text, local)) {
    Json& j = *doc;
    const Json* varBlock = j.is_object() && j.contains("Variables") ? &j["Variables"] : nullptr;
    VariableResolver vars(varBlock, overrides, local);
    if (j.is_object()) {
      for (auto& [k, v] : j.items())
        if (k != "Variables") substituteAll(v, "/" + pointerSegment(k), vars);
    }
    vars.resolveAllDeclared();
    for (const auto& name : vars.unusedOverrides())
      local.warning({}, name, "variable '" + name + "' given on the command line (--var) is not used by the description",
                    "check its spelling against the ${...} references of the description");
    scene.variables = vars.resolved();
    Parser(scene, local).document(j);
    scene.json = std::move(j);
  }
  local.setFile(file.string());
  diags.append(local);
  return scene;
}

Scene loadScene(const std::filesystem::path& file, Diagnostics& diags, const VariableMap& overrides) {
  std::error_code ec;
  const auto st = std::filesystem::status(file, ec);
  // Opening a FIFO blocks until a writer comes, a device may never end: only regular files, of
  // at most kMaxDescriptionBytes.
  constexpr std::uintmax_t kMaxDescriptionBytes = 64u << 20;
  if (std::filesystem::exists(st) && (!std::filesystem::is_regular_file(st) || std::filesystem::file_size(file, ec) > kMaxDescriptionBytes)) {
    Diagnostic d;
    d.file = file.string();
    d.message = std::filesystem::is_regular_file(st) ? "the description file is larger than 64 MiB"
                : std::filesystem::is_directory(st) ? "the description is a folder, not a file"
                                                    : "the description is a FIFO, socket or device, not a regular file";
    d.hint = "give the path of a JSON description (see docs/language.md)";
    diags.add(d);
    Scene s;
    s.file = file;
    return s;
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    Diagnostic d;
    d.file = file.string();
    d.message = std::filesystem::exists(file, ec) ? "cannot read the description file" : "description file not found";
    d.hint = "give the path of a JSON description (see docs/language.md)";
    diags.add(d);
    Scene s;
    s.file = file;
    return s;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return parseScene(ss.str(), file, diags, overrides);
}

}  // namespace tg
