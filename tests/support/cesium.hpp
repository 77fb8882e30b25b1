#pragma once
// The CesiumJS headless-Chromium harness for tests: serves a folder / tileset.json / .glb with
// `theatergen view --port 0` (a free port), runs tools/cesium-check.mjs on the page (Chromium
// via playwright-core, software WebGL), stops the server and returns the script's JSON report.
//
//   TG_REQUIRE_CESIUM();                        // GTEST_SKIP with the reason when it cannot run
//   const auto r = tg::test::cesiumCheck(dir, scratch / "shot.png");
//   EXPECT_TRUE(r.report["ok"]) << r.output;    // or look at r.report["failures"], ...
//
// Report keys (tools/cesium-check.mjs): ok, url, tilesets, models, tilesLoaded, settled,
// failures [{url, message}], pageErrors [...], consoleErrors [...], nonBackgroundFraction (0..1
// of the screenshot's pixels that are neither the black sky nor the bare globe, measured with the
// backdrop hidden), backdropFraction (the same on the page as shown), baseLayer {layers, ready,
// tilesLoaded, errors}, externalRequests (aborted: the page must need no network), screenshot,
// picked / pickedAt (with `click`), seconds, timedOut, pageTimes, renderErrors (CesiumJS stopped
// rendering: a shader that failed to compile...; ok is false then), landcoverPixels.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tg::test {

// Why the harness cannot run here ("" when it can): no /usr/bin/chromium, no node, no
// tools/node_modules/playwright-core or cesium (scripts/setup.sh installs them).
std::string cesiumUnavailable();
#define TG_REQUIRE_CESIUM()                                                         \
  if (const std::string why_ = ::tg::test::cesiumUnavailable(); !why_.empty()) \
  GTEST_SKIP() << "CesiumJS check skipped: " << why_

struct CesiumCheck {
  bool ran = false;        // the server started and the script printed a report
  int exitCode = -1;       // the script's: 0 ok, 1 not ok, 2 harness error
  nlohmann::json report;   // its JSON report (null when it printed none)
  std::string url;         // the page served
  std::string output;      // the script's output and the server's log, for failure messages
};

struct CesiumCheckOptions {
  std::filesystem::path screenshot;  // where to save the PNG (empty: not saved)
  int timeoutMs = 90000;             // for the page to settle (all tiles / models loaded)
  int width = 640, height = 480;     // viewport
  std::string click;                 // "X,Y[;X,Y...]": click these pixels after loading until one picks
                                     // a feature; report its properties (`picked`) and `pickedAt`
  std::string clickWorld;            // "X,Y,Z[;...]" ECEF metres: click where these are drawn (first)
  bool backdrop = true;              // false: the page's "?backdrop=off" (no base layer, sky box, atmosphere;
                                     // faster in software WebGL)
  std::vector<std::string> viewArgs; // more arguments of `theatergen view` (e.g. --description FILE)
  std::string los;                   // "X,Y,Z;X,Y,Z" ECEF metres: the line-of-sight tool's two clicks
                                     // (report "los", "losPixels"; tools/cesium-check.mjs --los)
  std::filesystem::path losScreenshot;  // where to save the PNG with the lines drawn (empty: not saved)
  std::vector<std::string> checkArgs; // more arguments of tools/cesium-check.mjs (e.g. {"--viewshed", "X,Y,Z"})
  double range = 0;                  // > 0: once loaded, the camera moved to `range` times its distance
                                     // along its view (0.1 close, 4 far), then settled again
  bool landcoverColours = false;     // after the screenshot, every model and tileset drawn unlit in the colour
                                     // of its land cover class (metadata landcover_class) in one more (report
                                     // "landcoverPixels"; tools/cesium-check.mjs --landcover-colours)
  std::filesystem::path landcoverScreenshot;  // where to save that one (empty: not saved)
  std::string landcoverProperty;     // "ID[,ID...]": colour by these properties instead, one screenshot each
                                     // (report "landcoverPixelsBy"[ID]; e.g. "landcover_class,soil_class")
};

// `target`: an output folder (its tileset.json, else its GLB files), a tileset .json or a .glb.
CesiumCheck cesiumCheck(const std::filesystem::path& target, const CesiumCheckOptions& options = {});

// The pixels of a PNG screenshot as RGB bytes, row-major (w x h x 3); empty when unreadable.
std::vector<unsigned char> pixelsOf(const std::filesystem::path& png, int& w, int& h);

struct Gltf;
// Image `image` of a parsed glTF (a PNG in its buffer) as RGBA bytes, row-major (w x h x 4);
// empty when unreadable.
std::vector<unsigned char> imageRgba(const Gltf& gltf, std::size_t image, int& w, int& h);

}  // namespace tg::test
