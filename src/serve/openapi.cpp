// The OpenAPI 3.0 document of `theatergen serve` (serve/server.hpp), from the endpoint table.
#include <string>

#include "serve/endpoints.hpp"
#include "serve/server.hpp"

namespace tg::serve {

namespace {

Json numbers(int n) { return {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", n}, {"maxItems", n}}; }

Json schemaOf(const Param& p) {
  Json s;
  switch (p.type) {
    case ParamType::Point2: s = numbers(2); break;
    case ParamType::Point3: s = numbers(3); break;
    case ParamType::Points3: s = {{"type", "array"}, {"items", numbers(3)}}; break;
    case ParamType::Box: s = numbers(4); break;
    case ParamType::Number: s = {{"type", "number"}}; break;
    case ParamType::Bool: s = {{"type", "boolean"}}; break;
    case ParamType::Format: s = {{"type", "string"}, {"enum", {"json", "tiff", "glb"}}}; break;
    case ParamType::Surface: s = {{"type", "string"}, {"enum", {"top", "terrain"}}}; break;
    case ParamType::Text: s = {{"type", "string"}}; break;
  }
  if (!p.byDefault.is_null()) s["default"] = p.byDefault;
  s["description"] = p.description;
  return s;
}

Json ref(const std::string& name) { return {{"$ref", "#/components/schemas/" + name}}; }

// The answers' schemas (query/answers.hpp).
Json schemas() {
  const Json point = numbers(3);
  const Json common = {{"terrain", {{"type", "string"}, {"description", "elevation data id"}}},
                       {"crs", {{"type", "string"}}},
                       {"query", {{"type", "string"}}}};
  const Json curvature = {{"description", "false, or the refraction coefficient used"}, {"oneOf", {{{"type", "boolean"}}, {{"type", "number"}}}}};
  const Json attributes = {{"type", "object"}, {"description", "the feature's attributes (its property table row: e.g. name, height; OSM tags)"}};
  const Json feature = {{"type", "object"},
                        {"description", "what it is: the terrain, or a building or road of the model with its feature id (glTF _FEATURE_ID_0), mesh and attributes"},
                        {"properties",
                         {{"kind", {{"type", "string"}, {"enum", {"terrain", "building", "road"}}}},
                          {"id", {{"type", "integer"}}},
                          {"mesh", {{"type", "string"}}},
                          {"attributes", attributes}}}};
  const Json obstruction = {{"type", "object"},
                            {"description", "the first point where the line goes under the surface (absent when visible)"},
                            {"properties",
                             {{"point", point},
                              {"distance", {{"type", "number"}, {"description", "horizontal metres from 'from'"}}},
                              {"blocked_by", feature}}}};
  Json surfaceAt = feature;
  surfaceAt["description"] = "the surface under an end point: a building or road (the top surface) or the terrain, and its height";
  surfaceAt["properties"]["height"] = {{"type", "number"}, {"description", "metres"}};
  const Json aboveGround = {{"type", "object"},
                            {"description", "with above_ground: the surface the Z are above (top: the roof or road, else the terrain; or terrain) and what it is at each end"},
                            {"properties", {{"surface", {{"type", "string"}, {"enum", {"top", "terrain"}}}}, {"from", surfaceAt}, {"to", surfaceAt}}}};
  Json sight = {{"from", point}, {"to", point}, {"visible", {{"type", "boolean"}}}, {"length", {{"type", "number"}, {"description", "3D metres"}}},
                {"obstruction", obstruction}, {"above_ground", aboveGround}};
  Json height = common, los = common, batch = common, viewshed = common, distance = common;
  const Json input = {{"type", "object"}, {"description", "with crs: the points as given, in that CRS (the answer's own are the terrain's); heights: whether their Z were moved between vertical datums"}};
  const Json asked = {{"type", "object"},
                      {"description", "with crs: the answer's points (at, from, to, obstruction, path) back in that CRS; Z in its heights when it and the terrain's CRS both have a vertical datum (input.heights), else kept (the terrain's)"}};
  for (Json* j : {&height, &los, &viewshed, &distance}) (*j)["input"] = input;
  for (Json* j : {&height, &los, &viewshed, &distance}) (*j)["in_asked_crs"] = asked;
  const Json metres = {{"type", "number"}, {"description", "metres"}};
  const Json lengths = {{"length", metres}, {"horizontal", metres}, {"climb", metres}, {"descent", metres}};
  Json straight = lengths, shortest = lengths;
  straight["gaps"] = {{"type", "integer"}, {"description", "parts over NoData"}};
  straight["gap_length"] = metres;
  straight["steepest"] = {{"type", "number"}, {"description", "degrees: its steepest part"}};
  shortest["reachable"] = {{"type", "boolean"}};
  shortest["why"] = {{"type", "string"}, {"description", "when not reachable"}};
  for (const char* k : {"vertices", "searched_cells", "box_cells"}) shortest[k] = {{"type", "integer"}};
  distance["from"] = point;
  distance["to"] = point;
  distance["max_slope"] = {{"type", "number"}};
  height["at"] = numbers(2);
  height["height"] = {{"type", "number"}, {"nullable", true}, {"description", "metres; null over NoData (with 'why')"}};
  height["why"] = {{"type", "string"}};
  Json top = feature;
  top["description"] = "with a model: the highest surface at the point (a roof, a road, or the terrain) and what it is";
  top["properties"]["height"] = {{"type", "number"}, {"nullable", true}, {"description", "metres"}};
  height["top"] = top;
  height["landcover"] = {{"type", "object"},
                         {"description", "with serve --landcover: the land cover at the point: value (0 = none), class and the class table's properties"}};
  Json features = common;
  features["at"] = numbers(2);
  features["box"] = numbers(4);
  features["model"] = {{"type", "string"}, {"description", "the model's data id"}};
  features["count"] = {{"type", "integer"}, {"description", "how many features meet the point or box"}};
  features["truncated"] = {{"type", "boolean"}, {"description", "true when count is over the cap and only the first cap are listed"}};
  features["cap"] = {{"type", "integer"}};
  features["features"] = {{"type", "array"}, {"items", feature}};
  los.update(sight);
  los["curvature"] = curvature;
  batch["count"] = {{"type", "integer"}};
  batch["curvature"] = curvature;
  batch["results"] = {{"type", "array"}, {"items", {{"type", "object"}, {"properties", sight}}}};
  viewshed["at"] = numbers(2);
  for (const char* k : {"radius", "observer_height", "target_height"}) viewshed[k] = {{"type", "number"}};
  viewshed["curvature"] = curvature;
  viewshed["above"] = {{"type", "string"}, {"enum", {"top", "terrain"}}, {"description", "the surface the observer and target heights are above"}};
  viewshed["eye"] = {{"type", "array"}, {"items", {{"type", "number"}}}, {"description", "the observer's eye: X, Y and its height (the surface's plus observer_height)"}};
  viewshed["model"] = {{"type", "string"}, {"description", "with buildings and roads: the model whose triangles block the lines"}};
  viewshed["roof_cells"] = {{"type", "integer"}, {"description", "with above top: the cells whose target is on a roof or road (its height plus target_height)"}};
  viewshed["visible_cells"] = {{"type", "integer"}};
  viewshed["tested_cells"] = {{"type", "integer"}};
  viewshed["geotiff_base64"] = {{"type", "string"}, {"format", "byte"}, {"description", "one-band GeoTIFF on the terrain's grid: 255 visible, 0 not"}};
  viewshed["observer"] = point;
  viewshed["observer"]["description"] = "the observer's eye: at, the surface height there plus observer_height";
  viewshed["overlay_glb_base64"] = {{"type", "string"}, {"format", "byte"}, {"description", "with overlay: the draped overlay GLB (docs/queries.md)"}};
  viewshed["overlay"] = {{"type", "object"},
                         {"description", "with overlay: its frame (crs, origin), lift, cells [columns, rows] from first_cell [column, row] of the terrain's grid, "
                                         "stride, visible_cells, hidden_cells, vertices, triangles"}};
  const auto object = [](const Json& props) { return Json{{"type", "object"}, {"properties", props}}; };
  distance["straight"] = object(straight);
  distance["shortest"] = object(shortest);
  distance["obstacles"] = object({{"model", {{"type", "string"}, {"nullable", true}, {"description", "the model whose buildings and water fill the mask; null: terrain only"}}},
                                  {"mask", {{"type", "boolean"}, {"description", "whether the shortest path had an obstacle mask"}}},
                                  {"building_cells", {{"type", "integer"}, {"description", "cells of the search box under a building, closed to the path"}}},
                                  {"water_cells", {{"type", "integer"}, {"description", "cells of the search box over water (lakes, rivers), closed to the path"}}}});
  distance["path"] = {{"type", "object"}, {"description", "GeoJSON Feature: the shortest path's LineString of [x, y, z] in the terrain's CRS (absent when not reachable)"}};
  return {{"height", object(height)},
          {"los", object(los)},
          {"los_batch", object(batch)},
          {"viewshed", object(viewshed)},
          {"distance", object(distance)},
          {"features", object(features)},
          {"Error", object({{"error", {{"type", "string"}, {"description", "what is wrong"}}}, {"hint", {{"type", "string"}, {"description", "what would be right"}}}})}};
}

Json responses(const Endpoint& e) {
  Json ok = {{"description", "the answer"}, {"content", {{"application/json", {{"schema", ref(e.kind)}}}}}};
  if (e.kind == "viewshed") {
    ok["content"]["image/tiff"] = {{"schema", {{"type", "string"}, {"format", "binary"}}}};
    ok["content"]["model/gltf-binary"] = {{"schema", {{"type", "string"}, {"format", "binary"}}}};
  }
  const Json error = {{"content", {{"application/json", {{"schema", ref("Error")}}}}}};
  Json bad = error, missing = error;
  bad["description"] = "a bad request: invalid JSON, an unknown parameter, a missing or non-finite coordinate, a point outside the terrain, a request over a limit";
  missing["description"] = "no such path";
  return {{"200", ok}, {"400", bad}, {"404", missing}};
}

Json operation(const Endpoint& e, bool post) {
  Json op = {{"summary", e.summary}, {"operationId", std::string(post ? "post" : "get") + "_" + e.kind}, {"responses", responses(e)}};
  if (post) {
    Json props = Json::object(), required = Json::array();
    for (const auto& p : e.params) {
      props[p.name] = schemaOf(p);
      if (p.required) required.push_back(p.name);
    }
    const Json schema = {{"type", "object"}, {"additionalProperties", false}, {"properties", props}, {"required", required}};
    op["requestBody"] = {{"required", true}, {"content", {{"application/json", {{"schema", schema}}}}}};
    return op;
  }
  Json params = Json::array();
  for (const auto& p : e.params) {
    Json s = schemaOf(p);
    Json q = {{"name", p.name}, {"in", "query"}, {"required", p.required}, {"description", p.description}, {"schema", s}};
    if (s["type"] == "array") q["style"] = "form", q["explode"] = false;  // at=X,Y
    params.push_back(q);
  }
  op["parameters"] = params;
  return op;
}

}  // namespace

Json openApi(const ServeOptions& o) {
  Json paths = Json::object();
  for (const auto& e : endpoints()) {
    Json item = Json::object();
    if (e.get) item["get"] = operation(e, false);
    item["post"] = operation(e, true);
    paths[e.path] = item;
  }
  const Json text = {{"200", {{"description", "the document"}, {"content", {{"application/json", {{"schema", {{"type", "object"}}}}}}}}}};
  paths["/openapi.json"] = {{"get", {{"summary", "This document"}, {"operationId", "openapi"}, {"responses", text}}}};
  paths["/files/{path}"] = {
      {"get",
       {{"summary", "A file of the built output folder (tiles, tileset.json, GLB), with CORS"},
        {"operationId", "files"},
        {"parameters", {{{"name", "path"}, {"in", "path"}, {"required", true}, {"schema", {{"type", "string"}}}}}},
        {"responses",
         {{"200", {{"description", "the file"}}},
          {"403", {{"description", "outside the folder (\"..\", a symbolic link out of it) or not a regular file"}}},
          {"404", {{"description", "no such file"}}}}}}}};
  const std::string limits = "Limits: bodies up to " + std::to_string(o.maxBody) + " bytes; at most " + std::to_string(o.limits.maxBatch) +
                             " lines per batch; viewsheds of at most " + std::to_string(static_cast<long long>(o.limits.maxViewshedCells)) + " cells; " +
                             std::to_string(o.threads) + " requests at once; " + std::to_string(o.keepAliveRequests) + " requests per kept-alive connection.";
  return {{"openapi", "3.0.3"},
          {"info",
           {{"title", "theatergen serve"},
            {"version", "1"},
            {"description", "Simulation queries over a theater's full-resolution terrain and its buildings and roads (docs/queries.md). Coordinates are the terrain's CRS, metres. " + limits}}},
          {"servers", {{{"url", "/"}}}},
          {"paths", paths},
          {"components", {{"schemas", schemas()}}}};
}

}  // namespace tg::serve
