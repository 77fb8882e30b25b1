// Crack-free 3D Tiles on real rasters with NoData (issue 10): neighbouring leaf tiles share
// identical border vertices, also next to NoData and on reprojected rasters.
//
// What is measured: a tileset is built through the CLI library (App::build) from a shared DEM;
// every leaf GLB is read back into map coordinates (through root.transform and PROJ); for each
// pair of neighbouring leaves the terrain vertices on their shared lattice column (or row) are
// compared as (position along the border, height). A pair mismatches when a border vertex of one
// side, where the other side has surface (a vertex, or a border edge spanning it), is not a
// vertex of the same height there (a T-junction or a step); its gap is the largest height
// difference between a vertex of one side and the other side's surface. Where one side has no
// surface (a NoData hole next to the border) nothing can crack. Cases: devils_tower (UTM, NoData cells on the raster
// border, 64 m leaves) and khlong_toei (a degree DEM, half NoData, acquired in UTM 47N: the
// acquisition warps it, so the tiler gets it reprojected; 3DTILES refuses geographic rasters),
// every level of the tileset; and the GLTF output's 8 x 8 split of devils_tower, file by file.
// TG_CRACK_DEBUG=1 lists the border positions of each differing pair.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <climits>
#include <fstream>
#include <iostream>
#include <map>
#include <set>

#include "cli/app.hpp"
#include "geo/crs.hpp"
#include "geo/ecef.hpp"
#include "support/support.hpp"

namespace {
namespace fs = std::filesystem;
using Json = nlohmann::json;

struct Leaf {
  int level = 0, x = 0, y = 0;
  std::vector<std::array<double, 3>> map;  // terrain vertices: map x, y, height
  std::vector<std::uint32_t> indices;      // terrain triangles
};

using tg::test::applyTransform;

// Every tile's terrain content, in map coordinates of `crs`.
std::vector<Leaf> readLeaves(const fs::path& tilesetFile, const std::string& crs) {
  std::ifstream in(tilesetFile);
  const Json ts = Json::parse(in);
  const Json& m = ts["root"]["transform"];
  tg::Transformer back(tg::Crs::fromUser("EPSG:4978"), tg::Crs::fromUser(crs));
  std::vector<Leaf> out;
  for (const auto& e : fs::recursive_directory_iterator(tilesetFile.parent_path())) {
    if (e.path().extension() != ".glb" || e.path().stem().string().find("_b") != std::string::npos) continue;
    const auto g = tg::test::readGltf(e.path());
    Leaf t;
    t.level = g.json["asset"]["extras"]["tile"]["level"];
    t.x = g.json["asset"]["extras"]["tile"]["x"];
    t.y = g.json["asset"]["extras"]["tile"]["y"];
    for (std::size_t mi = 0; mi < g.json["meshes"].size(); ++mi) {
      if (g.json["meshes"][mi]["name"] != "terrain") continue;
      const auto p = g.positions(static_cast<int>(mi), 0);
      for (std::size_t v = 0; v < p.size() / 3; ++v) {
        // glTF y-up (x = east, y = up, z = -north) -> ENU -> ECEF -> map
        const auto ecef = applyTransform(m, {p[3 * v], -p[3 * v + 2], p[3 * v + 1]});
        t.map.push_back(back.transform(ecef[0], ecef[1], ecef[2]));
      }
      for (double i : g.indices(static_cast<int>(mi), 0)) t.indices.push_back(static_cast<std::uint32_t>(i));
    }
    out.push_back(std::move(t));
  }
  return out;
}

// The lattice of the vertices along one axis: its step (the smallest gap between distinct
// coordinates, refined over the whole span) and a reference coordinate, so that index =
// round((v - ref) / step). Coordinates closer than 5 cm are the same lattice line: quantized
// positions (KHR_mesh_quantization: under 1 cm at these tile sizes) and the round trip through
// ECEF move vertices off it by that little, cells are metres.
struct Axis {
  double ref = 0, step = 1;
  [[nodiscard]] long index(double v) const { return std::lround((v - ref) / step); }
};
Axis axisOf(const std::vector<Leaf>& leaves, int k) {
  std::vector<double> v;
  for (const auto& t : leaves)
    for (const auto& p : t.map) v.push_back(p[std::size_t(k)]);
  std::sort(v.begin(), v.end());
  Axis a;
  a.ref = v.front();
  a.step = INFINITY;
  for (std::size_t i = 1; i < v.size(); ++i)
    if (v[i] - v[i - 1] > 0.05) a.step = std::min(a.step, v[i] - v[i - 1]);
  const double span = v.back() - v.front();
  if (std::isfinite(a.step) && span > 0) a.step = span / std::round(span / a.step);
  return a;
}

struct Cracks {
  std::size_t pairs = 0, mismatching = 0;
  double maxGap = 0;  // metres
  std::string worst;
};

// One side of a shared border: its vertices (position along the border -> height) and its
// border edges (consecutive positions joined by a triangle edge).
struct BorderLine {
  std::map<long, double> at;
  std::set<std::pair<long, long>> edges;
};

// Height of the surface of `line` at `pos`: its vertex there, or the edge spanning it; NaN where
// it has none (off its ends or over a NoData gap, where there is no surface to crack against).
double surfaceAt(const BorderLine& line, long pos) {
  auto hi = line.at.lower_bound(pos);
  if (hi == line.at.end()) return NAN;
  if (hi->first == pos) return hi->second;
  if (hi == line.at.begin()) return NAN;
  auto lo = std::prev(hi);
  if (!line.edges.count({lo->first, hi->first})) return NAN;
  const double t = double(pos - lo->first) / double(hi->first - lo->first);
  return lo->second + t * (hi->second - lo->second);
}

// The cracks between neighbouring tiles of one level (`leaves`: that level's tiles).
Cracks levelCracks(const std::vector<Leaf>& leaves) {
  if (leaves.size() < 2) return {};
  // global column / row indices, offset so that leaf (x, y) spans [x N, (x + 1) N]
  const Axis ax = axisOf(leaves, 0), ay = axisOf(leaves, 1);
  long N = 0;
  for (const auto& t : leaves) {
    long c0 = LONG_MAX, c1 = LONG_MIN;
    for (const auto& p : t.map) c0 = std::min(c0, ax.index(p[0])), c1 = std::max(c1, ax.index(p[0]));
    N = std::max(N, c1 - c0);
  }
  // the tightest bounds: column = index + cOff, row = rOff - index (rows run north to south)
  long cOff = LONG_MIN, rOff = LONG_MIN;
  for (const auto& t : leaves)
    for (const auto& p : t.map) {
      cOff = std::max(cOff, t.x * N - ax.index(p[0]));
      rOff = std::max(rOff, t.y * N + ay.index(p[1]));
    }
  std::map<std::pair<int, int>, const Leaf*> byId;
  for (const auto& t : leaves) byId[{t.x, t.y}] = &t;
  Cracks out;
  for (const auto& t : leaves)
    for (int east = 0; east < 2; ++east) {
      auto it = byId.find({t.x + east, t.y + 1 - east});
      if (it == byId.end()) continue;
      const long shared = east ? (t.x + 1) * N : (t.y + 1) * N;
      const auto border = [&](const Leaf& l) {
        BorderLine line;
        std::vector<long> pos(l.map.size(), LONG_MIN);  // position along the border, LONG_MIN off it
        for (std::size_t v = 0; v < l.map.size(); ++v) {
          const long c = ax.index(l.map[v][0]) + cOff, r = rOff - ay.index(l.map[v][1]);
          if ((east ? c : r) == shared) pos[v] = east ? r : c;
        }
        for (std::size_t i = 0; i + 2 < l.indices.size(); i += 3)
          for (int k = 0; k < 3; ++k) {
            const std::uint32_t u = l.indices[i + std::size_t(k)], v = l.indices[i + std::size_t((k + 1) % 3)];
            if (pos[u] == LONG_MIN || pos[v] == LONG_MIN) continue;
            line.at[pos[u]] = l.map[u][2];
            line.at[pos[v]] = l.map[v][2];
            line.edges.insert({std::min(pos[u], pos[v]), std::max(pos[u], pos[v])});
          }
        return line;
      };
      const auto a = border(t), b = border(*it->second);
      ++out.pairs;
      // a vertex of one side where the other has surface but no vertex of the same height
      double gap = 0;
      bool differ = false;
      for (const auto& [one, other] : {std::pair{&a, &b}, std::pair{&b, &a}})
        for (const auto& [pos, z] : one->at) {
          const double h = surfaceAt(*other, pos);
          if (std::isnan(h)) continue;
          auto o = other->at.find(pos);
          if (o == other->at.end() || std::fabs(o->second - z) > 1e-4) differ = true;
          gap = std::max(gap, std::fabs(h - z));
        }
      if (!differ) continue;
      if (std::getenv("TG_CRACK_DEBUG")) {
        std::cerr << "pair (" << t.x << "," << t.y << ") east " << east << "\n A:";
        for (auto& [k, v] : a.at) std::cerr << " " << k;
        std::cerr << "\n B:";
        for (auto& [k, v] : b.at) std::cerr << " " << k;
        std::cerr << "\n";
      }
      ++out.mismatching;
      if (gap >= out.maxGap) {
        out.maxGap = gap;
        out.worst = "(" + std::to_string(t.x) + "," + std::to_string(t.y) + ")-(" + std::to_string(it->second->x) + "," +
                    std::to_string(it->second->y) + ")";
      }
    }
  return out;
}

// Per level (the leaves last), the cracks between its neighbouring tiles.
std::vector<Cracks> measureCracks(const fs::path& tilesetFile, const std::string& crs) {
  std::map<int, std::vector<Leaf>> levels;
  for (auto& t : readLeaves(tilesetFile, crs)) levels[t.level].push_back(std::move(t));
  std::vector<Cracks> out;
  for (const auto& [l, tiles] : levels) out.push_back(levelCracks(tiles));
  return out;
}

// Builds a 3DTILES output of an adaptive terrain of `dem` (acquired in `crs` when given).
fs::path buildTileset(const std::string& name, const fs::path& dem, const std::string& crs, double tileSize) {
  const fs::path dir = tg::test::scratchDir(name);
  const fs::path file = dir / "tiles.json";
  Json populate = {{"source", "Dem"}, {"id", "H"}};
  if (!crs.empty()) populate["crs"] = crs;
  const Json desc = {
      {"Sources", {{{"id", "Dem"}, {"type", "localAccess"}, {"path", dem.string()}}}},
      {"Populate", {populate}},
      {"Build", {{{"operation", "HeightMapToMesh"}, {"input", "H"}, {"id", "T"}, {"args", {{"mode", "adaptive"}, {"max_error", 0.5}}}}}},
      {"Outputs", {{{"format", "3DTILES"}, {"data", {"T"}}, {"file", "tiles/tileset.json"}, {"constraints", {{"tile_size", tileSize}}}}}}};
  std::ofstream(file) << desc.dump(2);
  tg::App app;
  tg::Diagnostics d;
  tg::App::BuildOptions opts;
  opts.threads = 2;
  app.build(file, dir, {}, d, opts);
  return dir / "tiles" / "tileset.json";
}

void expectNoCrack(const std::string& what, const std::vector<Cracks>& levels, std::size_t leafPairs) {
  ASSERT_GE(levels.size(), 2u);
  if (leafPairs) {
    EXPECT_EQ(levels.back().pairs, leafPairs);
  }
  EXPECT_GT(levels.back().pairs, 20u);
  for (std::size_t l = 0; l < levels.size(); ++l) {
    const Cracks& c = levels[l];
    EXPECT_EQ(c.mismatching, 0u) << what << " level " << l << ": max gap " << c.maxGap << " m at " << c.worst;
    std::cout << what << " level " << l << ": " << c.mismatching << " of " << c.pairs << " pairs differ, max gap " << c.maxGap << " m\n";
  }
}

TEST(TileCracks, NoDataNextToTileBordersLeavesNoCrack) {
  TG_REQUIRE_SHARED(dem, "devils_tower/devils_tower_ground_2m.tif");
  // 227 x 228 cells of 2 m, 32-cell leaves: 8 x 8 leaves, 2 x 8 x 7 neighbouring pairs
  expectNoCrack("devils_tower", measureCracks(buildTileset("tile_cracks_devils", dem, "", 64.0), "EPSG:32613"), 112);
}

TEST(TileCracks, ReprojectedDegreeDemLeavesNoCrack) {
  TG_REQUIRE_SHARED(dem, "khlong_toei/dem_nasa_1arcsec.tif");
  for (const double size : {250.0, 500.0}) {
    const std::string name = "khlong_toei (EPSG:4326 -> 32647), " + std::to_string(int(size)) + " m leaves";
    expectNoCrack(name, measureCracks(buildTileset("tile_cracks_khlong_" + std::to_string(int(size)), dem, "EPSG:32647", size), "EPSG:32647"), 0);
  }
}

// The GLTF output's N x M split: the same comparison between neighbouring files (their shared
// border: the extent edge in the index; positions along it in centimetres).
Cracks splitCracks(const fs::path& index) {
  std::ifstream in(index);
  const Json ix = Json::parse(in);
  const double ox = ix["origin"][0], oy = ix["origin"][1];
  const int cols = ix["columns"], rows = ix["rows"];
  std::map<std::pair<int, int>, Leaf> files;
  std::map<std::pair<int, int>, std::array<double, 4>> extents;
  for (const auto& t : ix["tiles"]) {
    const auto g = tg::test::readGltf(index.parent_path() / t["file"].get<std::string>());
    Leaf& f = files[{t["column"].get<int>(), t["row"].get<int>()}];
    extents[{t["column"].get<int>(), t["row"].get<int>()}] = t["extent"].get<std::array<double, 4>>();
    for (std::size_t mi = 0; mi < g.json["meshes"].size(); ++mi) {
      if (g.json["meshes"][mi]["name"] != "terrain") continue;
      const auto p = g.positions(static_cast<int>(mi), 0);
      const auto base = static_cast<std::uint32_t>(f.map.size());
      for (std::size_t v = 0; v < p.size() / 3; ++v) f.map.push_back({ox + p[3 * v], oy - p[3 * v + 2], p[3 * v + 1]});
      for (double i : g.indices(static_cast<int>(mi), 0)) f.indices.push_back(base + static_cast<std::uint32_t>(i));
    }
  }
  Cracks out;
  for (int ty = 0; ty < rows; ++ty)
    for (int tx = 0; tx < cols; ++tx)
      for (int east = 0; east < 2; ++east) {
        const std::pair<int, int> me{tx, ty}, other{tx + east, ty + 1 - east};
        if (!files.count(other)) continue;
        const double at = east ? extents[me][2] : extents[me][1];  // xmax, or ymin (south)
        const auto border = [&](const Leaf& l) {
          BorderLine line;
          const auto pos = [&](std::uint32_t v) {
            const double across = east ? l.map[v][0] : l.map[v][1], along = east ? l.map[v][1] : l.map[v][0];
            return std::fabs(across - at) < 1e-2 ? std::lround(along * 100) : LONG_MIN;
          };
          for (std::size_t i = 0; i + 2 < l.indices.size(); i += 3)
            for (int k = 0; k < 3; ++k) {
              const std::uint32_t u = l.indices[i + std::size_t(k)], v = l.indices[i + std::size_t((k + 1) % 3)];
              const long pu = pos(u), pv = pos(v);
              if (pu == LONG_MIN || pv == LONG_MIN) continue;
              line.at[pu] = l.map[u][2];
              line.at[pv] = l.map[v][2];
              line.edges.insert({std::min(pu, pv), std::max(pu, pv)});
            }
          return line;
        };
        const auto a = border(files[me]), b = border(files[other]);
        ++out.pairs;
        double gap = 0;
        bool differ = false;
        for (const auto& [one, two] : {std::pair{&a, &b}, std::pair{&b, &a}})
          for (const auto& [pos, z] : one->at) {
            const double h = surfaceAt(*two, pos);
            if (std::isnan(h)) continue;
            auto o = two->at.find(pos);
            if (o == two->at.end() || std::fabs(o->second - z) > 1e-4) differ = true;
            gap = std::max(gap, std::fabs(h - z));
          }
        if (differ) ++out.mismatching;
        out.maxGap = std::max(out.maxGap, gap);
      }
  return out;
}

TEST(TileCracks, GlbSplitNextToNoDataLeavesNoCrack) {
  TG_REQUIRE_SHARED(dem, "devils_tower/devils_tower_ground_2m.tif");
  const fs::path dir = tg::test::scratchDir("tile_cracks_split");
  for (const bool compress : {false, true}) {  // the split's files share one position grid when compressed
    const std::string split = compress ? "packed" : "split";
    const Json desc = {
        {"Sources", {{{"id", "Dem"}, {"type", "localAccess"}, {"path", dem.string()}}}},
        {"Populate", {{{"source", "Dem"}, {"id", "H"}}}},
        {"Build", {{{"operation", "HeightMapToMesh"}, {"input", "H"}, {"id", "T"}, {"args", {{"mode", "adaptive"}, {"max_error", 0.5}}}}}},
        {"Outputs",
         {{{"format", "GLTF"}, {"data", {"T"}}, {"file", split + "/theater.glb"},
           {"constraints", {{"tiles", {8, 8}}, {"max_error", 0.5}, {"compress", compress}}}}}}};
    std::ofstream(dir / (split + ".json")) << desc.dump(2);
    tg::App app;
    tg::Diagnostics d;
    app.build(dir / (split + ".json"), dir, {}, d);
    const Cracks c = splitCracks(dir / split / "theater_index.json");
    EXPECT_EQ(c.pairs, 112u);
    EXPECT_EQ(c.mismatching, 0u) << "max gap " << c.maxGap << " m (compress " << compress << ")";
    std::cout << "devils_tower split 8 x 8, compress " << compress << ": " << c.mismatching << " of " << c.pairs
              << " pairs differ, max gap " << c.maxGap << " m\n";
  }
}

}  // namespace
