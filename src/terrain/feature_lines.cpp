// Features draped on a terrain as lines (see feature_lines.hpp; paper section 4.2, figure 5).
#include "terrain/feature_lines.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include "core/diagnostics.hpp"
#include "geo/crs.hpp"
#include "terrain/sampler.hpp"

namespace tg {

Mesh drapeFeatureLines(const Model& model, const FeatureSet& features, const std::string& name, const LineDrapeOptions& options,
                       LineDrapeStats* stats) {
  LineDrapeStats st;
  std::vector<const Mesh*> terrain;
  double area = 0;
  std::size_t triangles = 0;
  for (const Mesh& m : model.meshes) {
    if (m.role != MeshRole::Terrain || m.triangleCount() == 0) continue;
    terrain.push_back(&m);
    const float* p = m.positions.data();
    for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
      const float* a = p + 3 * m.indices[t];
      const float* b = p + 3 * m.indices[t + 1];
      const float* c = p + 3 * m.indices[t + 2];
      area += 0.5 * std::fabs((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
    }
    triangles += m.triangleCount();
  }
  if (terrain.empty()) throw Error("the model has no terrain mesh to drape the lines on", "list a terrain made by HeightMapToMesh");
  const TerrainSampler sampler(terrain);
  Extent plan;  // the terrain's plan bounds (local metres)
  for (const Mesh* m : terrain)
    for (std::size_t v = 0; v + 2 < m->positions.size(); v += 3) plan.expand(m->positions[v], m->positions[v + 1]);
  const double step = options.step > 0 ? options.step : std::max(1e-3, std::sqrt(2.0 * area / static_cast<double>(triangles)));

  const LocalFrame& f = model.frame;
  std::unique_ptr<Transformer> tf;
  if (!features.crs.empty() && !f.crs.empty() && !features.crs.equivalentTo(f.crs))
    tf = std::make_unique<Transformer>(features.crs, f.crs);

  Mesh mesh;
  mesh.name = name;
  mesh.role = MeshRole::Other;
  // One polyline (open or closed): transformed, densified, draped; broken where off the terrain.
  auto addLine = [&](const std::vector<Point3>& pts, bool closed) {
    const std::size_t n = pts.size();
    if (n < 2) return;
    std::vector<double> x(n), y(n);
    for (std::size_t i = 0; i < n; ++i) { x[i] = pts[i].x; y[i] = pts[i].y; }
    if (tf && !tf->transform(x.data(), y.data(), nullptr, n))
      throw Error("cannot transform the lines from " + features.crs.name() + " to the terrain's " + f.crs.name());
    ++st.lines;
    bool open = false;  // the previous vertex was written and connects to the next
    const std::size_t segs = closed ? n : n - 1;
    auto emit = [&](double e, double nn) {
      double h = sampler.heightAt(e, nn);
      if (!std::isfinite(h)) {  // just outside the border (e.g. a raster's pixel edges vs its centres): clamp onto it
        const double ce = std::clamp(e, plan.xmin, plan.xmax), cn = std::clamp(nn, plan.ymin, plan.ymax);
        if (std::hypot(ce - e, cn - nn) <= step) {
          e = ce;
          nn = cn;
          h = sampler.heightAt(e, nn);
        }
      }
      if (!std::isfinite(h)) {
        ++st.offTerrain;
        open = false;
        return;
      }
      mesh.positions.insert(mesh.positions.end(), {static_cast<float>(e), static_cast<float>(nn), static_cast<float>(h + options.lift)});
      const auto v = static_cast<std::uint32_t>(mesh.positions.size() / 3 - 1);
      if (open) {
        mesh.lines.insert(mesh.lines.end(), {v - 1, v});
        ++st.segments;
      }
      open = true;
    };
    for (std::size_t s = 0; s < segs; ++s) {
      const std::size_t j = (s + 1) % n;
      const auto a = f.toLocal(x[s], y[s], 0.0), b = f.toLocal(x[j], y[j], 0.0);
      const double len = std::hypot(b[0] - a[0], b[1] - a[1]);
      const auto pieces = static_cast<std::size_t>(std::clamp(std::ceil(len / step), 1.0, 4096.0));
      if (s == 0) emit(a[0], a[1]);
      for (std::size_t k = 1; k <= pieces; ++k) {
        const double t = static_cast<double>(k) / static_cast<double>(pieces);
        emit(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
      }
    }
  };
  for (const Feature& feat : features.features) {
    const Geometry& g = feat.geometry;
    st.points += g.points.size();
    for (const auto& l : g.lines) addLine(l, false);
    for (const auto& poly : g.polygons)
      for (const auto& ring : poly.rings) addLine(ring, true);
  }
  if (stats) *stats = st;
  if (mesh.lines.empty())
    throw Error("none of the " + std::to_string(features.features.size()) + " features has a line or polygon on the terrain" +
                    (st.offTerrain ? " (" + std::to_string(st.offTerrain) + " vertices lie outside it)" : std::string{}),
                "check that the features cover the terrain's area and CRS");
  return mesh;
}

}  // namespace tg
