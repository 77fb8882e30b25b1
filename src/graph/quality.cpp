// Quality measures (paper section 5, perspectives: quality measurements for source selection).
#include "graph/quality.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

namespace tg {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double finiteOr(double v, double fallback) { return std::isfinite(v) ? v : fallback; }

// The bbox in `crs` (the data's), through PROJ when the bbox has another CRS.
std::optional<Extent> bboxIn(const QualityInputs& in, const Crs& crs) {
  if (!in.bbox) return std::nullopt;
  if (in.bboxCrs.empty() || crs.empty()) return in.bbox;
  const auto from = Crs::tryFromUser(in.bboxCrs);
  if (!from || from->equivalentTo(crs)) return in.bbox;
  try {
    return Transformer(*from, crs).transformExtent(*in.bbox);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

Json rasterQuality(const ElevationRaster& r, const QualityInputs& in) {
  Json j;
  j["kind"] = "elevation";
  const double unit = r.crs.empty() || r.crs.isGeographic() ? 1.0 : finiteOr(r.crs.linearUnitToMetre(), 1.0);
  j["resolution"] = std::max(std::abs(r.grid.dx), std::abs(r.grid.dy)) * unit;
  std::size_t valid = 0;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (float z : r.z)
    if (!std::isnan(z)) {
      ++valid;
      lo = std::min(lo, static_cast<double>(z));
      hi = std::max(hi, static_cast<double>(z));
    }
  const std::size_t cells = r.z.size();
  j["nodata_share"] = cells ? static_cast<double>(cells - valid) / static_cast<double>(cells) : 1.0;
  j["min"] = valid ? lo * r.verticalUnit : 0.0;
  j["max"] = valid ? hi * r.verticalUnit : 0.0;
  // Coverage: valid cells whose centre lies in the requested bbox, as a share of its area.
  double coverage = cells ? static_cast<double>(valid) / static_cast<double>(cells) : 0.0;
  if (const auto box = bboxIn(in, r.crs); box && box->valid() && box->width() > 0 && box->height() > 0) {
    std::size_t inside = 0;
    for (int row = 0; row < r.grid.height; ++row) {
      const double y = r.grid.cellY(row);
      if (y < box->ymin || y > box->ymax) continue;
      for (int col = 0; col < r.grid.width; ++col) {
        const double x = r.grid.cellX(col);
        if (x >= box->xmin && x <= box->xmax && r.valid(col, row)) ++inside;
      }
    }
    coverage = std::min(1.0, static_cast<double>(inside) * std::abs(r.grid.dx * r.grid.dy) / (box->width() * box->height()));
  }
  j["coverage"] = coverage;
  if (!in.reprojection) {
    j["crs_accuracy"] = 0.0;
    j["crs_operation"] = "none (not reprojected)";
  } else {
    const OperationInfo& op = *in.reprojection;
    if (op.ballpark || op.accuracy < 0) j["crs_accuracy"] = "unknown";
    else j["crs_accuracy"] = op.accuracy;
    j["crs_operation"] = op.name.empty() ? std::string("identity") : op.name + (op.ballpark ? " (ballpark)" : "");
  }
  for (const auto& [id, t] : in.trusted) {
    if (!t) continue;
    const RasterComparison c = compareRasters(r, *t);
    j["vs"][id] = {{"bias", c.bias}, {"rmse", c.rmse}, {"max_diff", c.maxDiff}, {"compared_share", c.comparedShare}};
  }
  return j;
}

bool finitePoint(const Point3& p) { return std::isfinite(p.x) && std::isfinite(p.y); }

bool invalidGeometry(const Geometry& g) {
  if (g.points.empty() && g.lines.empty() && g.polygons.empty()) return true;
  for (const auto& p : g.points)
    if (!finitePoint(p)) return true;
  for (const auto& l : g.lines) {
    if (l.size() < 2) return true;
    for (const auto& p : l)
      if (!finitePoint(p)) return true;
  }
  for (const auto& poly : g.polygons) {
    if (poly.rings.empty()) return true;
    for (const auto& ring : poly.rings) {
      if (ring.size() < 3) return true;
      double area2 = 0;
      for (std::size_t i = 0; i < ring.size(); ++i) {
        const auto& a = ring[i];
        const auto& b = ring[(i + 1) % ring.size()];
        if (!finitePoint(a)) return true;
        area2 += a.x * b.y - b.x * a.y;
      }
      if (area2 == 0) return true;
    }
  }
  return false;
}

bool hasValue(const AttributeValue& v) {
  if (std::holds_alternative<std::monostate>(v)) return false;
  if (const auto* s = std::get_if<std::string>(&v)) return !s->empty();
  if (const auto* d = std::get_if<double>(&v)) return !std::isnan(*d);
  return true;
}

Json featureQuality(const FeatureSet& f, const QualityInputs& in) {
  Json j;
  j["kind"] = "features";
  const std::size_t n = f.features.size();
  std::size_t invalid = 0;
  std::vector<std::size_t> with(f.fields.size(), 0);
  for (const auto& feat : f.features) {
    if (feat.invalidAsRead || invalidGeometry(feat.geometry)) ++invalid;
    for (std::size_t k = 0; k < with.size() && k < feat.attributes.size(); ++k)
      if (hasValue(feat.attributes[k])) ++with[k];
  }
  j["count"] = n;
  j["invalid"] = invalid;
  j["invalid_share"] = n ? static_cast<double>(invalid) / static_cast<double>(n) : 0.0;
  j["invalid_check"] = f.validityChecked ? "OGC validity (GEOS, as read) and structure" : "structure";
  j["attributes"] = Json::object();
  for (std::size_t k = 0; k < with.size(); ++k)
    j["attributes"][f.fields[k].name] = n ? static_cast<double>(with[k]) / static_cast<double>(n) : 0.0;
  j["used_attributes"] = in.usedAttributes;
  for (const auto& a : in.usedAttributes)
    if (!j["attributes"].contains(a)) j["attributes"][a] = 0.0;  // named by an operation, absent from the data
  return j;
}

Json cloudQuality(const PointCloud& p, const QualityInputs& in) {
  Json j;
  j["kind"] = "pointcloud";
  const std::size_t n = p.x.size();
  j["count"] = n;
  Extent box = p.extent;
  if (const auto b = bboxIn(in, p.crs)) box = *b;
  const double area = box.valid() ? box.width() * box.height() : 0.0;
  const double unit = p.crs.empty() || p.crs.isGeographic() ? 1.0 : finiteOr(p.crs.linearUnitToMetre(), 1.0);
  std::size_t inside = 0;
  constexpr int kGrid = 64;
  std::vector<bool> hit(static_cast<std::size_t>(kGrid * kGrid), false);
  for (std::size_t i = 0; i < n; ++i) {
    if (!box.valid() || p.x[i] < box.xmin || p.x[i] > box.xmax || p.y[i] < box.ymin || p.y[i] > box.ymax) continue;
    ++inside;
    const int cx = std::min(kGrid - 1, static_cast<int>((p.x[i] - box.xmin) / std::max(box.width(), 1e-12) * kGrid));
    const int cy = std::min(kGrid - 1, static_cast<int>((p.y[i] - box.ymin) / std::max(box.height(), 1e-12) * kGrid));
    hit[static_cast<std::size_t>(cy * kGrid + cx)] = true;
  }
  j["points_per_m2"] = area > 0 ? static_cast<double>(inside) / (area * unit * unit) : 0.0;
  j["coverage"] = static_cast<double>(std::count(hit.begin(), hit.end(), true)) / static_cast<double>(hit.size());
  std::map<int, std::size_t> classes;
  for (auto c : p.classification) ++classes[c];
  j["classes"] = Json::object();
  for (const auto& [c, k] : classes) j["classes"][std::to_string(c)] = k;
  return j;
}

// Bilinear height of `b` at (x, y) in its grid units; NaN outside the hull of its cell centres
// or on NoData (the nearest cell when one of the four is NoData).
double sample(const ElevationRaster& b, double x, double y) {
  const double fc = (x - b.grid.x0) / b.grid.dx - 0.5;
  const double fr = (y - b.grid.y0) / b.grid.dy - 0.5;
  constexpr double kEps = 1e-9;  // the hull of the cell centres: no extrapolation past them
  if (fc < -kEps || fr < -kEps || fc > b.grid.width - 1 + kEps || fr > b.grid.height - 1 + kEps) return kNaN;
  const int c0 = std::clamp(static_cast<int>(std::floor(fc)), 0, std::max(0, b.grid.width - 2));
  const int r0 = std::clamp(static_cast<int>(std::floor(fr)), 0, std::max(0, b.grid.height - 2));
  const int c1 = std::min(c0 + 1, b.grid.width - 1), r1 = std::min(r0 + 1, b.grid.height - 1);
  const double tx = std::clamp(fc - c0, 0.0, 1.0), ty = std::clamp(fr - r0, 0.0, 1.0);
  const double z00 = b.at(c0, r0), z10 = b.at(c1, r0), z01 = b.at(c0, r1), z11 = b.at(c1, r1);
  if (std::isnan(z00) || std::isnan(z10) || std::isnan(z01) || std::isnan(z11)) {
    const int c = std::clamp(static_cast<int>(std::lround(fc)), 0, b.grid.width - 1);
    const int r = std::clamp(static_cast<int>(std::lround(fr)), 0, b.grid.height - 1);
    return b.at(c, r);
  }
  return (z00 * (1 - tx) + z10 * tx) * (1 - ty) + (z01 * (1 - tx) + z11 * tx) * ty;
}

}  // namespace

RasterComparison compareRasters(const ElevationRaster& a, const ElevationRaster& b) {
  RasterComparison out;
  if (a.z.empty() || b.z.empty()) return out;
  std::optional<Transformer> to;
  if (!a.crs.empty() && !b.crs.empty() && !a.crs.equivalentTo(b.crs)) to.emplace(a.crs, b.crs);
  double sum = 0, sum2 = 0;
  std::vector<double> xs(static_cast<std::size_t>(a.grid.width)), ys(xs.size());
  for (int row = 0; row < a.grid.height; ++row) {
    for (int col = 0; col < a.grid.width; ++col) {
      xs[static_cast<std::size_t>(col)] = a.grid.cellX(col);
      ys[static_cast<std::size_t>(col)] = a.grid.cellY(row);
    }
    if (to) to->transform(xs.data(), ys.data(), nullptr, xs.size());
    for (int col = 0; col < a.grid.width; ++col) {
      const float za = a.at(col, row);
      if (std::isnan(za)) continue;
      const double zb = sample(b, xs[static_cast<std::size_t>(col)], ys[static_cast<std::size_t>(col)]);
      if (std::isnan(zb)) continue;
      const double d = za * a.verticalUnit - zb * b.verticalUnit;
      sum += d;
      sum2 += d * d;
      out.maxDiff = std::max(out.maxDiff, std::abs(d));
      ++out.compared;
    }
  }
  if (out.compared) {
    out.bias = sum / static_cast<double>(out.compared);
    out.rmse = std::sqrt(sum2 / static_cast<double>(out.compared));
  }
  out.comparedShare = static_cast<double>(out.compared) / static_cast<double>(a.z.size());
  return out;
}

Json measureQuality(const DataValue& value, const QualityInputs& in) {
  if (const auto* r = std::get_if<std::shared_ptr<const ElevationRaster>>(&value); r && *r) return rasterQuality(**r, in);
  if (const auto* f = std::get_if<std::shared_ptr<const FeatureSet>>(&value); f && *f) return featureQuality(**f, in);
  if (const auto* p = std::get_if<std::shared_ptr<const PointCloud>>(&value); p && *p) return cloudQuality(**p, in);
  return nullptr;
}

double qualityValue(const Json& q, const std::string& measure) {
  if (!q.is_object()) return kNaN;
  const auto colon = measure.find(':');
  const std::string name = measure.substr(0, colon);
  const std::string param = colon == std::string::npos ? std::string() : measure.substr(colon + 1);
  auto num = [](const Json& v) { return v.is_number() ? v.get<double>() : kNaN; };
  if (param.empty()) return q.contains(name) ? num(q[name]) : kNaN;
  if (name.size() > 3 && name.compare(name.size() - 3, 3, "_vs") == 0) {
    const std::string field = name.substr(0, name.size() - 3);
    if (!q.contains("vs") || !q["vs"].contains(param) || !q["vs"][param].contains(field)) return kNaN;
    return num(q["vs"][param][field]);
  }
  if (name == "attribute_share") return q.contains("attributes") && q["attributes"].contains(param) ? num(q["attributes"][param]) : 0.0;
  if (name == "class_share") {
    const double n = q.value("count", 0.0);
    if (n <= 0 || !q.contains("classes")) return 0.0;
    return q["classes"].contains(param) ? num(q["classes"][param]) / n : 0.0;
  }
  return kNaN;
}

}  // namespace tg
