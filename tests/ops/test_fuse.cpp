// fuseElevation (src/ops/fuse_elevation.cpp, src/terrain/fuse.hpp): the distance transform
// against brute force; then Khlong Toei's DEM (EPSG:4326, 1", 52 % NoData outside the district)
// filled from a second raster the test makes with GDAL: the DEM with its holes interpolated
// (gdal_fillnodata), warped by gdalwarp to UTM 47N at 40 m, raised 2 m, with a hole of its own.
// Checked at every cell: no NoData left where either raster has data, the source id, the filled
// heights (vs gdalwarp's bilinear resampling of the second raster onto the DEM's grid), and with
// blending the seam values between the two sources; then `check`
// naming the block, id and key of bad arguments.
#include <gtest/gtest.h>

#include <gdal.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>

#include "cli/app.hpp"
#include "geo/crs.hpp"
#include "io/sources.hpp"
#include "io/writers.hpp"
#include "support/support.hpp"
#include "terrain/fuse.hpp"

namespace fs = std::filesystem;
using namespace tg;
using nlohmann::json;

namespace {

TEST(FuseElevation, DistanceTransformMatchesBruteForce) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 6; ++trial) {
    const int w = 5 + trial * 7, h = 3 + trial * 5;
    const double hx = 1.0 + trial * 0.7, hy = 2.5 - trial * 0.3;
    std::vector<bool> site(static_cast<std::size_t>(w * h));
    for (std::size_t i = 0; i < site.size(); ++i) site[i] = rng() % 9 == 0;
    std::vector<double> d2;
    std::vector<std::size_t> nearest;
    distanceTransform(w, h, hx, hy, site, d2, nearest);
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c) {
        double best = INFINITY;
        for (int rr = 0; rr < h; ++rr)
          for (int cc = 0; cc < w; ++cc)
            if (site[static_cast<std::size_t>(rr * w + cc)])
              best = std::min(best, (c - cc) * (c - cc) * hx * hx + (r - rr) * (r - rr) * hy * hy);
        const std::size_t i = static_cast<std::size_t>(r * w + c);
        if (std::isinf(best)) {
          EXPECT_TRUE(std::isinf(d2[i]));
          EXPECT_EQ(nearest[i], SIZE_MAX);
          continue;
        }
        EXPECT_NEAR(d2[i], best, 1e-9 * (1 + best)) << trial << " " << c << "," << r;
        ASSERT_LT(nearest[i], site.size());
        EXPECT_TRUE(site[nearest[i]]);
        const int nc = static_cast<int>(nearest[i] % w), nr = static_cast<int>(nearest[i] / w);
        EXPECT_NEAR((c - nc) * (c - nc) * hx * hx + (r - nr) * (r - nr) * hy * hy, best, 1e-9 * (1 + best));
      }
  }
}

ElevationRaster flat(int w, int h, double x0, double y0, double cell, float z) {
  ElevationRaster r;
  r.grid = {w, h, x0, y0, cell, -cell};
  r.crs = Crs::fromUser("EPSG:3946");
  r.z.assign(static_cast<std::size_t>(w) * h, z);
  return r;
}

TEST(FuseElevation, PriorityUnitsBlendAndResampling) {
  // Base 20 x 10 cells of 1 m, NoData in its east half; fill 1 (feet) covers the north half,
  // fill 2 everything.
  ElevationRaster base = flat(20, 10, 0, 10, 1, 10.0f);
  for (int r = 0; r < 10; ++r)
    for (int c = 10; c < 20; ++c) base.z[static_cast<std::size_t>(r) * 20 + c] = NAN;
  ElevationRaster feet = flat(40, 10, 0, 10, 0.5, 100.0f);  // rows of 0.5 m: y 10 .. 5
  feet.verticalUnit = 0.3048;
  const ElevationRaster low = flat(30, 30, -5, 15, 1, 50.0f);
  FuseOptions o;
  FuseResult r = fuseElevation(base, {&feet, &low}, o);
  ASSERT_EQ(r.cellsPerSource.size(), 3u);
  EXPECT_EQ(r.cellsPerSource[0], 100u);
  EXPECT_EQ(r.cellsPerSource[1], 50u);
  EXPECT_EQ(r.cellsPerSource[2], 50u);
  EXPECT_EQ(r.noDataCells, 0u);
  EXPECT_DOUBLE_EQ(r.filledShare(), 0.5);
  EXPECT_FLOAT_EQ(r.heights.at(3, 7), 10.0f);
  EXPECT_FLOAT_EQ(r.heights.at(15, 2), 30.48f);  // 100 ft
  EXPECT_FLOAT_EQ(r.heights.at(15, 8), 50.0f);
  EXPECT_EQ(r.sources.at(3, 7), 0.0f);
  EXPECT_EQ(r.sources.at(15, 2), 1.0f);
  EXPECT_EQ(r.sources.at(15, 8), 2.0f);
  // Blending over 3 m: the base's cells 1, 2 m from the filled half mix 1/3, 2/3 of themselves
  // with the source filling next to them (feet in the north, fill 2 in the south); fill 1's
  // cells next to fill 2's region mix with it; fill 2 is unchanged.
  o.blendMetres = 3;
  r = fuseElevation(base, {&feet, &low}, o);
  EXPECT_NEAR(r.heights.at(9, 1), 10.0 / 3 + 30.48 * 2 / 3, 1e-4);
  EXPECT_NEAR(r.heights.at(8, 1), 10.0 * 2 / 3 + 30.48 / 3, 1e-4);
  EXPECT_FLOAT_EQ(r.heights.at(6, 1), 10.0f);
  EXPECT_NEAR(r.heights.at(9, 8), 10.0 / 3 + 50.0 * 2 / 3, 1e-4);
  EXPECT_NEAR(r.heights.at(15, 4), 30.48 / 3 + 50.0 * 2 / 3, 1e-4);
  EXPECT_FLOAT_EQ(r.heights.at(15, 5), 50.0f);
  EXPECT_EQ(r.sources.at(9, 1), 0.0f);  // ids unchanged by blending
  EXPECT_EQ(r.sources.at(15, 4), 1.0f);
  EXPECT_THROW(fuseElevation(base, {&low}, FuseOptions{-1.0, FuseResampling::Bilinear}), Error);

  // Resampling a plane from a coarser, shifted grid: bilinear is exact inside, nearest is the
  // cell under the point; next to a hole bilinear falls back to that cell.
  ElevationRaster plane = flat(8, 6, -0.3, 10.4, 2.5, 0.0f);
  for (int rr = 0; rr < 6; ++rr)
    for (int c = 0; c < 8; ++c)
      plane.z[static_cast<std::size_t>(rr) * 8 + c] = static_cast<float>(3 * plane.grid.cellX(c) - 2 * plane.grid.cellY(rr));
  const auto bil = resampleOnto(base, plane, FuseResampling::Bilinear);
  const auto near = resampleOnto(base, plane, FuseResampling::Nearest);
  const double x = base.grid.cellX(7), y = base.grid.cellY(4);
  EXPECT_NEAR(bil[4 * 20 + 7], 3 * x - 2 * y, 1e-4);
  const int pc = static_cast<int>((x + 0.3) / 2.5), pr = static_cast<int>((10.4 - y) / 2.5);
  EXPECT_FLOAT_EQ(near[4 * 20 + 7], plane.at(pc, pr));
  ASSERT_EQ(pc, 3);  // the four centres around the point: columns 2, 3, rows 1, 2
  ASSERT_EQ(pr, 1);
  plane.z[static_cast<std::size_t>(pr + 1) * 8 + pc - 1] = NAN;
  EXPECT_FLOAT_EQ(resampleOnto(base, plane, FuseResampling::Bilinear)[4 * 20 + 7], plane.at(pc, pr));
}

std::string num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.12f", v);
  return b;
}

ElevationRaster load(const fs::path& file) {
  SourceDecl s;
  s.id = "s";
  s.path = file;
  s.pointer = "/Sources/0";
  AcquisitionDecl a;
  a.id = "a";
  a.source = "s";
  return *std::get<std::shared_ptr<const ElevationRaster>>(acquire(a, s));
}

struct Khlong {
  fs::path dir, description;
  ElevationRaster base, second, back;  // the DEM; the UTM raster with its hole; that resampled by GDAL onto the DEM's grid
};

Khlong makeKhlong(const fs::path& dem, const std::string& name) {
  Khlong k;
  k.dir = tg::test::scratchDir(name);
  k.base = load(dem);
  // The second raster: the DEM with its NoData interpolated by GDAL (gdal_fillnodata), warped to
  // UTM 47N at 40 m (exact transformation, -et 0), raised 2 m, with a hole of its own.
  std::string out;
  int rc = tg::test::run({"gdal_fillnodata.py", "-q", "-md", "400", "-si", "2", dem.string(), (k.dir / "filled.tif").string()}, &out);
  EXPECT_EQ(rc, 0) << out;
  rc = tg::test::run({"gdalwarp", "-q", "-overwrite", "-et", "0", "-t_srs", "EPSG:32647", "-tr", "40", "40", "-r", "bilinear",
                      "-dstnodata", "-9999", (k.dir / "filled.tif").string(), (k.dir / "warped.tif").string()},
                     &out);
  EXPECT_EQ(rc, 0) << out;
  k.second = load(k.dir / "warped.tif");
  const GridGeometry& g = k.second.grid;
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      float& z = k.second.z[static_cast<std::size_t>(r) * g.width + c];
      const bool hole = c >= g.width / 4 && c < g.width / 2 && r >= g.height / 3 && r < g.height * 2 / 3;
      z = hole ? NAN : z + 2.0f;
    }
  writeElevationGeoTiff(k.second, k.dir / "second.tif");
  // GDAL's own resampling of it onto the DEM's grid: the reference for the filled heights.
  const Extent e = k.base.grid.extent();
  rc = tg::test::run({"gdalwarp", "-q", "-overwrite", "-et", "0", "-t_srs", "EPSG:4326", "-te", num(e.xmin), num(e.ymin), num(e.xmax), num(e.ymax), "-ts", std::to_string(k.base.grid.width),
                      std::to_string(k.base.grid.height), "-r", "bilinear", "-dstnodata", "-9999", (k.dir / "second.tif").string(),
                      (k.dir / "back.tif").string()},
                     &out);
  EXPECT_EQ(rc, 0) << out;
  k.back = load(k.dir / "back.tif");
  const json args0 = {{"fill_from", {"Second"}}};
  json blend = args0, sources = args0;
  blend["blend"] = 150;
  sources["result"] = "sources";
  const json d = {
      {"Sources", {{{"id", "Dem"}, {"type", "localAccess"}, {"path", dem.string()}},
                   {{"id", "Utm"}, {"type", "localAccess"}, {"path", (k.dir / "second.tif").string()}}}},
      {"Populate", {{{"source", "Dem"}, {"id", "Base"}}, {{"source", "Utm"}, {"id", "Second"}}}},
      {"Build",
       {{{"operation", "fuseElevation"}, {"input", "Base"}, {"id", "Fused"}, {"args", args0}},
        {{"operation", "fuseElevation"}, {"input", "Base"}, {"id", "Blended"}, {"args", blend}},
        {{"operation", "fillNoData"}, {"input", "Base"}, {"id", "Sources"}, {"args", sources}},
        {{"operation", "HeightMapToMesh"}, {"input", "Blended"}, {"id", "Terrain"}}}},
      {"Outputs", {{{"format", "GLTF"}, {"data", {"Terrain"}}, {"file", "fused.glb"}}}}};
  k.description = k.dir / "fuse.json";
  std::ofstream(k.description) << d.dump(2);
  return k;
}

ElevationRaster evaluate(const Khlong& k, const std::string& id, Diagnostics& diags) {
  App app;
  const DataValue v = app.evaluate(k.description, id, {}, diags, App::BuildOptions{});
  return *std::get<std::shared_ptr<const ElevationRaster>>(v);
}

TEST(FuseElevation, KhlongToeiFilledFromAUtmRaster) {
  TG_REQUIRE_SHARED(dem, "khlong_toei/dem_nasa_1arcsec.tif");
  const Khlong k = makeKhlong(dem, "fuse_khlong");
  Diagnostics diags;
  const ElevationRaster fused = evaluate(k, "Fused", diags);
  const ElevationRaster src = evaluate(k, "Sources", diags);
  const ElevationRaster blended = evaluate(k, "Blended", diags);
  const GridGeometry& g = k.base.grid;
  ASSERT_EQ(fused.grid.width, g.width);
  ASSERT_EQ(fused.z.size(), g.cells());
  ASSERT_EQ(src.z.size(), g.cells());
  EXPECT_TRUE(fused.crs.equivalentTo(k.base.crs));
  // The filled share is reported, in a note of the node.
  bool noted = false;
  for (const auto& d : diags.items())
    noted = noted || (d.severity == Severity::Note && d.id == "Fused" && d.message.find("filled") != std::string::npos);
  EXPECT_TRUE(noted) << diags.format();

  // Where the second raster has data at each base cell centre: the cell of the UTM grid under it.
  const Transformer tr(k.base.crs, k.second.crs);
  const GridGeometry& s = k.second.grid;
  std::size_t baseValid = 0, filled = 0, none = 0, plain = 0, wrong = 0;
  double worstGdal = 0;
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * g.width + c;
      const auto p = tr.transform(g.cellX(c), g.cellY(r));
      const double fc = (p[0] - s.x0) / s.dx, fr = (p[1] - s.y0) / s.dy;
      const bool inside = fc >= 0 && fr >= 0 && fc < s.width && fr < s.height;
      const bool second = inside && k.second.valid(static_cast<int>(fc), static_cast<int>(fr));
      const bool first = k.base.valid(c, r);
      const float id = src.z[i];
      if (first) {
        ++baseValid;
        wrong += !(id == 0.0f) || fused.z[i] != k.base.z[i];
      } else if (second) {
        ++filled;
        wrong += !(id == 1.0f) || std::isnan(fused.z[i]);
        // Against GDAL's resampling where the 3 x 3 UTM cells around the point hold data (GDAL
        // and theatergen differ only in what they do next to holes).
        bool interior = true;
        for (int dr = -1; dr <= 1 && interior; ++dr)
          for (int dc = -1; dc <= 1 && interior; ++dc) {
            const int cc = static_cast<int>(fc) + dc, rr = static_cast<int>(fr) + dr;
            interior = cc >= 0 && rr >= 0 && cc < s.width && rr < s.height && k.second.valid(cc, rr);
          }
        if (interior && k.back.valid(c, r) && !std::isnan(fused.z[i])) {
          ++plain;
          worstGdal = std::max(worstGdal, static_cast<double>(std::abs(fused.z[i] - k.back.z[i])));
        }
      } else {
        ++none;
        wrong += !std::isnan(id) || !std::isnan(fused.z[i]);
      }
    }
  std::cout << "[ measure ] khlong_toei " << g.width << " x " << g.height << ": " << baseValid << " DEM cells, " << filled
            << " filled from the UTM raster, " << none << " left NoData (its hole, outside it); filled heights vs gdalwarp's bilinear "
            << plain << " cells: max " << worstGdal << " m; cells disagreeing with the reference: " << wrong << "\n";
  EXPECT_EQ(wrong, 0u);
  EXPECT_GT(filled, g.cells() / 4);  // the DEM is 52 % NoData; the hole takes a part
  EXPECT_GT(none, 100u);
  EXPECT_GT(plain, filled / 2);
  EXPECT_LT(worstGdal, 2e-3);

  // Blending over 150 m: beyond it the DEM is untouched; within, every value lies between the DEM
  // and the UTM raster there, and the step across the seam shrinks.
  const std::vector<float> other = resampleOnto(k.base, k.second, FuseResampling::Bilinear);
  const auto cell = cellSizeMetres(k.base);
  std::vector<bool> site(g.cells());
  for (std::size_t i = 0; i < site.size(); ++i) site[i] = src.z[i] == 1.0f;
  std::vector<double> d2;
  std::vector<std::size_t> nearest;
  distanceTransform(g.width, g.height, cell[0], cell[1], site, d2, nearest);
  std::size_t mixed = 0, outside = 0, moved = 0;
  for (std::size_t i = 0; i < g.cells(); ++i) {
    if (src.z[i] != 0.0f) {
      outside += !(std::isnan(blended.z[i]) ? std::isnan(fused.z[i]) : blended.z[i] == fused.z[i]);
      continue;
    }
    if (std::sqrt(d2[i]) >= 150.0 || std::isnan(other[i])) {
      outside += blended.z[i] != k.base.z[i];
      continue;
    }
    ++mixed;
    const float lo = std::min(k.base.z[i], other[i]), hi = std::max(k.base.z[i], other[i]);
    outside += !(blended.z[i] >= lo && blended.z[i] <= hi);
    moved += std::abs(blended.z[i] - k.base.z[i]) > 0.5f;
  }
  double stepSharp = 0, stepBlend = 0;
  std::size_t pairs = 0;
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c + 1 < g.width; ++c) {
      const std::size_t a = static_cast<std::size_t>(r) * g.width + c, b = a + 1;
      if (!((src.z[a] == 0.0f && src.z[b] == 1.0f) || (src.z[a] == 1.0f && src.z[b] == 0.0f))) continue;
      ++pairs;
      stepSharp += std::abs(fused.z[a] - fused.z[b]);
      stepBlend += std::abs(blended.z[a] - blended.z[b]);
    }
  std::cout << "[ measure ] blend 150 m: " << mixed << " DEM cells mixed, " << moved << " moved by > 0.5 m; mean step across "
            << pairs << " east-west seams " << stepSharp / pairs << " m without blending, " << stepBlend / pairs << " m with\n";
  EXPECT_EQ(outside, 0u);
  EXPECT_GT(mixed, 500u);
  EXPECT_GT(moved, 100u);
  ASSERT_GT(pairs, 50u);
  EXPECT_LT(stepBlend, 0.5 * stepSharp);
}

// The source-id raster written by a GEOTIFF output and read back with GDAL: its grid is the DEM's
// and at sample cells it holds 0 (the DEM has data), 1 (filled from the UTM raster) and NoData
// (neither has data), as the evaluated raster says.
TEST(FuseElevation, SourceIdRasterWrittenAsGeoTiff) {
  TG_REQUIRE_SHARED(dem, "khlong_toei/dem_nasa_1arcsec.tif");
  const Khlong k = makeKhlong(dem, "fuse_geotiff");
  json d = json::parse(std::ifstream(k.description));
  d["Outputs"] = {{{"format", "GEOTIFF"}, {"data", {"Sources"}}, {"file", "sources.tif"}}};
  const fs::path desc = k.dir / "geotiff.json";
  std::ofstream(desc) << d.dump(2);
  App app;
  Diagnostics diags;
  const auto report = app.build(desc, k.dir / "out", {}, diags);
  ASSERT_EQ(report.outputs.size(), 1u);
  const ElevationRaster src = evaluate(k, "Sources", diags);
  GDALAllRegister();
  GDALDatasetH ds = GDALOpen((k.dir / "out" / "sources.tif").c_str(), GA_ReadOnly);
  ASSERT_TRUE(ds);
  const GridGeometry& g = k.base.grid;
  EXPECT_EQ(GDALGetRasterXSize(ds), g.width);
  EXPECT_EQ(GDALGetRasterYSize(ds), g.height);
  double gt[6];
  ASSERT_EQ(GDALGetGeoTransform(ds, gt), CE_None);
  EXPECT_NEAR(gt[0], g.x0, 1e-9);
  EXPECT_NEAR(gt[3], g.y0, 1e-9);
  EXPECT_NEAR(gt[1], g.dx, 1e-12);
  EXPECT_TRUE(Crs::fromUser(GDALGetProjectionRef(ds)).equivalentTo(k.base.crs));
  // the lineage, as a GLB keeps it in asset.extras: the description and the fusion node with its inputs
  const char* item = GDALGetMetadataItem(ds, "THEATERGEN", nullptr);
  ASSERT_TRUE(item) << "no THEATERGEN metadata item";
  const json lineage = json::parse(item);
  EXPECT_EQ(lineage.value("description", ""), "geotiff.json");
  ASSERT_TRUE(lineage["data"].contains("Sources")) << lineage.dump();
  const json& chain = lineage["data"]["Sources"]["lineage"];
  ASSERT_GE(chain.size(), 2u) << lineage.dump();  // the id, then what it is made from
  EXPECT_EQ(chain[0], "Sources");
  EXPECT_FALSE(lineage["data"]["Sources"]["source_files"].empty()) << lineage.dump();
  const char* software = GDALGetMetadataItem(ds, "TIFFTAG_SOFTWARE", nullptr);
  EXPECT_STREQ(software ? software : "", "theatergen");
  GDALRasterBandH band = GDALGetRasterBand(ds, 1);
  int hasNoData = 0;
  const double nodata = GDALGetRasterNoDataValue(band, &hasNoData);
  EXPECT_TRUE(hasNoData);
  std::size_t counts[3] = {0, 0, 0}, checked = 0, wrong = 0;
  for (int r = 0; r < g.height; r += 3)
    for (int c = 0; c < g.width; c += 3) {
      float v = 0;
      ASSERT_EQ(GDALRasterIO(band, GF_Read, c, r, 1, 1, &v, 1, 1, GDT_Float32, 0, 0), CE_None);
      const float want = src.at(c, r);
      ++checked;
      if (std::isnan(want)) {
        wrong += v != nodata;
        ++counts[2];
      } else {
        wrong += v != want;
        ++counts[want == 0.0f ? 0 : 1];
        if (k.base.valid(c, r)) wrong += v != 0.0f;  // the DEM's own cells come from it
      }
    }
  GDALClose(ds);
  std::cout << "[ measure ] sources.tif read back at " << checked << " cells: " << counts[0] << " from the DEM, " << counts[1]
            << " filled, " << counts[2] << " NoData; disagreeing " << wrong << "\n";
  EXPECT_EQ(wrong, 0u);
  EXPECT_GT(counts[0], 100u);
  EXPECT_GT(counts[1], 100u);
  EXPECT_GT(counts[2], 0u);
}

TEST(FuseElevation, CheckNamesBadArguments) {
  TG_REQUIRE_SHARED(dem, "khlong_toei/dem_nasa_1arcsec.tif");
  TG_REQUIRE_SHARED(water, "khlong_toei/water_overture.geojson");
  const fs::path dir = tg::test::scratchDir("fuse_check");
  const json d = {
      {"Sources", {{{"id", "Dem"}, {"type", "localAccess"}, {"path", dem.string()}},
                   {{"id", "Water"}, {"type", "localAccess"}, {"path", water.string()}}}},
      {"Populate", {{{"source", "Dem"}, {"id", "Base"}}, {{"source", "Water"}, {"id", "Rivers"}}}},
      {"Build",
       {{{"operation", "fuseElevation"}, {"input", "Base"}, {"id", "Fused"},
         {"args", {{"fill_from", {"Base", "Rivers"}}, {"blend", -5}, {"resampling", "cubic"}}}},
        {{"operation", "HeightMapToMesh"}, {"input", "Fused"}, {"id", "Terrain"}}}},
      {"Outputs", {{{"format", "GLTF"}, {"data", {"Terrain"}}, {"file", "fused.glb"}}}}};
  std::ofstream(dir / "bad.json") << d.dump(2);
  App app;
  Diagnostics diags;
  (void)app.check(dir / "bad.json", {}, diags);
  auto has = [&](const std::string& pointer, const std::string& words) {
    for (const auto& x : diags.items())
      if (x.severity == Severity::Error && x.pointer == pointer && x.id == "Fused" && x.message.find(words) != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(has("/Build/0/args/fill_from/1", "elevation")) << diags.format();
  EXPECT_TRUE(has("/Build/0/args/blend", "-5")) << diags.format();
  EXPECT_TRUE(has("/Build/0/args/resampling", "cubic")) << diags.format();
  EXPECT_FALSE(has("/Build/0/args/fill_from/0", "")) << diags.format();  // an elevation raster is fine
  EXPECT_EQ(diags.errorCount(), 3u) << diags.format();
}

}  // namespace
