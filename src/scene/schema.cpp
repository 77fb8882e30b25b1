#include "scene/schema.hpp"

#include <cctype>

#include "core/options.hpp"
#include "core/strings.hpp"
#include "scene/expr.hpp"
#include "scene/keys.hpp"

namespace tg {

namespace {

using scene_keys::Key;

// Properties for every key of `table` and its aliases, with the per-key schema from `typed`.
Json keyProperties(const std::vector<Key>& table, const std::map<std::string, Json>& typed) {
  Json props = Json::object();
  for (const auto& k : table) {
    Json p = typed.count(k.name) ? typed.at(k.name) : Json{{"type", "string"}};
    p["description"] = k.description;
    props[k.name] = p;
    for (const auto& a : k.aliases) {
      Json q = p;
      q["description"] = "alias of '" + k.name + "' (paper Listing 1): " + k.description;
      props[a] = q;
    }
  }
  return props;
}

// One of the spellings of `canonical` is present.
Json requireKey(const std::vector<Key>& table, const std::string& canonical) {
  const auto sp = scene_keys::spellings(table, canonical);
  if (sp.size() == 1) return Json{{"required", Json::array({canonical})}};
  Json any = Json::array();
  for (const auto& s : sp) any.push_back(Json{{"required", Json::array({s})}});
  return Json{{"anyOf", any}};
}

// A condition (scene/expr.hpp): a non-empty string, its grammar and measures in the description.
Json conditionSchema() {
  std::string measures;
  for (const auto& m : measureDefs()) {
    const std::string name = m.parameter ? m.name + ":<" + (m.parameterIsData ? "trusted id" : "name") + ">" : m.name;
    if (measures.find(" " + name + ",") == std::string::npos) measures += " " + name + ",";
  }
  measures.pop_back();
  return Json{{"type", "string"}, {"minLength", 1},
              {"$comment", "comparisons (< <= > >= == !=), and/or/not, + - * /, numbers, 'strings', variables, quality(ID).MEASURE; "
                           "measures:" + measures + " (docs/language.md, Conditions and choices)"}};
}

Json idList() {
  return Json{{"oneOf", Json::array({Json{{"type", "string"}},
                                     Json{{"type", "array"}, {"items", {{"type", "string"}}}, {"minItems", 1}}})}};
}

Json names(const std::string& name, const std::vector<std::string>& aliases) {
  Json a = Json::array({name});
  for (const auto& x : aliases) a.push_back(x);
  return a;
}

std::string extensionPattern(const std::vector<std::string>& exts) {
  std::string alt;
  for (const auto& e : exts) {
    if (!alt.empty()) alt += "|";
    for (char c : e) {
      if (std::isalpha(static_cast<unsigned char>(c))) {
        alt += "[";
        alt += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        alt += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
        alt += "]";
      } else if (std::isdigit(static_cast<unsigned char>(c))) {
        alt += c;
      } else {
        alt += "\\";
        alt += c;
      }
    }
  }
  return "(" + alt + ")$";
}

// optionsSchema() lists required options by canonical name only; accept their aliases too.
Json argsSchema(const std::vector<OptionSpec>& specs) {
  Json s = optionsSchema(specs);
  Json allOf = Json::array();
  Json required = Json::array();
  for (const auto& spec : specs) {
    if (!spec.required) continue;
    if (spec.aliases.empty()) {
      required.push_back(spec.name);
      continue;
    }
    Json any = Json::array({Json{{"required", Json::array({spec.name})}}});
    for (const auto& a : spec.aliases) any.push_back(Json{{"required", Json::array({a})}});
    allOf.push_back(Json{{"anyOf", any}});
  }
  s.erase("required");
  if (!required.empty()) s["required"] = required;
  if (!allOf.empty()) s["allOf"] = allOf;
  return s;
}

Json sourceSchema() {
  const auto& T = scene_keys::sourceKeys();
  Json protocolNames = Json::array();  // the validator accepts any case; the schema the usual two
  for (const auto& p : scene_keys::protocols()) protocolNames.push_back(p);
  for (const auto& p : scene_keys::protocols()) protocolNames.push_back(toLower(p));
  Json types = Json::array();
  for (const auto& n : scene_keys::localTypeNames()) types.push_back(n);
  for (const auto& n : scene_keys::geoserverTypeNames()) types.push_back(n);
  Json s = {{"type", "object"},
            {"properties", keyProperties(T, {{"type", Json{{"enum", types}}},
                                             {"protocol", Json{{"enum", protocolNames}}},
                                             {"args", Json{{"type", "object"}}},
                                             {"trusted", Json{{"type", "boolean"}}}})},
            {"additionalProperties", false},
            {"required", Json::array({"id"})}};
  Json geo = Json::array();
  for (const auto& n : scene_keys::geoserverTypeNames()) geo.push_back(n);
  s["allOf"] = Json::array({Json{
      {"if", {{"properties", {{"type", {{"enum", geo}}}}}, {"required", Json::array({"type"})}}},
      {"then", {{"required", Json::array({"protocol"})},
                {"anyOf", Json::array({Json{{"required", Json::array({"url"})}}, Json{{"required", Json::array({"address"})}}})}}},
      {"else", {{"anyOf", Json::array({Json{{"required", Json::array({"path"})}}, Json{{"required", Json::array({"address"})}},
                                       Json{{"required", Json::array({"url"})}}})}}}}});
  return s;
}

Json acquisitionSchema(const Catalog& c) {
  const auto& T = scene_keys::acquisitionKeys();
  Json args = argsSchema(c.acquisitionArgs);
  args.erase("additionalProperties");  // geoserver acquisitions pass extra args to the server
  Json s = {{"type", "object"},
            {"properties", keyProperties(T, {{"bbox", Json{{"type", "array"}, {"items", {{"type", "number"}}},
                                                           {"minItems", 4}, {"maxItems", 4}}},
                                             {"args", args},
                                             {"trusted", Json{{"type", "boolean"}}}})},
            {"additionalProperties", false},
            {"allOf", Json::array({requireKey(T, "source"), requireKey(T, "id")})}};
  return s;
}

Json operationSchema(const Catalog& c) {
  const auto& T = scene_keys::operationKeys();
  Json opNames = Json::array();
  for (const auto& n : c.operationNames()) opNames.push_back(n);
  Json s = {{"type", "object"},
            {"properties", keyProperties(T, {{"operation", Json{{"enum", opNames}}},
                                             {"input", idList()},
                                             {"args", Json{{"type", "object"}}},
                                             {"then", Json{{"type", "array"}, {"items", {{"$ref", "#/$defs/operation"}}}}},
                                             {"when", conditionSchema()}})},
            {"additionalProperties", false}};
  Json allOf = Json::array({requireKey(T, "id"),
                            Json{{"oneOf", Json::array({requireKey(T, "operation"), requireKey(T, "process")})}}});
  for (const auto& op : c.operations) {
    Json args = argsSchema(op.options);
    args["description"] = "arguments of " + op.name;
    allOf.push_back(Json{{"if", {{"properties", {{"operation", {{"enum", names(op.name, op.aliases)}}}}},
                                 {"required", Json::array({"operation"})}}},
                         {"then", {{"properties", {{"args", args}}}}}});
  }
  s["allOf"] = allOf;
  return s;
}

Json outputSchema(const Catalog& c) {
  const auto& T = scene_keys::outputKeys();
  Json formats = Json::array();
  for (const auto& n : c.outputNames()) formats.push_back(n);
  Json s = {{"type", "object"},
            {"properties", keyProperties(T, {{"format", Json{{"enum", formats}}},
                                             {"data", idList()},
                                             {"constraints", Json{{"type", "object"}}},
                                             {"when", conditionSchema()}})},
            {"additionalProperties", false}};
  Json allOf = Json::array({requireKey(T, "format"), requireKey(T, "data"), requireKey(T, "file")});
  for (const auto& o : c.outputs) {
    Json then = {{"properties", {{"constraints", argsSchema(o.constraints)}}}};
    if (!o.extensions.empty()) {
      const Json file = {{"type", "string"}, {"pattern", extensionPattern(o.extensions)}};
      for (const auto& sp : scene_keys::spellings(T, "file")) then["properties"][sp] = file;
    }
    allOf.push_back(Json{{"if", {{"properties", {{"format", {{"enum", names(o.format, o.aliases)}}}}},
                                 {"required", Json::array({"format"})}}},
                         {"then", then}});
  }
  s["allOf"] = allOf;
  return s;
}

}  // namespace

Json sceneSchema(const Catalog& catalog) {
  Json schema = {
      {"$schema", "https://json-schema.org/draft/2020-12/schema"},
      {"$id", "urn:theatergen:description"},
      {"title", "theatergen description"},
      {"description", "Sources, Populate (acquisitions), Build (operations) and Outputs: D = S+ A [A ∪ O]* E+. "
                      "See docs/language.md."},
      {"type", "object"},
      {"properties",
       {{"$schema", {{"type", "string"}}},
        {"Variables", {{"type", "object"},
                       {"description", "values for ${name} references in any string"},
                       {"additionalProperties", {{"type", Json::array({"string", "number", "boolean"})}}}}},
        {"Sources", {{"type", "array"}, {"minItems", 1}, {"items", {{"$ref", "#/$defs/source"}}},
                     {"description", "data sources (S blocks)"}}},
        {"Populate", {{"type", "array"}, {"minItems", 1}, {"items", {{"$ref", "#/$defs/acquisition"}}},
                      {"description", "acquisitions (A blocks)"}}},
        {"Build", {{"type", "array"}, {"items", {{"$ref", "#/$defs/operation"}}},
                   {"description", "operations (O blocks), in order"}}},
        {"Outputs", {{"type", "array"}, {"minItems", 1}, {"items", {{"$ref", "#/$defs/output"}}},
                     {"description", "exports (E blocks)"}}}}},
      {"required", Json::array({"Sources", "Populate", "Outputs"})},
      {"additionalProperties", false},
      {"$defs",
       {{"source", sourceSchema()},
        {"acquisition", acquisitionSchema(catalog)},
        {"operation", operationSchema(catalog)},
        {"output", outputSchema(catalog)}}}};
  return schema;
}

}  // namespace tg
