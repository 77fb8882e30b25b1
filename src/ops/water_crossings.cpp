// Water meeting roads: bridges, culverts and fords (ops/water_crossings.hpp; docs/landscape.md).
// OSM tagging: a bridge is a road way with bridge=* (yes, viaduct, ...; not "no") or layer > 0; a
// culvert a waterway with tunnel=* (culvert, yes; not "no") or layer < 0; a ford a road way with
// ford=* (not "no"). The cells covered by each kind are found exactly against the road triangles
// the model draws, as the water operation's blocked cells always were.
#include "ops/water_crossings.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <unordered_map>

#include "terrain/sampler.hpp"

namespace tg::watercross {

namespace {

constexpr double kRankStep = 1048576.0;  // 2^20: road indices below it; float heights stay exact below 2^24
constexpr int kRankBridge = 1, kRankFord = 2, kRankRoad = 3, kRankHard = 4;

std::optional<std::string> cellString(const PropertyTable& t, const std::vector<AttributeValue>& row, const std::string& key) {
  for (std::size_t c = 0; c < t.fields.size() && c < row.size(); ++c)
    if (t.fields[c].name == key) {
      if (const auto* s = std::get_if<std::string>(&row[c])) return *s;
      if (const auto* i = std::get_if<std::int64_t>(&row[c])) return std::to_string(*i);
      if (const auto* d = std::get_if<double>(&row[c])) return std::to_string(*d);
    }
  for (std::size_t c = 0; c < t.fields.size() && c < row.size(); ++c)
    if (t.fields[c].name == "other_tags")
      if (const auto* s = std::get_if<std::string>(&row[c])) return opsupport::hstoreValue(*s, key);
  return std::nullopt;
}

bool tagged(const std::optional<std::string>& v) { return v && !v->empty() && toLower(*v) != "no"; }

double layerOf(const std::optional<std::string>& v) {
  if (!v) return 0;
  const auto n = opsupport::numberOf(AttributeValue(*v));
  return n ? *n : 0.0;
}

CellCover coverOfRank(int rank) {
  switch (rank) {
    case kRankBridge: return kBridge;
    case kRankFord: return kFord;
    case kRankRoad: return kRoad;
    case kRankHard: return kHard;
    default: return kFree;
  }
}

// Appends triangle `t` (its first index) of `m` as a separate triangle at height `z`.
void addFlat(Mesh& out, const Mesh& m, std::size_t t, float z) {
  for (std::size_t k = 0; k < 3; ++k) {
    const std::size_t v = m.indices[t + k];
    out.indices.push_back(static_cast<std::uint32_t>(out.vertexCount()));
    out.positions.insert(out.positions.end(), {m.positions[3 * v], m.positions[3 * v + 1], z});
  }
}

}  // namespace

Covers coversOf(const Model& model) {
  Covers out;
  out.mesh.name = "covers";
  std::map<std::pair<std::size_t, std::uint32_t>, std::size_t> index;
  for (std::size_t mi = 0; mi < model.meshes.size(); ++mi) {
    const Mesh& m = model.meshes[mi];
    if (m.triangleCount() == 0) continue;
    if (m.role == MeshRole::Buildings) {
      for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) addFlat(out.mesh, m, t, static_cast<float>(kRankHard * kRankStep));
      continue;
    }
    if (m.role != MeshRole::Roads) continue;
    const bool ids = m.featureIds.size() == m.vertexCount() && m.table;
    for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
      const std::uint32_t f = ids ? m.featureIds[m.indices[t]] : 0;
      auto it = index.find({mi, f});
      if (it == index.end()) {
        Road r;
        r.mesh = mi;
        r.feature = f;
        r.label = "road";
        if (ids && f < m.table->rows.size()) {
          const auto& row = m.table->rows[f];
          const auto fid = cellString(*m.table, row, "fid"), name = cellString(*m.table, row, "name");
          const auto cls = cellString(*m.table, row, "road_class");
          r.label = "road" + (fid ? " fid " + *fid : std::string()) + (name ? " '" + *name + "'" : std::string()) +
                    (cls ? " (" + *cls + ")" : std::string());
          if (tagged(cellString(*m.table, row, "ford"))) r.cover = kFord;
          else if (tagged(cellString(*m.table, row, "bridge")) || layerOf(cellString(*m.table, row, "layer")) > 0) r.cover = kBridge;
        }
        it = index.emplace(std::pair{mi, f}, out.roads.size()).first;
        out.roads.push_back(r);
      }
      const int rank = out.roads[it->second].cover == kBridge ? kRankBridge : out.roads[it->second].cover == kFord ? kRankFord : kRankRoad;
      addFlat(out.mesh, m, t, static_cast<float>(rank * kRankStep + static_cast<double>(it->second)));
    }
  }
  return out;
}

std::vector<std::uint8_t> coverCells(const Covers& covers, const ElevationRaster& raster, const std::vector<double>& E,
                                     const std::vector<double>& N, const std::array<double, 4>& area) {
  std::vector<std::uint8_t> out(E.size(), kFree);
  if (covers.mesh.triangleCount() == 0) return out;
  const TerrainSampler s({&covers.mesh}, area);
  const int W = raster.grid.width, H = raster.grid.height;
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      const std::size_t i = std::size_t(r) * std::size_t(W) + std::size_t(c);
      if (E[i] < area[0] || E[i] > area[2] || N[i] < area[1] || N[i] > area[3]) continue;
      double e0 = E[i], e1 = E[i], n0 = N[i], n1 = N[i];
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          const std::size_t j = std::size_t(std::clamp(r + dr, 0, H - 1)) * std::size_t(W) + std::size_t(std::clamp(c + dc, 0, W - 1));
          e0 = std::min(e0, E[j]), e1 = std::max(e1, E[j]), n0 = std::min(n0, N[j]), n1 = std::max(n1, N[j]);
        }
      double top = s.heightAt(E[i], N[i]);
      if (std::isnan(top)) top = -1;
      for (const auto& rg : {s.rangeAlong(e0, n0, e1, n0), s.rangeAlong(e1, n0, e1, n1), s.rangeAlong(e1, n1, e0, n1), s.rangeAlong(e0, n1, e0, n0)})
        if (!rg.empty) top = std::max(top, rg.max);
      s.forEachVertexIn(e0, n0, e1, n1, [&](double, double, double z) { top = std::max(top, z); });
      if (top >= 0) out[i] = coverOfRank(static_cast<int>(std::floor(top / kRankStep + 1e-9)));
    }
  return out;
}

std::vector<Crossing> findCrossings(const Covers& covers, const std::vector<WaterBody>& bodies, const std::vector<std::string>& labels,
                                    double step, opsupport::WarningSink& warn) {
  std::vector<Crossing> out;
  if (covers.roads.empty()) return out;
  const TerrainSampler s({&covers.mesh});
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const WaterBody& wb = bodies[b];
    if (wb.kind != WaterBody::Kind::River) continue;
    std::set<std::size_t> seen;
    for (std::size_t k = 0; k + 1 < wb.line.size(); ++k) {
      const double dx = wb.line[k + 1][0] - wb.line[k][0], dy = wb.line[k + 1][1] - wb.line[k][1];
      const int n = std::max(1, static_cast<int>(std::ceil(std::hypot(dx, dy) / step)));
      for (int j = 0; j <= n; ++j) {
        const double z = s.heightAt(wb.line[k][0] + dx * j / n, wb.line[k][1] + dy * j / n);
        if (std::isnan(z)) continue;
        const double rank = std::floor(z / kRankStep + 1e-9);
        if (rank >= kRankHard) continue;  // a building: not a road crossing
        const auto road = static_cast<std::size_t>(std::llround(z - rank * kRankStep));
        if (road >= covers.roads.size() || !seen.insert(road).second) continue;
        Crossing c{b, road, Crossing::Kind::Untagged};
        const CellCover cv = covers.roads[road].cover;
        c.kind = cv == kFord ? Crossing::Kind::Ford : cv == kBridge ? Crossing::Kind::Bridge : wb.culvert ? Crossing::Kind::Culvert : Crossing::Kind::Untagged;
        if (c.kind == Crossing::Kind::Untagged)
          warn.add("crossing", "river " + labels[b] + " stops at " + covers.roads[road].label + ": tag bridge/culvert/ford",
                   "tag the road bridge=yes or ford=yes, or the waterway tunnel=culvert, where the water passes");
        out.push_back(c);
      }
    }
  }
  return out;
}

RoadMoves moveRoads(std::vector<Mesh>& meshes, const Covers& covers, const std::vector<Crossing>& crossings, const Mesh& water,
                    double reach, double clearance, double fordDepth) {
  RoadMoves out;
  if (water.triangleCount() == 0 || covers.roads.empty()) return out;
  // which roads move, and how: 1 lifted clear of the water, 2 lowered under it
  std::map<std::pair<std::size_t, std::uint32_t>, int> how;
  for (const Crossing& c : crossings) {
    const Road& r = covers.roads[c.road];
    if (c.kind == Crossing::Kind::Bridge || c.kind == Crossing::Kind::Culvert) how[{r.mesh, r.feature}] = std::max(how[{r.mesh, r.feature}], 1);
    if (c.kind == Crossing::Kind::Ford) how[{r.mesh, r.feature}] = 2;
  }
  if (how.empty()) return out;
  const TerrainSampler ws({&water});
  std::set<std::size_t> touched;
  for (const auto& [key, kind] : how) touched.insert(key.first);
  for (std::size_t mi : touched) {
    Mesh& m = meshes[mi];
    const bool ids = m.featureIds.size() == m.vertexCount();
    // vertices by plan position (bit for bit): the top one decides, all move by its amount
    std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> at;
    for (std::size_t v = 0; v < m.vertexCount(); ++v) {
      std::uint32_t x = 0, y = 0;
      std::memcpy(&x, &m.positions[3 * v], 4);
      std::memcpy(&y, &m.positions[3 * v + 1], 4);
      at[(std::uint64_t(x) << 32) | y].push_back(std::uint32_t(v));
    }
    for (const auto& [k, vs] : at) {
      const std::uint32_t top = *std::max_element(vs.begin(), vs.end(), [&](std::uint32_t a, std::uint32_t b) { return m.positions[3 * a + 2] < m.positions[3 * b + 2]; });
      const auto it = how.find({mi, ids ? m.featureIds[top] : 0u});
      if (it == how.end()) continue;
      const double e = m.positions[3 * top], n = m.positions[3 * top + 1], z = m.positions[3 * top + 2];
      double want = z;
      if (it->second == 2) {
        const double lv = ws.heightAt(e, n);
        if (std::isnan(lv)) continue;
        want = lv - fordDepth;
      } else {
        double lv = ws.heightAt(e, n);
        for (int a = 0; a < 8; ++a) {
          const double l = ws.heightAt(e + reach * std::cos(a * M_PI / 4), n + reach * std::sin(a * M_PI / 4));
          if (!std::isnan(l)) lv = std::isnan(lv) ? l : std::max(lv, l);
        }
        if (std::isnan(lv)) continue;
        if (z >= lv + clearance) {
          out.lowestClear = out.clear++ ? std::min(out.lowestClear, z - lv) : z - lv;
          continue;
        }
        want = lv + clearance;
      }
      const auto delta = static_cast<float>(want - z);
      if (delta == 0.f) continue;
      for (std::uint32_t v : vs) m.positions[3 * std::size_t(v) + 2] += delta, ++out.moved;
    }
  }
  return out;
}

}  // namespace tg::watercross
