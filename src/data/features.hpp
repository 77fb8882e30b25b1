#pragma once
// Vector features with attributes (buildings, roads, contours...).
#include <cstdint>
#include <limits>
#include <string>
#include <variant>
#include <vector>

#include "geo/crs.hpp"
#include "geo/extent.hpp"

namespace tg {

struct Point3 {
  double x = 0, y = 0;
  double z = std::numeric_limits<double>::quiet_NaN();  // NaN for 2D geometry
};

using Ring = std::vector<Point3>;            // closed: first point not repeated at the end
struct Polygon { std::vector<Ring> rings; };  // rings[0] outer, the rest holes

struct Geometry {
  enum class Type { None, Point, Line, Polygon } type = Type::None;
  std::vector<Point3> points;              // Type::Point (multi-points allowed)
  std::vector<std::vector<Point3>> lines;  // Type::Line (multi-lines allowed)
  std::vector<Polygon> polygons;           // Type::Polygon (multi-polygons allowed)
  [[nodiscard]] bool empty() const { return points.empty() && lines.empty() && polygons.empty(); }
};

using AttributeValue = std::variant<std::monostate, std::int64_t, double, std::string>;

struct Field {
  enum class Type { Integer, Real, String } type = Type::String;
  std::string name;
};

struct Feature {
  std::int64_t fid = 0;                   // identifier in the source layer
  Geometry geometry;
  std::vector<AttributeValue> attributes;  // parallel to FeatureSet::fields
  // The geometry as read is not valid in the OGC simple-features sense (OGR IsValid, GEOS:
  // self-intersecting rings, holes outside their shell...). Only set by readers that check
  // (FeatureSet::validityChecked); the geometry is kept as it is (operations repair it).
  bool invalidAsRead = false;
};

struct FeatureSet {
  std::string layer;
  Crs crs;
  std::vector<Field> fields;
  std::vector<Feature> features;
  Extent extent;
  bool validityChecked = false;  // every feature's invalidAsRead was set by GEOS (io's OGR reader)

  [[nodiscard]] int fieldIndex(const std::string& name) const {
    for (std::size_t i = 0; i < fields.size(); ++i)
      if (fields[i].name == name) return static_cast<int>(i);
    return -1;
  }
};

}  // namespace tg
