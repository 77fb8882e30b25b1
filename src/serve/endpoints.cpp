// The query endpoints and their parameters (serve/endpoints.hpp).
#include "serve/endpoints.hpp"

#include <cmath>
#include <cstdlib>
#include <set>

#include "core/diagnostics.hpp"
#include "core/strings.hpp"

namespace tg::serve {

namespace {

Param curvature() { return {"curvature", ParamType::Bool, false, "allow for the Earth's curvature and refraction", false}; }
Param refraction() { return {"refraction", ParamType::Number, false, "refraction coefficient 0..1 with curvature", 0.13}; }
Param crs() { return {"crs", ParamType::Text, false, "the CRS of the points (EPSG:4326 as longitude,latitude, a PROJ string); default: the terrain's; with heights (EPSG:4979, a compound CRS) their Z too", nullptr}; }
Param aboveGround() { return {"above_ground", ParamType::Bool, false, "read the Z of from and to as metres above the surface (the one 'above' names)", false}; }
Param above(const char* what) {
  return {"above", ParamType::Surface, false,
          std::string(what) + " above this surface: top (the roof or road at the point, the terrain elsewhere: the default with buildings and roads) or terrain", nullptr};
}

std::vector<std::string> names(const Endpoint& e) {
  std::vector<std::string> n;
  for (const auto& p : e.params) n.push_back(p.name);
  return n;
}

const Param& paramOf(const Endpoint& e, const std::string& key) {
  for (const auto& p : e.params)
    if (p.name == key) return p;
  throw Error("unknown parameter '" + key + "' of " + e.path, didYouMean(key, names(e)) + " (the parameters are listed at /openapi.json)");
}

double readNumber(const std::string& name, const std::string& text) {
  char* end = nullptr;
  const double v = text.empty() ? 0 : std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size()) throw Error(name + ": '" + text + "' is not a number", "e.g. " + name + "=500");
  return v;
}

Json readValue(const Param& p, const std::string& text) {
  switch (p.type) {
    case ParamType::Point2:
    case ParamType::Point3:
    case ParamType::Box: {
      Json a = Json::array();
      std::size_t start = 0;
      while (true) {
        const std::size_t comma = text.find(',', start);
        a.push_back(readNumber(p.name, text.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
        if (comma == std::string::npos) break;
        start = comma + 1;
      }
      return a;
    }
    case ParamType::Number: return readNumber(p.name, text);
    case ParamType::Bool:
      if (text == "true" || text == "1" || text.empty()) return true;
      if (text == "false" || text == "0") return false;
      throw Error(p.name + ": '" + text + "' is not a boolean", "true or false");
    case ParamType::Format:
    case ParamType::Surface:
    case ParamType::Text: return text;
    case ParamType::Points3: break;
  }
  throw Error(p.name + " cannot be given in a query string", "POST a JSON body");
}

std::vector<double> point(const Param& p, const Json& v, const std::string& where) {
  const std::size_t n = p.type == ParamType::Point2 ? 2 : p.type == ParamType::Box ? 4 : 3;
  if (!v.is_array()) throw Error(where + " is not an array of numbers", "e.g. \"" + p.name + "\": " + (n == 2 ? "[845120.5, 6518200]" : "[845120.5, 6518200, 312.5]"));
  std::vector<double> out;
  for (const auto& x : v) {
    if (!x.is_number()) throw Error(where + " holds " + std::string(x.type_name()) + " " + x.dump() + ", not a number", "coordinates are JSON numbers");
    out.push_back(x.get<double>());
  }
  return out;
}

std::vector<std::vector<double>> points(const Param& p, const Json& v) {
  if (!v.is_array()) throw Error(p.name + " is not an array of points", "e.g. \"" + p.name + "\": [[845120.5, 6518200, 2], [845300, 6518250, 2]]");
  std::vector<std::vector<double>> out;
  const Param one{p.name, ParamType::Point3, true, "", nullptr};
  for (std::size_t i = 0; i < v.size(); ++i) out.push_back(point(one, v[i], p.name + "[" + std::to_string(i) + "]"));
  return out;
}

}  // namespace

const std::vector<Endpoint>& endpoints() {
  static const std::vector<Endpoint> table = {
      {"/height", "height", true, "The surface height at a point",
       {{"at", ParamType::Point2, true, "X,Y in the terrain's CRS", nullptr}, crs()}},
      {"/los", "los", true, "Line of sight between two points",
       {{"from", ParamType::Point3, true, "X,Y,Z: the line's first point", nullptr},
        {"to", ParamType::Point3, true, "X,Y,Z: its last point", nullptr},
        aboveGround(), above("with above_ground (implied when given), Z are metres"), curvature(), refraction(), crs()}},
      {"/los/batch", "los_batch", false, "Many lines of sight at once (POST only)",
       {{"from", ParamType::Points3, true, "the lines' first points, [[X,Y,Z], ...]", nullptr},
        {"to", ParamType::Points3, true, "their last points, as many", nullptr},
        aboveGround(), above("with above_ground (implied when given), Z are metres"), curvature(), refraction(), crs()}},
      {"/viewshed", "viewshed", true, "Visible cells from an observer within a radius",
       {{"at", ParamType::Point2, true, "X,Y of the observer", nullptr},
        {"radius", ParamType::Number, true, "metres", nullptr},
        {"observer_height", ParamType::Number, false, "eye height above the surface, metres", 1.8},
        {"target_height", ParamType::Number, false, "target height above the surface at each cell, metres", 0.0},
        above("the observer and target heights are metres"), curvature(), refraction(),
        {"overlay", ParamType::Bool, false, "also the draped overlay: a GLB of the surface within the radius, textured green (visible) and red (hidden), in the frame of crs at overlay_origin (overlay_glb_base64 in the JSON answer)", false},
        {"overlay_origin", ParamType::Point3, false, "X,Y,Z in crs: the origin of the overlay's frame, the theater's (its GLB's or tileset's asset.extras origin); default: the observer's ground point", nullptr},
        {"overlay_lift", ParamType::Number, false, "metres the overlay lies over the full-resolution surface (0..100): over an adaptive terrain mesh, at least its error bound", 0.5},
        {"format", ParamType::Format, false, "json: the summary with the GeoTIFF (and the overlay GLB) in base64; tiff: the GeoTIFF itself; glb: the overlay GLB itself", "json"}, crs()}},
      {"/features", "features", true, "The buildings and roads whose surface contains a point or meets a box, with their attributes",
       {{"at", ParamType::Point2, false, "X,Y: the point (or give box)", nullptr},
        {"box", ParamType::Box, false, "XMIN,YMIN,XMAX,YMAX (or give at)", nullptr}, crs()}},
      {"/distance", "distance", true, "Ground distance: the straight path draped on the terrain and the shortest path under a maximum slope",
       {{"from", ParamType::Point2, true, "X,Y: the path's first point", nullptr},
        {"to", ParamType::Point2, true, "X,Y: its last point", nullptr},
        {"max_slope", ParamType::Number, false, "steepest slope the shortest path may take, degrees (0 < s < 90)", 30.0},
        crs()}},
  };
  return table;
}

Json fromQueryString(const Endpoint& e, const std::vector<std::pair<std::string, std::string>>& params) {
  Json o = Json::object();
  for (const auto& [key, value] : params) {
    const Param& p = paramOf(e, key);
    if (o.contains(key)) throw Error("parameter '" + key + "' is given twice", "give it once");
    o[key] = readValue(p, value);
  }
  return o;
}

query::QueryParams readParams(const Endpoint& e, const Json& o, std::vector<std::vector<double>>* batchFrom, std::vector<std::vector<double>>* batchTo) {
  if (!o.is_object()) throw Error("the body is JSON " + std::string(o.type_name()) + ", not an object", "send an object of the parameters, e.g. {\"at\": [845120.5, 6518200]}");
  query::QueryParams q;
  q.kind = e.kind;
  for (const auto& [key, v] : o.items()) {
    const Param& p = paramOf(e, key);
    const auto number = [&] {
      if (!v.is_number()) throw Error(key + " is " + std::string(v.type_name()) + " " + v.dump() + ", not a number", "give a JSON number");
      return v.get<double>();
    };
    const auto boolean = [&] {
      if (!v.is_boolean()) throw Error(key + " is " + std::string(v.type_name()) + " " + v.dump() + ", not true or false", "give a JSON boolean");
      return v.get<bool>();
    };
    if (key == "at") q.at = point(p, v, key);
    else if (key == "box") q.box = point(p, v, key);
    else if ((key == "from" || key == "to") && p.type == ParamType::Points3) *(key == "from" ? batchFrom : batchTo) = points(p, v);
    else if (key == "from") q.from = point(p, v, key);
    else if (key == "to") q.to = point(p, v, key);
    else if (key == "above_ground") q.aboveGround = boolean();
    else if (key == "curvature") q.curvature = boolean();
    else if (key == "refraction") q.refraction = number();
    else if (key == "radius") q.radius = number();
    else if (key == "observer_height") q.observerHeight = number();
    else if (key == "target_height") q.targetHeight = number();
    else if (key == "max_slope") q.maxSlope = number();
    else if (key == "above") {
      if (!(v.is_string() && (v == "top" || v == "terrain")))
        throw Error("above is " + v.dump() + ", not \"top\" or \"terrain\"", "top: above the roof or road at the point (the default with buildings and roads), terrain: above the ground");
      q.above = v.get<std::string>();
    }
    else if (key == "overlay") q.overlay = q.overlay || boolean();
    else if (key == "overlay_origin") q.overlayOrigin = point(p, v, key), q.overlay = true;
    else if (key == "overlay_lift") q.overlayLift = number();
    else if (key == "crs") {
      if (!v.is_string()) throw Error("crs is " + std::string(v.type_name()) + " " + v.dump() + ", not a string", "e.g. \"crs\": \"EPSG:4326\"");
      q.crs = v.get<std::string>();
    }
    else if (key == "format" && !(v.is_string() && (v == "json" || v == "tiff" || v == "glb")))
      throw Error("format is " + v.dump() + ", not \"json\", \"tiff\" or \"glb\"", "json: the summary with the files in base64; tiff: the GeoTIFF; glb: the overlay");
    else if (key == "format" && v == "glb") q.overlay = true;
  }
  for (const auto& p : e.params)
    if (p.required && !o.contains(p.name)) throw Error(e.path + " needs '" + p.name + "' (" + p.description + ")", "the parameters are listed at /openapi.json");
  return q;
}

}  // namespace tg::serve
