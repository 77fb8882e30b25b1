// `theatergen serve` in-process (src/serve, issue 13): over the synthetic region's terrain, the
// answers equal the library's (height, ~1,000 sight lines single and batch, the viewshed file),
// the OpenAPI document lists every endpoint, files carry CORS and stay inside the folder, each
// malformed request is a 400 with a message while the server keeps serving, and 10,000 requests
// from 32 clients give no error and bounded memory.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <fstream>
#include <numbers>
#include <random>

#include "geo/crs.hpp"
#include "io/writers.hpp"
#include "query/answers.hpp"
#include "serve/endpoints.hpp"
#include "serve_helpers.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"

namespace tg::test {
namespace {

namespace fs = std::filesystem;
using query::Point3;
using query::TerrainSurface;

constexpr int kCells = 600;

const TerrainSurface& surface() {
  static const TerrainSurface s(regionDem({}, kCells, kCells));
  return s;
}

std::string pointText(double x, double y) { return std::to_string(x) + "," + std::to_string(y); }

// Random points over the terrain (inside the cell centres' span).
struct Points {
  std::mt19937_64 rng{13};
  std::uniform_real_distribution<double> u{0.5 + 1e-6, kCells - 0.5 - 1e-6};
  Point3 next(double above) {
    const GridGeometry& g = surface().raster().grid;
    const double x = g.x0 + u(rng), y = g.y0 - u(rng);
    return {x, y, *surface().height(x, y) + above};
  }
};

Json parsed(const httplib::Result& r) {
  EXPECT_TRUE(r) << "no answer";
  if (!r) return {};
  return Json::parse(r->body, nullptr, false);
}

void expectSameSight(const Json& j, const query::Sight& s, const std::string& what) {
  ASSERT_EQ(j.at("visible").get<bool>(), s.visible) << what;
  EXPECT_DOUBLE_EQ(j.at("length").get<double>(), s.length) << what;
  if (!s.visible) {
    const Json& p = j.at("obstruction").at("point");
    EXPECT_DOUBLE_EQ(p[0].get<double>(), s.obstruction.x) << what;
    EXPECT_DOUBLE_EQ(p[1].get<double>(), s.obstruction.y) << what;
    EXPECT_DOUBLE_EQ(j.at("obstruction").at("distance").get<double>(), s.distance) << what;
    EXPECT_EQ(j.at("obstruction").at("blocked_by").at("kind"), "terrain");
  }
}

TEST(Serve, HeightAndLineOfSightEqualTheLibrarys) {
  RunningServer srv(surface(), {});
  auto c = srv.client();
  Points pts;
  for (int i = 0; i < 200; ++i) {  // height: GET and POST
    const Point3 p = pts.next(0);
    const Json g = parsed(c.Get("/height?at=" + pointText(p.x, p.y)));
    ASSERT_TRUE(g.contains("height")) << g.dump();
    const double expected = *surface().height(std::stod(std::to_string(p.x)), std::stod(std::to_string(p.y)));
    EXPECT_DOUBLE_EQ(g["height"].get<double>(), expected);
    const Json post = parsed(c.Post("/height", Json{{"at", {p.x, p.y}}}.dump(), "application/json"));
    EXPECT_DOUBLE_EQ(post.at("height").get<double>(), *surface().height(p.x, p.y));
    EXPECT_EQ(post.at("terrain"), "Dem");
  }
  // 1,000 random sight lines 0..20 m above the surface: the batch and single requests
  std::vector<std::vector<double>> from, to;
  std::vector<Point3> a, b;
  std::uniform_real_distribution<double> uh(0, 20);
  for (int i = 0; i < 1000; ++i) {
    a.push_back(pts.next(uh(pts.rng)));
    b.push_back(pts.next(uh(pts.rng)));
    from.push_back({a.back().x, a.back().y, a.back().z});
    to.push_back({b.back().x, b.back().y, b.back().z});
  }
  std::vector<query::Sight> expected(a.size());
  surface().lineOfSight(a, b, expected, {}, 1);
  const Json batch = parsed(c.Post("/los/batch", Json{{"from", from}, {"to", to}}.dump(), "application/json"));
  ASSERT_EQ(batch.at("count"), 1000) << batch.dump().substr(0, 300);
  int visible = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    expectSameSight(batch["results"][i], expected[i], "batch line " + std::to_string(i));
    const Json one = parsed(c.Post("/los", Json{{"from", from[i]}, {"to", to[i]}}.dump(), "application/json"));
    expectSameSight(one, expected[i], "single line " + std::to_string(i));
    visible += expected[i].visible;
  }
  EXPECT_GT(visible, 50) << "both outcomes are common";
  EXPECT_LT(visible, 950);
  // GET, above the ground, with curvature: the library's answer for the same line
  query::SightOptions so;
  so.curvature = true;
  const Point3 p = pts.next(0), q = pts.next(0);
  const Json g = parsed(c.Get("/los?from=" + pointText(p.x, p.y) + ",2&to=" + pointText(q.x, q.y) + ",3&above_ground=true&curvature=true"));
  const double px = std::stod(std::to_string(p.x)), py = std::stod(std::to_string(p.y)), qx = std::stod(std::to_string(q.x)), qy = std::stod(std::to_string(q.y));
  expectSameSight(g, surface().lineOfSight({px, py, *surface().height(px, py) + 2}, {qx, qy, *surface().height(qx, qy) + 3}, so), "GET line");
  EXPECT_DOUBLE_EQ(g.at("curvature").get<double>(), 0.13);
}

TEST(Serve, ViewshedFileIsTheLibrarys) {
  RunningServer srv(surface(), {});
  auto c = srv.client();
  const GridGeometry& g = surface().raster().grid;
  const double x = g.x0 + 300.5, y = g.y0 - 280.5;
  const std::string body = Json{{"at", {x, y}}, {"radius", 250}, {"observer_height", 10}, {"target_height", 2}, {"format", "tiff"}}.dump();
  const auto tiff = c.Post("/viewshed", body, "application/json");
  ASSERT_TRUE(tiff);
  ASSERT_EQ(tiff->status, 200) << tiff->body;
  EXPECT_EQ(tiff->get_header_value("Content-Type"), "image/tiff");
  // the library's viewshed, through the same answer and writer
  query::QueryParams q;
  q.kind = "viewshed";
  q.at = {x, y};
  q.radius = 250;
  q.observerHeight = 10;
  q.targetHeight = 2;
  const query::Answer a = query::answer({"Dem", surface()}, q);
  const fs::path file = scratchDir("serve_viewshed") / "library.tif";
  writeImage(*a.viewshed, file);
  EXPECT_EQ(tiff->body, readFile(file)) << "the same GeoTIFF bytes";
  EXPECT_EQ(tiff->get_header_value("X-Visible-Cells"), std::to_string(a.json["visible_cells"].get<std::size_t>()));
  EXPECT_GT(a.json["visible_cells"].get<std::size_t>(), 1000u);
  EXPECT_LT(a.json["visible_cells"], a.json["tested_cells"]);
  // GET, JSON: the summary and the same file in base64
  const Json j = parsed(c.Get("/viewshed?at=" + pointText(x, y) + "&radius=250&observer_height=10&target_height=2"));
  EXPECT_EQ(j.at("visible_cells"), a.json["visible_cells"]);
  EXPECT_EQ(j.at("tested_cells"), a.json["tested_cells"]);
  EXPECT_EQ(base64Decode(j.at("geotiff_base64").get<std::string>()), readFile(file));
}

TEST(Serve, OpenApiDocumentListsEveryEndpointAndParameter) {
  RunningServer srv(surface(), {});
  auto c = srv.client();
  const Json doc = parsed(c.Get("/openapi.json"));
  ASSERT_TRUE(doc.is_object());
  EXPECT_EQ(doc.at("openapi").get<std::string>().substr(0, 2), "3.");
  for (const char* p : {"/height", "/los", "/los/batch", "/viewshed", "/distance", "/openapi.json", "/files/{path}"}) EXPECT_TRUE(doc["paths"].contains(p)) << p;
  EXPECT_FALSE(doc["paths"]["/los/batch"].contains("get")) << "a batch is POST only";
  for (const auto& e : serve::endpoints()) {
    const Json& post = doc["paths"][e.path]["post"]["requestBody"]["content"]["application/json"]["schema"];
    for (const auto& p : e.params) EXPECT_TRUE(post["properties"].contains(p.name)) << e.path << " " << p.name;
    EXPECT_TRUE(doc["paths"][e.path]["post"]["responses"].contains("400")) << e.path;
    const std::string ref = doc["paths"][e.path]["post"]["responses"]["200"]["content"]["application/json"]["schema"]["$ref"];
    EXPECT_TRUE(doc["components"]["schemas"].contains(ref.substr(ref.rfind('/') + 1))) << ref;
    if (e.get) {
      EXPECT_EQ(doc["paths"][e.path]["get"]["parameters"].size(), e.params.size()) << e.path;
    }
  }
}

TEST(Serve, FilesCarryCorsAndStayInsideTheFolder) {
  const fs::path dir = scratchDir("serve_files");
  fs::create_directories(dir / "out" / "tiles");
  std::ofstream(dir / "out" / "tiles" / "0_0.glb") << "glTF tile";
  std::ofstream(dir / "secret.txt") << "not to be served";
  fs::create_symlink(dir / "secret.txt", dir / "out" / "link.txt");
  RunningServer srv(surface(), dir / "out");
  auto c = srv.client();
  const auto tile = c.Get("/files/tiles/0_0.glb");
  ASSERT_TRUE(tile);
  EXPECT_EQ(tile->status, 200);
  EXPECT_EQ(tile->body, "glTF tile");
  EXPECT_EQ(tile->get_header_value("Access-Control-Allow-Origin"), "*");
  EXPECT_EQ(tile->get_header_value("Content-Type"), "model/gltf-binary");
  EXPECT_EQ(c.Get("/height?at=1840100,5170100")->get_header_value("Access-Control-Allow-Origin"), "*") << "answers too";
  const auto link = c.Get("/files/link.txt");
  ASSERT_TRUE(link);
  EXPECT_EQ(link->status, 403) << "a symbolic link out of the folder";
  EXPECT_EQ(link->body.find("not to be served"), std::string::npos);
  for (const char* path : {"/files/../secret.txt", "/files/tiles/../../secret.txt", "/files/%2e%2e/secret.txt", "/files/tiles"}) {
    const std::string r = rawRequest(srv.port, std::string("GET ") + path + " HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(r.rfind("HTTP/1.1 200", 0), std::string::npos) << path << ": " << r.substr(0, 80);
    EXPECT_EQ(r.find("not to be served"), std::string::npos) << path;
  }
  const auto pre = c.Options("/los");
  ASSERT_TRUE(pre);
  EXPECT_EQ(pre->status, 204);
  EXPECT_NE(pre->get_header_value("Access-Control-Allow-Methods").find("POST"), std::string::npos);
}

TEST(Serve, MalformedRequestsGetA400WithAMessageAndTheServerKeepsServing) {
  RunningServer srv(surface(), {});
  auto c = srv.client();
  const auto expect400 = [&](const httplib::Result& r, const std::string& needle, const std::string& what) {
    ASSERT_TRUE(r) << what;
    EXPECT_EQ(r->status, 400) << what << ": " << r->body;
    const Json j = Json::parse(r->body, nullptr, false);
    ASSERT_TRUE(j.is_object()) << what << ": " << r->body;
    EXPECT_NE(j.value("error", std::string()).find(needle), std::string::npos) << what << ": " << r->body;
    EXPECT_FALSE(j.value("hint", std::string()).empty()) << what << ": " << r->body;
    const auto ok = c.Get("/height?at=1840100,5170100");  // still serving
    ASSERT_TRUE(ok) << "after " << what;
    EXPECT_EQ(ok->status, 200) << "after " << what;
  };
  const std::string json = "application/json";
  expect400(c.Post("/los", "{\"from\": [1840100, 5170100, 2], ", json), "not valid JSON", "truncated JSON");
  expect400(c.Post("/height", "{\"at\": [NaN, 5170100]}", json), "not valid JSON", "NaN in JSON");
  expect400(c.Post("/height", "[1840100, 5170100]", json), "not an object", "an array body");
  expect400(c.Get("/height?at=nan,5170100"), "not finite", "NaN in a query string");
  expect400(c.Post("/height", "{\"at\": [1e999, 5170100]}", json), "not finite", "an infinite coordinate");
  expect400(c.Get("/height?at=1840100"), "needs 2 numbers", "one number");
  expect400(c.Get("/height?at=1840100,abc"), "not a number", "a word");
  expect400(c.Get("/height?at=1940100,5170100"), "outside the terrain", "outside the theater");
  expect400(c.Post("/los", Json{{"from", {1840100, 5170100, 2}}, {"to", {1840100, 4170100, 2}}}.dump(), json), "outside the terrain", "los outside");
  expect400(c.Get("/viewshed?at=1840300,5170300&radius=1e6"), "cells", "a huge radius");
  expect400(c.Get("/height?at=1840100,5170100&curvatur=true"), "unknown parameter 'curvatur'", "an unknown parameter");
  {
    const auto r = c.Get("/los?from=1840100,5170100,2&to=1840200,5170200,2&curvatur=true");
    EXPECT_NE(r->body.find("did you mean 'curvature'"), std::string::npos) << r->body;
  }
  expect400(c.Get("/los?from=1840100,5170100,2"), "needs 'to'", "a missing point");
  expect400(c.Post("/los", Json{{"from", {1840100, 5170100, "2"}}, {"to", {1840200, 5170200, 2}}}.dump(), json), "not a number", "a string coordinate");
  std::vector<std::vector<double>> many(10001, {1840100, 5170100, 2});
  expect400(c.Post("/los/batch", Json{{"from", many}, {"to", many}}.dump(), json), "more than 10000", "a batch over the cap");
  expect400(c.Post("/viewshed", Json{{"at", {1840300, 5170300}}, {"radius", 10}, {"format", "png"}}.dump(), json), "\"tiff\" or \"glb\"", "a bad format");
  // a body over the limit: answered from its Content-Length, before it is read
  const std::string big = rawRequest(srv.port, "POST /los/batch HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 100000000\r\nConnection: close\r\n\r\n{");
  EXPECT_EQ(big.rfind("HTTP/1.1 400", 0), 0u) << big.substr(0, 200);
  EXPECT_NE(big.find("over the limit"), std::string::npos) << big;
  // unknown paths: 404 with a hint
  const auto missing = c.Get("/heigth?at=1,2");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_NE(missing->body.find("did you mean '/height'"), std::string::npos) << missing->body;
  const auto wrongMethod = c.Get("/los/batch");
  ASSERT_TRUE(wrongMethod);
  EXPECT_EQ(wrongMethod->status, 405);
  EXPECT_NE(wrongMethod->body.find("POST a JSON object"), std::string::npos) << wrongMethod->body;
  EXPECT_EQ(c.Get("/height?at=1840100,5170100")->status, 200);
}

TEST(Serve, TenThousandRequestsFrom32ClientsWithoutErrorsOrMemoryGrowth) {
  RunningServer srv(surface(), {});
  std::atomic<int> errors{0}, answered{0};
  std::mutex m;
  std::string firstError;
  const auto load = [&](int total) {
    std::vector<std::thread> clients;
    for (int t = 0; t < 32; ++t)
      clients.emplace_back([&, t] {
        auto c = srv.client();
        Points pts;
        pts.rng.seed(std::uint64_t(t));
        for (int i = t; i < total; i += 32) {
          const Point3 a = pts.next(2), b = pts.next(2);
          const auto t0 = std::chrono::steady_clock::now();
          const auto r = i % 2 ? c.Get("/height?at=" + pointText(a.x, a.y))
                               : c.Post("/los", Json{{"from", {a.x, a.y, a.z}}, {"to", {b.x, b.y, b.z}}}.dump(), "application/json");
          if (r && r->status == 200) {
            ++answered;
            continue;
          }
          const std::lock_guard<std::mutex> lock(m);
          ++errors;
          firstError = (r ? "HTTP " + std::to_string(r->status) + " " + r->body : httplib::to_string(r.error())) + " after " +
                       std::to_string(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()) + " s, request " + std::to_string(i);
        }
      });
    for (auto& th : clients) th.join();
  };
  load(2000);  // warm-up: threads, connections, allocator arenas
  const long before = memoryKb();
  load(10000);
  const long after = memoryKb();
  EXPECT_EQ(errors, 0) << firstError;
  EXPECT_EQ(answered, 12000);
  std::cout << memoryMeasure() << " before " << before << " kB, after 10,000 requests " << after << " kB (" << (after - before) << " kB)\n";
  EXPECT_LT(after - before, 8 * 1024) << "kB of growth over 10,000 requests";
}

TEST(Serve, DistanceIsTheLibrarys) {
  RunningServer srv(surface(), {});
  auto c = srv.client();
  const GridGeometry& g = surface().raster().grid;
  const double ax = g.x0 + 100.25, ay = g.y0 - 120.5, bx = g.x0 + 260.75, by = g.y0 - 200.25;  // exact in 6 decimals
  query::QueryParams q;
  q.kind = "distance";
  q.from = {ax, ay};
  q.to = {bx, by};
  q.maxSlope = 20;
  const query::QueryLimits limits{4e6, 10000, ""};
  const Json lib = query::answer({"Dem", surface()}, q, limits).json;
  ASSERT_TRUE(lib.at("shortest").at("reachable").get<bool>()) << lib.at("shortest").dump();
  const Json get = parsed(c.Get("/distance?from=" + pointText(ax, ay) + "&to=" + pointText(bx, by) + "&max_slope=20"));
  EXPECT_EQ(get, lib) << get.dump().substr(0, 400);
  const Json post = parsed(c.Post("/distance", Json{{"from", {ax, ay}}, {"to", {bx, by}}, {"max_slope", 20}}.dump(), "application/json"));
  EXPECT_EQ(post, lib);
  // the OpenAPI document lists it with its parameters, GET and POST
  const Json doc = parsed(c.Get("/openapi.json"));
  const Json& item = doc.at("paths").at("/distance");
  ASSERT_TRUE(item.contains("get") && item.contains("post"));
  const Json& props = item.at("post").at("requestBody").at("content").at("application/json").at("schema").at("properties");
  for (const char* k : {"from", "to", "max_slope", "crs"}) EXPECT_TRUE(props.contains(k)) << k;
  EXPECT_TRUE(doc.at("components").at("schemas").contains("distance"));
  // bad requests: their 400s, named as over HTTP
  const std::string to = "&to=" + pointText(bx, by);
  for (const auto& [query, says] : {std::pair<std::string, std::string>{"from=nan,1" + to, "not finite"},
                                    {"from=" + pointText(ax, ay + 5000) + to, "outside the terrain"},
                                    {"from=" + pointText(ax, ay) + to + "&max_slope=90", "max_slope 90 is not between 0 and 90"},
                                    {"from=" + pointText(ax, ay) + to + "&max_slope=0", "max_slope 0"},
                                    {"from=" + pointText(ax, ay) + to + "&crs=EPSG:999999", "crs 'EPSG:999999'"}}) {
    const auto r = c.Get("/distance?" + query);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << query;
    EXPECT_NE(r->body.find(says), std::string::npos) << query << ": " << r->body;
  }
  // points in lon/lat: the same answer's lengths
  const Transformer toLonLat(surface().raster().crs, Crs::fromUser("EPSG:4326"));
  const auto la = toLonLat.transform(ax, ay), lb = toLonLat.transform(bx, by);
  const Json ll = parsed(c.Post("/distance", Json{{"from", {la[0], la[1]}}, {"to", {lb[0], lb[1]}}, {"max_slope", 20}, {"crs", "EPSG:4326"}}.dump(), "application/json"));
  EXPECT_NEAR(ll.at("straight").at("length").get<double>(), lib.at("straight").at("length").get<double>(), 1e-6);
  EXPECT_EQ(ll.at("input").at("crs"), "EPSG:4326");
  // and the answer's points back in lon/lat: the start is the point given
  EXPECT_NEAR(ll.at("in_asked_crs").at("from")[0].get<double>(), la[0], 1e-9);
  EXPECT_NEAR(ll.at("in_asked_crs").at("from")[1].get<double>(), la[1], 1e-9);
  EXPECT_EQ(ll.at("in_asked_crs").at("path").size(), ll.at("path").at("geometry").at("coordinates").size());
}

}  // namespace
}  // namespace tg::test
