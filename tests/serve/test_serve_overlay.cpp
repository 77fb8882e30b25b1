// The viewshed's draped overlay over HTTP (query/viewshed_overlay.hpp, issue 13): the GLB passes
// the Khronos validator; its vertices lie the lift over the full-resolution surface at the cell
// centres (over it everywhere once coarsened); its texture is green exactly at the answer's
// visible cells, red at its hidden ones within the radius, transparent outside; format=glb gives
// the same bytes; bad overlay parameters are 400s.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "geo/crs.hpp"
#include "query/viewshed_overlay.hpp"
#include "serve_helpers.hpp"
#include "support/cesium.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"

namespace tg::test {
namespace {

namespace fs = std::filesystem;

const query::TerrainSurface& surface() {
  static const query::TerrainSurface s(regionDem({}, 400, 400));
  return s;
}

struct Posted {
  int status = 0;
  Json json;
  std::string body;
};

Posted post(httplib::Client& c, const Json& body) {
  const auto r = c.Post("/viewshed", body.dump(), "application/json");
  if (!r) return {};
  return {r->status, Json::parse(r->body, nullptr, false), r->body};
}

// The GLB of an answer, written to `file`, and its texture decoded (RGBA).
struct Decoded {
  Gltf gltf;
  int w = 0, h = 0;
  std::vector<unsigned char> rgba;
};

Decoded decode(const Json& answer, const fs::path& file) {
  Decoded d;
  std::ofstream(file, std::ios::binary) << base64Decode(answer.at("overlay_glb_base64").get<std::string>());
  d.gltf = readGltf(file);
  d.rgba = imageRgba(d.gltf, 0, d.w, d.h);
  return d;
}

TEST(Serve, ViewshedOverlayDrapesTheAnswersCells) {
  RunningServer srv(surface(), {});
  auto c = srv.client();
  const GridGeometry& g = surface().raster().grid;
  const double x = g.x0 + 200.5, y = g.y0 - 190.5, radius = 60, lift = 0.25;
  const std::array<double, 3> origin = {g.x0 + 150, g.y0 - 150, 100};
  const Json body = {{"at", {x, y}}, {"radius", radius}, {"observer_height", 3}, {"overlay_origin", origin}, {"overlay_lift", lift}};
  const Posted a = post(c, body);
  ASSERT_EQ(a.status, 200) << a.body;
  const Json& o = a.json.at("overlay");
  EXPECT_EQ(o["stride"], 1);
  const fs::path dir = scratchDir("serve_overlay");
  const Decoded d = decode(a.json, dir / "overlay.glb");
  const ValidatorReport v = validateGltf(dir / "overlay.glb");
  EXPECT_EQ(v.errors, 0) << v.json.dump(1);
  EXPECT_EQ(v.warnings, 0) << v.json.dump(1);
  EXPECT_EQ(d.gltf.json["asset"]["extras"]["origin"][0].get<double>(), origin[0]);
  EXPECT_EQ(d.gltf.json["materials"][0]["alphaMode"], "BLEND");
  EXPECT_TRUE(d.gltf.json["materials"][0]["extensions"].contains("KHR_materials_unlit"));
  // every vertex: a cell centre of the box, `lift` over the surface there (glTF x east, y up, z -north)
  const std::vector<double> pos = d.gltf.positions();
  ASSERT_EQ(pos.size() / 3, o["vertices"].get<std::size_t>());
  ASSERT_EQ(pos.size() / 3, std::size_t(o["cells"][0].get<int>() * o["cells"][1].get<int>()));
  double worst = 0;
  for (std::size_t k = 0; k < pos.size(); k += 3) {
    const double X = origin[0] + pos[k], Y = origin[1] - pos[k + 2], Z = origin[2] + pos[k + 1];
    const double col = (X - g.x0) / g.dx - 0.5, row = (Y - g.y0) / g.dy - 0.5;
    ASSERT_NEAR(col, std::round(col), 1e-4) << "a vertex off the cell centres";
    ASSERT_NEAR(row, std::round(row), 1e-4);
    worst = std::max(worst, std::fabs(Z - (*surface().height(X, Y) + lift)));
  }
  EXPECT_LT(worst, 1e-3) << "metres between a vertex and the surface + lift";
  // the texture: one texel per cell of the box, green where the GeoTIFF says visible, red where
  // hidden within the radius, transparent outside
  ASSERT_EQ(d.w, o["cells"][0].get<int>());
  ASSERT_EQ(d.h, o["cells"][1].get<int>());
  const std::string tiff = base64Decode(a.json["geotiff_base64"].get<std::string>());
  std::ofstream(dir / "viewshed.tif", std::ios::binary) << tiff;
  query::QueryParams q;
  q.kind = "viewshed";
  q.at = {x, y};
  q.radius = radius;
  q.observerHeight = 3;
  const query::Answer lib = query::answer({"Dem", surface()}, q);
  const int c0 = o["first_cell"][0], r0 = o["first_cell"][1];
  std::size_t green = 0, red = 0, clear = 0, wrong = 0;
  for (int r = 0; r < d.h; ++r)
    for (int cc = 0; cc < d.w; ++cc) {
      const unsigned char* t = &d.rgba[(std::size_t(r) * std::size_t(d.w) + std::size_t(cc)) * 4];
      const int col = c0 + cc, row = r0 + r;
      const bool in = std::hypot(g.cellX(col) - x, g.cellY(row) - y) <= radius;
      const bool vis = lib.viewshed->pixels[std::size_t(row) * std::size_t(g.width) + std::size_t(col)] == 255;
      const auto is = [&](const std::array<std::uint8_t, 4>& k) { return t[0] == k[0] && t[1] == k[1] && t[2] == k[2] && t[3] == k[3]; };
      if (!in) (t[3] == 0 ? clear : wrong)++;
      else if (vis) (is(query::kOverlayVisible) ? green : wrong)++;
      else (is(query::kOverlayHidden) ? red : wrong)++;
    }
  EXPECT_EQ(wrong, 0u);
  EXPECT_EQ(green, o["visible_cells"].get<std::size_t>());
  EXPECT_EQ(green, a.json["visible_cells"].get<std::size_t>()) << "every visible cell is within the radius";
  EXPECT_EQ(red, o["hidden_cells"].get<std::size_t>());
  EXPECT_GT(green, 100u);
  EXPECT_GT(red, 100u);
  EXPECT_GT(clear, 100u);
  // format=glb: the same file
  Json glbBody = body;
  glbBody["format"] = "glb";
  const Posted b = post(c, glbBody);
  ASSERT_EQ(b.status, 200);
  EXPECT_EQ(b.body, base64Decode(a.json["overlay_glb_base64"].get<std::string>()));
}

TEST(Serve, ViewshedOverlayCoarsenedStaysOverTheSurface) {
  RunningServer srv(surface(), {});
  auto c = srv.client();
  const GridGeometry& g = surface().raster().grid;
  const double x = g.x0 + 200.5, y = g.y0 - 200.5;
  // 380 cells across: every 2nd centre, at the highest height of the centres around it
  const Posted a = post(c, {{"at", {x, y}}, {"radius", 190}, {"overlay", true}});
  ASSERT_EQ(a.status, 200) << a.body;
  const Json& o = a.json.at("overlay");
  EXPECT_EQ(o["stride"], 2);
  EXPECT_LE(o["vertices"].get<std::size_t>(), std::size_t(query::kOverlayMaxVertices * query::kOverlayMaxVertices));
  const fs::path dir = scratchDir("serve_overlay_coarse");
  const Decoded d = decode(a.json, dir / "overlay.glb");
  EXPECT_EQ(validateGltf(dir / "overlay.glb").errors, 0);
  // the frame: the observer's ground point by default; every vertex over the surface (+ lift)
  const Json& origin = o["origin"];
  EXPECT_DOUBLE_EQ(origin[2].get<double>(), *surface().height(x, y));
  const std::vector<double> pos = d.gltf.positions();
  double lowest = 1e300;
  for (std::size_t k = 0; k < pos.size(); k += 3) {
    const double X = origin[0].get<double>() + pos[k], Y = origin[1].get<double>() - pos[k + 2];
    lowest = std::min(lowest, origin[2].get<double>() + pos[k + 1] - *surface().height(X, Y));
  }
  EXPECT_GE(lowest, 0.5 - 1e-3) << "the default lift, over the surface";
}

TEST(Serve, ViewshedOverlayBadParametersAre400) {
  RunningServer srv(surface(), {});
  auto c = srv.client();
  const GridGeometry& g = surface().raster().grid;
  const Json at = {g.x0 + 200.5, g.y0 - 200.5};
  const auto expect400 = [&](const Json& body, const std::string& needle) {
    const Posted p = post(c, body);
    EXPECT_EQ(p.status, 400) << body.dump();
    EXPECT_NE(p.json.value("error", std::string()).find(needle), std::string::npos) << p.body;
  };
  expect400({{"at", at}, {"radius", 50}, {"overlay_origin", {1, 2}}}, "overlay_origin needs 3 numbers");
  expect400({{"at", at}, {"radius", 50}, {"overlay", true}, {"overlay_lift", -1}}, "overlay_lift -1 is not in 0..100");
  const auto ll = Transformer(surface().raster().crs, Crs::fromUser("EPSG:4326")).transform(at[0].get<double>(), at[1].get<double>());
  expect400({{"at", {ll[0], ll[1]}}, {"radius", 50}, {"overlay", true}, {"crs", "EPSG:4326"}}, "not projected");
  expect400({{"at", at}, {"radius", 50}, {"format", "png"}}, "\"tiff\" or \"glb\"");
  // and still serving
  EXPECT_EQ(post(c, {{"at", at}, {"radius", 50}, {"overlay", true}}).status, 200);
}

}  // namespace
}  // namespace tg::test
