// Geoserver sources (src/io/ows, src/io/http) against real OGC servers on 127.0.0.1, started
// once for this test binary: MapServer (Debian cgi-mapserver) behind lighttpd (scripts/ows-server.sh)
// serving the synthetic region and the taunton set as WMS/WFS/WCS, PyWPS for WPS, and a
// fault-injecting HTTP server (tests/io/fault_server.py). Results are compared with reading the
// same files locally through acquire.
#include <gtest/gtest.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <thread>

#include "cli/app.hpp"
#include "geo/crs.hpp"
#include "io/http.hpp"
#include "io/ows.hpp"
#include "io/sources.hpp"
#include "io_test_helpers.hpp"
#include "synth/region.hpp"

extern char** environ;

namespace tg::test {
namespace {

namespace fs = std::filesystem;

RegionOptions serverRegion() {  // what scripts/ows-server.sh generates
  RegionOptions o;
  o.width = o.height = 1000;
  o.resolution = 2;
  o.orthoResolution = 1;
  o.lasDensity = 0;
  return o;
}

std::size_t lineCount(const fs::path& p) {
  std::ifstream in(p);
  std::size_t n = 0;
  std::string line;
  while (std::getline(in, line)) ++n;
  return n;
}

struct Servers {
  fs::path dir, region;
  std::string owsUrl, wpsUrl, faultUrl;
  fs::path requestLog, faultLog, wpsLog;  // requestLog: one line per MapServer request
  bool taunton = false;
  pid_t faultPid = -1;
  std::string skip;  // why the servers could not be started (tests skip)
};
Servers* g = nullptr;

class OwsEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    g = new Servers;
    for (const char* p : {"/usr/lib/cgi-bin/mapserv", "/usr/sbin/lighttpd", "/usr/bin/python3"})
      if (!fs::exists(p)) {
        g->skip = std::string(p) + " is missing (scripts/setup.sh installs cgi-mapserver, lighttpd, python3-pywps)";
        return;
      }
    g->dir = scratchDir("ows_servers");
    g->region = g->dir / "region";
    generateRegion(serverRegion(), g->region);
    std::vector<std::string> argv = {"bash", (sourceDir() / "scripts/ows-server.sh").string(), "start", g->dir.string()};
    if (auto shared = sharedData("taunton/dtm.tif")) {
      argv.push_back("--shared");
      argv.push_back(shared->parent_path().parent_path().string());
      g->taunton = true;
    }
    std::string out;
    if (run(argv, &out) != 0) {
      g->skip = "scripts/ows-server.sh failed: " + out;
      ADD_FAILURE() << g->skip;
      return;
    }
    std::ifstream env(g->dir / "ows.env");
    std::string line;
    while (std::getline(env, line)) {
      if (line.rfind("OWS_URL=", 0) == 0) g->owsUrl = line.substr(8);
      if (line.rfind("WPS_URL=", 0) == 0) g->wpsUrl = line.substr(8);
    }
    g->requestLog = g->dir / "requests.log";
    g->wpsLog = g->dir / "wps" / "wps.log";

    // The fault server.
    const fs::path portFile = g->dir / "fault.port";
    g->faultLog = g->dir / "fault.log";
    std::vector<std::string> fargv = {"/usr/bin/python3", (sourceDir() / "tests/io/fault_server.py").string(), "--port-file",
                                      portFile.string(), "--log", g->faultLog.string()};
    std::vector<char*> args;
    for (auto& a : fargv) args.push_back(a.data());
    args.push_back(nullptr);
    if (posix_spawn(&g->faultPid, args[0], nullptr, nullptr, args.data(), environ) != 0) {
      g->skip = "cannot start the fault server";
      ADD_FAILURE() << g->skip;
      return;
    }
    for (int i = 0; i < 100 && !fs::exists(portFile); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    g->faultUrl = "http://127.0.0.1:" + readFile(portFile);
  }
  void TearDown() override {
    if (!g) return;
    if (!g->dir.empty()) run({"bash", (sourceDir() / "scripts/ows-server.sh").string(), "stop", g->dir.string()});
    if (g->faultPid > 0) {
      kill(g->faultPid, SIGTERM);
      int status = 0;
      waitpid(g->faultPid, &status, 0);
    }
    delete g;
    g = nullptr;
  }
};

const auto* const registered = ::testing::AddGlobalTestEnvironment(new OwsEnvironment);

#define REQUIRE_SERVERS() \
  if (!g || !g->skip.empty()) GTEST_SKIP() << (g ? g->skip : "no servers")

SourceDecl remote(const std::string& id, const std::string& url, const std::string& protocol, Json args = Json::object()) {
  SourceDecl s;
  s.id = id;
  s.type = SourceDecl::Type::Geoserver;
  s.url = url;
  s.protocol = protocol;
  s.args = std::move(args);
  s.pointer = "/Sources/1";
  return s;
}

struct Fresh {  // a fresh cache folder per test
  RemoteOptions opts;
  explicit Fresh(const std::string& name) { opts.cacheDir = scratchDir("ows_cache_" + name); }
};

// Mean absolute difference of the first `channels` channels of two images of the same grid.
double meanDiff(const Image& a, const Image& b, int channels, int dxShift = 0) {
  EXPECT_EQ(a.grid.width, b.grid.width);
  EXPECT_EQ(a.grid.height, b.grid.height);
  if (a.grid.width != b.grid.width || a.grid.height != b.grid.height) return 1e9;
  double sum = 0;
  std::size_t n = 0;
  for (int y = 0; y < a.grid.height; ++y)
    for (int x = std::max(0, -dxShift); x < a.grid.width - std::max(0, dxShift); ++x) {
      const std::size_t ia = (static_cast<std::size_t>(y) * static_cast<std::size_t>(a.grid.width) + static_cast<std::size_t>(x));
      const std::size_t ib = (static_cast<std::size_t>(y) * static_cast<std::size_t>(b.grid.width) + static_cast<std::size_t>(x + dxShift));
      if (a.channels % 2 == 0 && a.pixels[ia * static_cast<std::size_t>(a.channels) + static_cast<std::size_t>(a.channels - 1)] == 0) continue;
      if (b.channels % 2 == 0 && b.pixels[ib * static_cast<std::size_t>(b.channels) + static_cast<std::size_t>(b.channels - 1)] == 0) continue;
      for (int c = 0; c < channels; ++c)
        sum += std::abs(int(a.pixels[ia * static_cast<std::size_t>(a.channels) + static_cast<std::size_t>(c)]) -
                        int(b.pixels[ib * static_cast<std::size_t>(b.channels) + static_cast<std::size_t>(c)]));
      n += static_cast<std::size_t>(channels);
    }
  EXPECT_GT(n, std::size_t(a.grid.cells()) / 2) << "fewer than half the pixels are opaque in both";
  return n ? sum / static_cast<double>(n) : 1e9;
}

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

const std::array<double, 4> kBox{1840100, 5170100, 1840300, 5170300};  // inside the region, on the pixel grid

// ------------------------------------------------------------------------------------------------
// WMS

TEST(OwsWms, NativeCrsEqualsTheLocalFile) {
  REQUIRE_SERVERS();
  Fresh f("wms_native");
  const auto local = as<Image>(acquire(acquisition("L", "l", {{"margin", 0}}, kBox), localSource("L", g->region / "ortho.tif")));
  for (const char* version : {"1.1.1", "1.3.0"}) {
    const auto img = as<Image>(acquire(acquisition("W", std::string("wms") + version, {{"resolution", 1}, {"version", version}}, kBox, "EPSG:3946"),
                                       remote("W", g->owsUrl, "WMS", {{"layers", "ortho"}}), f.opts));
    ASSERT_TRUE(img && local);
    EXPECT_EQ(img->grid.width, 200);
    EXPECT_EQ(img->grid.height, 200);
    EXPECT_DOUBLE_EQ(img->grid.x0, kBox[0]);
    EXPECT_DOUBLE_EQ(img->grid.y0, kBox[3]);
    EXPECT_NEAR(img->grid.dx, 1.0, 1e-12);
    EXPECT_TRUE(img->georeferenced);
    ASSERT_EQ(local->grid.width, 200);
    EXPECT_DOUBLE_EQ(local->grid.x0, img->grid.x0);
    const double d = meanDiff(*img, *local, 3);
    ::testing::Test::RecordProperty(std::string("mean_abs_diff_") + version, std::to_string(d));
    EXPECT_LT(d, 0.5) << version;
  }
}

TEST(OwsWms, TiledRequestsMosaicExactly) {
  REQUIRE_SERVERS();
  Fresh f("wms_tiled");
  const SourceDecl src = remote("W", g->owsUrl, "WMS", {{"layers", "ortho"}, {"version", "1.3.0"}});
  const std::size_t before = lineCount(g->requestLog);
  const auto whole = as<Image>(acquire(acquisition("W", "whole", {{"resolution", 1}}, kBox, "EPSG:3946"), src, f.opts));
  const auto tiled = as<Image>(acquire(acquisition("W", "tiled", {{"resolution", 1}, {"max_size", 64}}, kBox, "EPSG:3946"), src, f.opts));
  EXPECT_EQ(lineCount(g->requestLog) - before, 1u + 16u) << "one GetMap, then 200 x 200 in tiles of 64: 4 x 4 GetMap requests";
  ASSERT_TRUE(whole && tiled);
  ASSERT_EQ(whole->pixels.size(), tiled->pixels.size());
  EXPECT_EQ(whole->channels, tiled->channels);
  EXPECT_LT(meanDiff(*whole, *tiled, 3), 0.5);
}

TEST(OwsWms, GeographicAxisOrderFor130) {
  REQUIRE_SERVERS();
  Fresh f("wms_geo");
  const Extent ll = Transformer(Crs::fromUser("EPSG:3946"), Crs::fromUser("EPSG:4326"))
                        .transformExtent(Extent{kBox[0] + 20, kBox[1] + 20, kBox[2] - 20, kBox[3] - 20});
  const std::array<double, 4> box{ll.xmin, ll.ymin, ll.xmax, ll.ymax};
  const double res = (ll.xmax - ll.xmin) / 150;
  const auto local = as<Image>(acquire(acquisition("L", "l", {{"resolution", res}}, box, "EPSG:4326"), localSource("L", g->region / "ortho.tif")));
  ASSERT_TRUE(local);
  for (const char* version : {"1.1.1", "1.3.0"}) {
    const auto img = as<Image>(acquire(acquisition("W", "w", {{"width", local->grid.width}, {"height", local->grid.height}, {"version", version}},
                                                   std::array<double, 4>{local->grid.extent().xmin, local->grid.extent().ymin,
                                                                         local->grid.extent().xmax, local->grid.extent().ymax},
                                                   "EPSG:4326"),
                                       remote("W", g->owsUrl, "WMS", {{"layers", "ortho"}}), f.opts));
    ASSERT_TRUE(img);
    const double d = meanDiff(*img, *local, 3);
    ::testing::Test::RecordProperty(std::string("mean_abs_diff_") + version, std::to_string(d));
    EXPECT_LT(d, 3.0) << version;  // measured 1.1 (grey levels, bilinear vs MapServer's resampling)
    EXPECT_LT(d, 0.5 * meanDiff(*img, *local, 3, 8)) << version << ": not better registered than an 8-pixel shift";
  }
}

// Paper 4.1 step "c": the server holds the data in EPSG:3857, the acquisition asks for another CRS.
TEST(OwsWms, StepCServerHolds3857AskedIn3946) {
  REQUIRE_SERVERS();
  Fresh f("wms_3857");
  const auto local = as<Image>(acquire(acquisition("L", "l", {{"margin", 0}}, kBox), localSource("L", g->region / "ortho.tif")));
  const auto img = as<Image>(acquire(acquisition("W", "w", {{"resolution", 1}}, kBox, "EPSG:3946"),
                                     remote("W", g->owsUrl, "WMS", {{"layers", "ortho_3857"}}), f.opts));
  ASSERT_TRUE(img && local);
  EXPECT_EQ(img->crs.epsgCode().value_or(""), "EPSG:3946");
  const double d = meanDiff(*img, *local, 3);
  ::testing::Test::RecordProperty("mean_abs_diff", std::to_string(d));
  ::testing::Test::RecordProperty("mean_abs_diff_shifted_6m", std::to_string(meanDiff(*img, *local, 3, 6)));
  EXPECT_LT(d, 3.0);  // measured 0.95 (3946 -> 3857 -> 3946)
  EXPECT_LT(d, 0.5 * meanDiff(*img, *local, 3, 6)) << "registration: not better than a 6 m shift";
}

TEST(OwsWms, StepCServerHolds3857AskedIn27700) {
  REQUIRE_SERVERS();
  if (!g->taunton) GTEST_SKIP() << "taunton data not found";
  Fresh f("wms_27700");
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  const auto local = as<Image>(acquire(acquisition("L", "l", {{"margin", 0}, {"kind", "image"}}, std::array<double, 4>{321500, 129500, 321900, 129900}),
                                       localSource("L", dtm)));
  ASSERT_TRUE(local);
  const Extent le = local->grid.extent();  // on the DTM's grid
  const std::array<double, 4> box{le.xmin, le.ymin, le.xmax, le.ymax};
  const auto img = as<Image>(acquire(acquisition("W", "w", {{"resolution", 1}}, box, "EPSG:27700"),
                                     remote("W", g->owsUrl, "WMS", {{"layers", "taunton_dtm_3857"}, {"version", "1.1.1"}}), f.opts));
  ASSERT_TRUE(img);
  EXPECT_EQ(img->grid.width, local->grid.width);
  const double d = meanDiff(*img, *local, 1);
  ::testing::Test::RecordProperty("mean_abs_diff", std::to_string(d));
  EXPECT_LT(d, 0.5) << "heights as grey levels, after 27700 -> 3857 -> 27700 (measured 0.01)";
  EXPECT_LT(d, 0.5 * meanDiff(*img, *local, 1, 10));
}

// ------------------------------------------------------------------------------------------------
// WFS

void expectSameFeatures(const FeatureSet& a, const FeatureSet& b, const std::vector<std::string>& fields, const std::string& key) {
  ASSERT_EQ(a.features.size(), b.features.size());
  const int ka = key.empty() ? 0 : a.fieldIndex(key), kb = key.empty() ? 0 : b.fieldIndex(key);
  ASSERT_GE(ka, 0);
  ASSERT_GE(kb, 0);
  for (std::size_t k = 0; k < a.features.size(); ++k) {
    const Feature& fa = a.features[k];
    const Feature* fb = key.empty() ? &b.features[k] : nullptr;  // no key: the same order
    for (const Feature& x : b.features)
      if (!key.empty() && x.attributes[static_cast<std::size_t>(kb)] == fa.attributes[static_cast<std::size_t>(ka)]) fb = &x;
    ASSERT_TRUE(fb) << "no feature with the same " << key;
    for (const auto& name : fields) {
      const int ia = a.fieldIndex(name), ib = b.fieldIndex(name);
      ASSERT_GE(ia, 0) << name;
      ASSERT_GE(ib, 0) << name;
      EXPECT_EQ(fa.attributes[static_cast<std::size_t>(ia)], fb->attributes[static_cast<std::size_t>(ib)]) << name;
    }
    ASSERT_EQ(fa.geometry.polygons.size(), fb->geometry.polygons.size());
    for (std::size_t p = 0; p < fa.geometry.polygons.size(); ++p) {
      const auto& ra = fa.geometry.polygons[p].rings;
      const auto& rb = fb->geometry.polygons[p].rings;
      ASSERT_EQ(ra.size(), rb.size());
      for (std::size_t r = 0; r < ra.size(); ++r) {
        ASSERT_EQ(ra[r].size(), rb[r].size());
        for (std::size_t i = 0; i < ra[r].size(); ++i) {
          EXPECT_NEAR(ra[r][i].x, rb[r][i].x, 1e-5);
          EXPECT_NEAR(ra[r][i].y, rb[r][i].y, 1e-5);
        }
      }
    }
  }
}

TEST(OwsWfs, BuildingsEqualTheLocalFileWithPaging) {
  REQUIRE_SERVERS();
  Fresh f("wfs");
  const auto local = as<FeatureSet>(acquire(acquisition("L", "l"), localSource("L", g->region / "buildings.gpkg")));
  ASSERT_TRUE(local);
  ASSERT_GT(local->features.size(), 10u);
  for (const char* version : {"1.1.0", "2.0.0"}) {
    const std::size_t before = lineCount(g->requestLog);
    const auto got = as<FeatureSet>(acquire(acquisition("F", std::string("f") + version, {{"page_size", 5}, {"version", version}}, std::nullopt, "EPSG:3946"),
                                            remote("F", g->owsUrl, "WFS", {{"typeName", "buildings"}}), f.opts));
    ASSERT_TRUE(got);
    const std::size_t pages = (local->features.size() + 5) / 5;  // the last page is short (or empty)
    EXPECT_EQ(lineCount(g->requestLog) - before, 1 + pages) << "DescribeFeatureType + one GetFeature per page";
    EXPECT_EQ(got->crs.epsgCode().value_or(""), "EPSG:3946");
    expectSameFeatures(*got, *local, {"name", "height", "levels"}, "id");
  }
}

TEST(OwsWfs, BboxAndWhereFilters) {
  REQUIRE_SERVERS();
  Fresh f("wfs_filter");
  const SourceDecl src = remote("F", g->owsUrl, "WFS", {{"typeName", "buildings"}});
  const auto all = as<FeatureSet>(acquire(acquisition("L", "all"), localSource("L", g->region / "buildings.gpkg")));
  ASSERT_TRUE(all);
  // A where filter equal to the local OGR SQL one.
  const int levels = all->fieldIndex("levels");
  ASSERT_GE(levels, 0);
  const auto lv = std::get<std::int64_t>(all->features[0].attributes[static_cast<std::size_t>(levels)]);
  const std::string where = "levels = " + std::to_string(lv);
  const auto lw = as<FeatureSet>(acquire(acquisition("L", "lw", {{"where", where}}), localSource("L", g->region / "buildings.gpkg")));
  for (const char* version : {"1.1.0", "2.0.0"}) {
    const auto rw = as<FeatureSet>(acquire(acquisition("F", "rw", {{"where", where}, {"version", version}}, std::nullopt, "EPSG:3946"), src, f.opts));
    ASSERT_TRUE(rw && lw);
    EXPECT_GT(rw->features.size(), 0u);
    EXPECT_LT(rw->features.size(), all->features.size());
    expectSameFeatures(*rw, *lw, {"name", "height"}, "id");
  }
  // A bbox around the first building only, with and without a where clause.
  Extent e;
  for (const auto& p : all->features[0].geometry.polygons[0].rings[0]) e.expand(p.x, p.y);
  const std::array<double, 4> box{e.xmin + 1, e.ymin + 1, e.xmax - 1, e.ymax - 1};
  const auto lb = as<FeatureSet>(acquire(acquisition("L", "lb", Json::object(), box), localSource("L", g->region / "buildings.gpkg")));
  const auto rb = as<FeatureSet>(acquire(acquisition("F", "rb", Json::object(), box, "EPSG:3946"), src, f.opts));
  ASSERT_TRUE(lb && rb);
  EXPECT_GE(rb->features.size(), 1u);
  expectSameFeatures(*rb, *lb, {"name"}, "id");
  const auto rbw = as<FeatureSet>(acquire(acquisition("F", "rbw", {{"where", "levels > 1000"}}, box, "EPSG:3946"), src, f.opts));
  ASSERT_TRUE(rbw);
  EXPECT_EQ(rbw->features.size(), 0u);
  const auto rbw2 = as<FeatureSet>(acquire(acquisition("F", "rbw2", {{"where", "levels >= 0 AND name LIKE 'Building%'"}}, box, "EPSG:3946"), src, f.opts));
  ASSERT_TRUE(rbw2);
  expectSameFeatures(*rbw2, *lb, {"name"}, "id");  // the bbox still applies with a where clause
}

TEST(OwsWfs, TauntonBuildingsIn4326AreLonLat) {
  REQUIRE_SERVERS();
  if (!g->taunton) GTEST_SKIP() << "taunton data not found";
  TG_REQUIRE_SHARED(shp, "taunton/buildings.shp");
  Fresh f("wfs_taunton");
  const auto local = as<FeatureSet>(acquire(acquisition("L", "l"), localSource("L", shp)));
  const auto got = as<FeatureSet>(acquire(acquisition("F", "f", {{"max_features", 1000}}, std::nullopt, "EPSG:27700"),
                                          remote("F", g->owsUrl, "WFS", {{"typeName", "taunton_buildings"}}), f.opts));
  ASSERT_TRUE(local && got);
  EXPECT_EQ(got->features.size(), 401u);
  expectSameFeatures(*got, *local, {"building", "name", "osm_id", "osm_way_id"}, "");
  // In EPSG:4326 (lat/lon axis order in the GML): tg keeps x = lon.
  const auto geo = as<FeatureSet>(acquire(acquisition("F", "g", {{"max_features", 3}}, std::nullopt, "EPSG:4326"),
                                          remote("F", g->owsUrl, "WFS", {{"typeName", "taunton_buildings"}}), f.opts));
  ASSERT_TRUE(geo);
  ASSERT_EQ(geo->features.size(), 3u);
  const auto& p = geo->features[0].geometry.polygons.at(0).rings.at(0).at(0);
  EXPECT_NEAR(p.x, -3.12, 0.05);
  EXPECT_NEAR(p.y, 51.07, 0.05);
}

TEST(OwsWfs, WhereSyntax) {
  const std::string x = io::whereToFilter("a = 'x' AND (b >= 2 OR c LIKE 'A%') AND d IS NOT NULL", true, "");
  EXPECT_NE(x.find("<fes:And>"), std::string::npos);
  EXPECT_NE(x.find("<fes:PropertyIsGreaterThanOrEqualTo><fes:ValueReference>b</fes:ValueReference><fes:Literal>2</fes:Literal>"), std::string::npos);
  EXPECT_NE(x.find("<fes:Not><fes:PropertyIsNull>"), std::string::npos);
  EXPECT_NE(io::whereToFilter("name = 'O''Neil'", false, "").find("<ogc:Literal>O'Neil</ogc:Literal>"), std::string::npos);
  EXPECT_THROW(io::whereToFilter("a = ", true, ""), Error);
  EXPECT_THROW(io::whereToFilter("a ~ 3", true, ""), Error);
}

// ------------------------------------------------------------------------------------------------
// WCS

void expectSameHeights(const ElevationRaster& a, const ElevationRaster& b, double tol) {
  ASSERT_EQ(a.grid.width, b.grid.width);
  ASSERT_EQ(a.grid.height, b.grid.height);
  EXPECT_NEAR(a.grid.x0, b.grid.x0, 1e-6);
  EXPECT_NEAR(a.grid.y0, b.grid.y0, 1e-6);
  EXPECT_NEAR(a.grid.dx, b.grid.dx, 1e-9);
  double worst = 0;
  for (std::size_t i = 0; i < a.z.size(); ++i) worst = std::max(worst, double(std::abs(a.z[i] - b.z[i])));
  EXPECT_LE(worst, tol);
}

TEST(OwsWcs, DemEqualsTheLocalFile) {
  REQUIRE_SERVERS();
  Fresh f("wcs");
  const auto local = as<ElevationRaster>(acquire(acquisition("L", "l", {{"margin", 0}}, kBox), localSource("L", g->region / "dem.tif")));
  ASSERT_TRUE(local);
  ASSERT_EQ(local->grid.width, 100);
  for (const char* version : {"1.0.0", "2.0.1"}) {
    const auto got = as<ElevationRaster>(acquire(acquisition("C", "c", {{"resolution", 2}, {"version", version}}, kBox, "EPSG:3946"),
                                                 remote("C", g->owsUrl, "WCS", {{"coverage", "dem"}}), f.opts));
    ASSERT_TRUE(got) << version;
    expectSameHeights(*got, *local, 1e-3);
  }
}

TEST(OwsWcs, TauntonDtm) {
  REQUIRE_SERVERS();
  if (!g->taunton) GTEST_SKIP() << "taunton data not found";
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  Fresh f("wcs_taunton");
  const auto local = as<ElevationRaster>(acquire(acquisition("L", "l", {{"margin", 0}, {"kind", "elevation"}}, std::array<double, 4>{321500, 129500, 321700, 129800}),
                                                 localSource("L", dtm)));
  ASSERT_TRUE(local);
  const Extent le = local->grid.extent();
  const std::array<double, 4> box{le.xmin, le.ymin, le.xmax, le.ymax};
  const auto got = as<ElevationRaster>(acquire(acquisition("C", "c", {{"resolution", 1}}, box, "EPSG:27700"),
                                               remote("C", g->owsUrl, "WCS", {{"coverage", "taunton_dtm"}}), f.opts));
  ASSERT_TRUE(local && got);
  expectSameHeights(*got, *local, 1e-3);
}

// ------------------------------------------------------------------------------------------------
// WPS

TEST(OwsWps, BufferProcessGivesPolygons) {
  REQUIRE_SERVERS();
  if (g->wpsUrl.empty()) GTEST_SKIP() << "no WPS server";
  Fresh f("wps");
  const Json points = {{"type", "FeatureCollection"},
                       {"features", Json::array({{{"type", "Feature"}, {"properties", {{"name", "a"}}}, {"geometry", {{"type", "Point"}, {"coordinates", {1840100.0, 5170100.0}}}}},
                                                 {{"type", "Feature"}, {"properties", {{"name", "b"}}}, {"geometry", {{"type", "Point"}, {"coordinates", {1840500.0, 5170600.0}}}}}})}};
  const Json args = {{"process", "buffer"},
                     {"output", "buffered"},
                     {"mime_type", "application/geo+json"},
                     {"inputs", {{"features", {{"mimeType", "application/geo+json"}, {"value", points}}}, {"distance", 25}, {"segments", 24}}}};
  const auto got = as<FeatureSet>(acquire(acquisition("P", "p", args, std::nullopt, "EPSG:3946"), remote("P", g->wpsUrl, "WPS"), f.opts));
  ASSERT_TRUE(got);
  ASSERT_EQ(got->features.size(), 2u);
  const int name = got->fieldIndex("name");
  ASSERT_GE(name, 0);
  for (std::size_t i = 0; i < 2; ++i) {
    const double cx = i == 0 ? 1840100.0 : 1840500.0, cy = i == 0 ? 5170100.0 : 5170600.0;
    EXPECT_EQ(std::get<std::string>(got->features[i].attributes[static_cast<std::size_t>(name)]), i == 0 ? "a" : "b");
    const auto& ring = got->features[i].geometry.polygons.at(0).rings.at(0);
    EXPECT_EQ(ring.size(), 24u);
    for (const auto& p : ring) EXPECT_NEAR(std::hypot(p.x - cx, p.y - cy), 25.0, 1e-6);
  }
  // A process error comes back as an OWS ExceptionReport.
  Json bad = args;
  bad["inputs"]["distance"] = -1;
  const std::string msg = errorOf([&] { acquire(acquisition("P", "bad", bad, std::nullopt, "EPSG:3946"), remote("P", g->wpsUrl, "WPS"), f.opts); });
  EXPECT_NE(msg.find("source 'P'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("Process failed"), std::string::npos) << "PyWPS's message: " << msg;
}

// ------------------------------------------------------------------------------------------------
// Faults

struct FaultCase {
  std::string path;
  Json args;
  std::vector<std::string> expect;  // in the message
  std::size_t requests;             // seen by the fault server
};

TEST(OwsFaults, EachFaultIsANamedErrorAndNothingIsCached) {
  REQUIRE_SERVERS();
  const std::vector<FaultCase> cases = {
      {"/status/500", {{"retries", 2}}, {"HTTP 500", "fault server: status 500", "3 attempts"}, 3},
      {"/status/503", {{"retries", 0}}, {"HTTP 503"}, 1},
      {"/status/404", {{"retries", 3}}, {"HTTP 404", "fault server: status 404"}, 1},
      {"/status/400", {{"retries", 3}}, {"HTTP 400"}, 1},
      {"/exception", {{"retries", 3}}, {"exception", "LayerNotDefined", "Invalid layer(s)"}, 1},
      {"/owsexception", {{"retries", 3}}, {"exception", "InvalidParameterValue", "Feature type nosuch not found"}, 1},
      {"/malformed", {{"retries", 3}}, {"malformed XML"}, 1},
      {"/badimage", {{"retries", 3}}, {"not a readable image"}, 1},
      {"/slow/3", {{"retries", 1}, {"timeout", 0.4}}, {"timeout", "2 attempts"}, 2},
      {"/truncated", {{"retries", 1}}, {"2 attempts"}, 2},
  };
  for (const auto& c : cases) {
    Fresh f("fault");
    const std::size_t before = lineCount(g->faultLog);
    Json args = c.args;
    args["retry_delay"] = 0.01;
    args["width"] = 8;
    args["height"] = 8;
    const std::string url = g->faultUrl + c.path;
    const std::string msg = errorOf([&] {
      acquire(acquisition("W", "Ortho", args, kBox, "EPSG:3946"), remote("Wms", url, "WMS", {{"layers", "ortho"}}), f.opts);
    });
    EXPECT_NE(msg.find("acquisition 'Ortho'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("source 'Wms'"), std::string::npos) << msg;
    EXPECT_NE(msg.find(url + "?"), std::string::npos) << "names the request URL: " << msg;
    for (const auto& e : c.expect) EXPECT_NE(msg.find(e), std::string::npos) << c.path << ": '" << e << "' not in: " << msg;
    if (c.path == "/truncated") {
      EXPECT_TRUE(msg.find("truncated") != std::string::npos || msg.find("cut short") != std::string::npos) << msg;
    }
    // Let a slow handler finish logging before counting.
    EXPECT_EQ(lineCount(g->faultLog) - before, c.requests) << c.path;
    EXPECT_TRUE(fs::is_empty(f.opts.cacheDir)) << c.path << ": a failed answer was cached";
  }
}

// Issue 11, item 13: a redirect on the same host is followed; one to another host is refused
// and the error names where it pointed; a URL with a fragment is refused before any request.
TEST(OwsFaults, RedirectsStayOnTheHostAndFragmentsAreRefused) {
  REQUIRE_SERVERS();
  Fresh f("redirect");
  const Json args = {{"retry_delay", 0.01}, {"width", 8}, {"height", 8}};
  const auto wms = [&](const std::string& url) { return remote("Wms", url, "WMS", {{"layers", "ortho"}}); };
  const auto a = acquisition("W", "Ortho", args, kBox, "EPSG:3946");
  EXPECT_TRUE(as<Image>(acquire(a, wms(g->faultUrl + "/redirect"), f.opts))) << "a same-host redirect is followed";
  const std::size_t before = lineCount(g->faultLog);
  const std::string msg = errorOf([&] { acquire(a, wms(g->faultUrl + "/offsite"), f.opts); });
  EXPECT_NE(msg.find("redirects to another host (http://localhost:"), std::string::npos) << msg;
  EXPECT_EQ(lineCount(g->faultLog) - before, 1u) << "the other host was not asked";
  EXPECT_NE(msg.find("cross_host_redirects"), std::string::npos) << "names the override: " << msg;
  const std::string frag = errorOf([&] { acquire(a, wms(g->faultUrl + "/ok#x"), f.opts); });
  EXPECT_NE(frag.find("fragment"), std::string::npos) << frag;
  EXPECT_EQ(lineCount(g->faultLog) - before, 1u) << "nothing sent for a URL with a fragment";
  // The source's owner may allow it: "cross_host_redirects": true follows it to the other host.
  Json allow = args;
  allow["cross_host_redirects"] = true;
  EXPECT_TRUE(as<Image>(acquire(acquisition("W", "Ortho", allow, kBox, "EPSG:3946"), wms(g->faultUrl + "/offsite"), f.opts)));
  EXPECT_EQ(lineCount(g->faultLog) - before, 3u) << "the redirect and the other host's answer";
}

// Issue 11, item 5: an answer larger than "max_response" (MiB) is refused while it arrives,
// before the process grows by more than the cap; nothing of it is cached.
TEST(OwsFaults, AnswersLargerThanTheCapAreRefusedWhileTheyArrive) {
  REQUIRE_SERVERS();
  Fresh f("endless");
  const std::size_t before = lineCount(g->faultLog);
  const auto a = acquisition("W", "Ortho", {{"retry_delay", 0.01}, {"width", 8}, {"height", 8}, {"max_response", 1}}, kBox, "EPSG:3946");
  const std::string msg = errorOf([&] { acquire(a, remote("Wms", g->faultUrl + "/endless", "WMS", {{"layers", "ortho"}}), f.opts); });
  EXPECT_NE(msg.find("larger than 1048576 bytes"), std::string::npos) << msg;
  EXPECT_NE(msg.find("max_response"), std::string::npos) << "names the override: " << msg;
  EXPECT_EQ(lineCount(g->faultLog) - before, 1u) << "a refused size is not retried";
  EXPECT_TRUE(fs::is_empty(f.opts.cacheDir));
}

TEST(OwsFaults, ServerDownIsRetriedThenNamed) {
  REQUIRE_SERVERS();
  Fresh f("down");
  // A port nobody listens on: bind, read it, close.
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  const std::string url = "http://127.0.0.1:" + std::to_string(ntohs(a.sin_port)) + "/wms";
  const auto t0 = std::chrono::steady_clock::now();
  const std::string msg = errorOf([&] {
    acquire(acquisition("W", "Ortho", {{"retries", 2}, {"retry_delay", 0.05}, {"width", 8}}, kBox, "EPSG:3946"),
            remote("Wms", url, "WMS", {{"layers", "ortho"}}), f.opts);
  });
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(msg.find("cannot connect"), std::string::npos) << msg;
  EXPECT_NE(msg.find("source 'Wms'"), std::string::npos) << msg;
  EXPECT_NE(msg.find(url), std::string::npos) << msg;
  EXPECT_NE(msg.find("3 attempts"), std::string::npos) << msg;
  EXPECT_GE(s, 0.05 + 0.1) << "exponential backoff: 0.05 s then 0.1 s";
}

TEST(OwsFaults, TransientFailuresRecoverAndAreCached) {
  REQUIRE_SERVERS();
  Fresh f("flaky");
  const std::size_t before = lineCount(g->faultLog);
  const auto img = as<Image>(acquire(acquisition("W", "Ortho", {{"retries", 3}, {"retry_delay", 0.01}, {"width", 16}, {"height", 16}}, kBox, "EPSG:3946"),
                                     remote("Wms", g->faultUrl + "/flaky/2", "WMS", {{"layers", "ortho"}}), f.opts));
  ASSERT_TRUE(img);
  EXPECT_EQ(img->channels, 1);
  EXPECT_EQ(img->pixels.at(0), 128);
  EXPECT_EQ(lineCount(g->faultLog) - before, 3u) << "two 503 then the image";
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(f.opts.cacheDir)) files += e.path().extension() == ".body";
  EXPECT_EQ(files, 1u);
  for (const auto& e : fs::directory_iterator(f.opts.cacheDir))
    EXPECT_EQ(e.path().string().find(".partial"), std::string::npos) << "temporary left behind: " << e.path();
}

// ------------------------------------------------------------------------------------------------
// Cache and offline

TEST(OwsCache, SecondAcquisitionSendsNoRequestAndOfflineReadsTheCache) {
  REQUIRE_SERVERS();
  Fresh f("cache");
  const SourceDecl src = remote("Wms", g->owsUrl, "WMS", {{"layers", "ortho"}});
  const AcquisitionDecl a = acquisition("Wms", "Ortho", {{"resolution", 2}, {"max_size", 64}}, kBox, "EPSG:3946");
  // Offline with an empty cache: names the source, the acquisition and the missing request.
  RemoteOptions off = f.opts;
  off.offline = true;
  const std::string msg = errorOf([&] { acquire(a, src, off); });
  EXPECT_NE(msg.find("offline"), std::string::npos) << msg;
  EXPECT_NE(msg.find("source 'Wms'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("acquisition 'Ortho'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("REQUEST=GetMap"), std::string::npos) << msg;

  const std::size_t n0 = lineCount(g->requestLog);
  const auto first = as<Image>(acquire(a, src, f.opts));
  const std::size_t n1 = lineCount(g->requestLog);
  EXPECT_EQ(n1 - n0, 4u) << "100 x 100 in 64-pixel tiles";
  const auto second = as<Image>(acquire(a, src, f.opts));
  EXPECT_EQ(lineCount(g->requestLog), n1) << "second acquisition: zero requests";
  const auto offline = as<Image>(acquire(a, src, off));
  EXPECT_EQ(lineCount(g->requestLog), n1);
  ASSERT_TRUE(first && second && offline);
  EXPECT_EQ(first->pixels, second->pixels);
  EXPECT_EQ(first->pixels, offline->pixels);
  // A changed request (another resolution) is another cache entry.
  const AcquisitionDecl b = acquisition("Wms", "Ortho", {{"resolution", 4}}, kBox, "EPSG:3946");
  EXPECT_THROW(acquire(b, src, off), Error);
  // A corrupt entry of the recorded size (a byte changed) is not used: offline it is an error,
  // online it is fetched again (issue 11, item 12: heights down to 0 came from such an entry).
  for (const auto& e : fs::directory_iterator(f.opts.cacheDir))
    if (e.path().extension() == ".body") {
      std::fstream io(e.path(), std::ios::in | std::ios::out | std::ios::binary);
      io.seekp(std::streamoff(fs::file_size(e.path()) / 2));
      io.put('\x5a');
      io.seekp(std::streamoff(fs::file_size(e.path()) / 2 + 1));
      io.put('\x00');
    }
  EXPECT_THROW(acquire(a, src, off), Error);
  const auto refetched = as<Image>(acquire(a, src, f.opts));
  EXPECT_GT(lineCount(g->requestLog), n1) << "the corrupt entries were fetched again";
  ASSERT_TRUE(refetched);
  EXPECT_EQ(refetched->pixels, first->pixels);
  EXPECT_NO_THROW(acquire(a, src, off)) << "the cache was repaired";
  // A corrupt entry (body shorter than recorded) is not used.
  for (const auto& e : fs::directory_iterator(f.opts.cacheDir))
    if (e.path().extension() == ".body") fs::resize_file(e.path(), 10);
  EXPECT_THROW(acquire(a, src, off), Error);
}

// ------------------------------------------------------------------------------------------------
// The whole pipeline: examples/geoserver.json (WCS terrain, WFS buildings, WMS texture held in
// EPSG:3857), a second build from the cache, offline builds, the CLI flags.

TEST(OwsBuild, ExampleBuildsThenRebuildsFromTheCacheAndOffline) {
  REQUIRE_SERVERS();
  App app;
  app.setAllowExec(true);  // the example's Listing 1 contours run gdal_contour
  const fs::path out = scratchDir("ows_build");
  // A copy: the Listing 1 process writes its result (contour.gpkg) next to the description.
  fs::create_directories(out / "ex");
  fs::copy_file(sourceDir() / "examples/geoserver.json", out / "ex" / "geoserver.json");
  const fs::path example = out / "ex" / "geoserver.json";
  const Variables vars = {{"ows", g->owsUrl}};
  App::BuildOptions o;
  o.remote.cacheDir = out / "cache";
  Diagnostics d;
  const std::size_t n0 = lineCount(g->requestLog);
  const auto rep = app.build(example, out / "a", vars, d, o);
  const std::size_t n1 = lineCount(g->requestLog);
  EXPECT_EQ(n1 - n0, 4u) << "GetCoverage, DescribeFeatureType, GetFeature, GetMap";
  ASSERT_EQ(rep.outputs.size(), 1u);
  const fs::path glb = out / "a" / "theater_geoserver.glb";
  EXPECT_GT(rep.outputs[0].triangles, 2u * 399u * 399u) << "terrain grid plus buildings";
  EXPECT_EQ(validateGltf(glb).errors, 0);
  const Gltf gl = readGltf(glb);
  EXPECT_EQ(gl.json["images"].size(), 1u) << "the WMS image as the terrain texture";
  int lineMeshes = 0;
  for (const auto& m : gl.json["meshes"])
    for (const auto& p : m["primitives"]) lineMeshes += p.value("mode", 4) == 1;
  EXPECT_GE(lineMeshes, 1) << "gdal_contour's lines draped on the terrain";

  // Second build: zero requests, the same file.
  Diagnostics d2;
  app.build(example, out / "b", vars, d2, o);
  EXPECT_EQ(lineCount(g->requestLog), n1);
  EXPECT_EQ(readFile(out / "b" / "theater_geoserver.glb"), readFile(glb));

  // Offline: from the cache; with an empty cache, the missing source and request are named.
  App::BuildOptions off = o;
  off.remote.offline = true;
  Diagnostics d3;
  app.build(example, out / "c", vars, d3, off);
  EXPECT_EQ(readFile(out / "c" / "theater_geoserver.glb"), readFile(glb));
  off.remote.cacheDir = out / "empty-cache";
  Diagnostics d4;
  const std::string msg = errorOf([&] { app.build(example, out / "d", vars, d4, off); });
  EXPECT_NE(msg.find("offline"), std::string::npos) << msg;
  EXPECT_NE(msg.find("source 'Source"), std::string::npos) << msg;
  EXPECT_NE(msg.find(g->owsUrl + "?"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(out / "d" / "theater_geoserver.glb"));

  // The CLI flags.
  std::string text;
  EXPECT_EQ(run({theatergenExe().string(), "build", example.string(), "-o", (out / "e").string(), "--var", "ows=" + g->owsUrl,
                 "--offline", "--cache", (out / "cache").string(), "--allow-exec"},
                &text),
            0)
      << text;
  EXPECT_TRUE(fs::exists(out / "e" / "theater_geoserver.glb"));
  EXPECT_NE(run({theatergenExe().string(), "build", example.string(), "-o", (out / "f").string(), "--var", "ows=" + g->owsUrl,
                 "--offline", "--cache", (out / "empty-cache").string(), "--allow-exec"},
                &text),
            0);
  EXPECT_NE(text.find("not in the cache"), std::string::npos) << text;
  EXPECT_EQ(lineCount(g->requestLog), n1) << "offline builds send nothing";
}

}  // namespace
}  // namespace tg::test
