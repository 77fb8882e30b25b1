// Issue 10, item 3 ("No seams"), as CesiumJS draws it: in a close oblique view of a draped
// tileset, the skirts that show (where tiles of different levels meet) look like the ground
// beside them. The skirts that show are found by drawing the same tileset with the skirts given a
// flag colour (an unlit magenta material, the GLBs rewritten in a copy); at those pixels the
// normal tileset must look like its neighbourhood, as the ground does, and unlike plain white
// skirts would (the seam the issue reported), which shows the measure can fail.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>

#include "cli/app.hpp"
#include "support/cesium.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"

namespace fs = std::filesystem;
using Json = nlohmann::json;

namespace {

// Rewrites a GLB so that its "skirt" meshes use one untextured material of `rgb` (unlit when
// `unlit`). Returns the number of primitives changed.
int recolourSkirts(const fs::path& file, const std::array<double, 3>& rgb, bool unlit) {
  const std::string bytes = tg::test::readFile(file);
  if (bytes.size() < 20) return 0;
  std::uint32_t jsonLen = 0;
  std::memcpy(&jsonLen, bytes.data() + 12, 4);
  Json j = Json::parse(bytes.substr(20, jsonLen));
  const std::string rest = bytes.substr(20 + jsonLen);  // the BIN chunk, header included
  Json mat = {{"name", "flag"}, {"pbrMetallicRoughness", {{"baseColorFactor", {rgb[0], rgb[1], rgb[2], 1.0}}, {"metallicFactor", 0.0}}}};
  if (unlit) {
    mat["extensions"] = {{"KHR_materials_unlit", Json::object()}};
    if (!j.contains("extensionsUsed")) j["extensionsUsed"] = Json::array();
    if (std::find(j["extensionsUsed"].begin(), j["extensionsUsed"].end(), "KHR_materials_unlit") == j["extensionsUsed"].end())
      j["extensionsUsed"].push_back("KHR_materials_unlit");
  }
  if (!j.contains("materials")) j["materials"] = Json::array();
  j["materials"].push_back(mat);
  const int flag = int(j["materials"].size()) - 1;
  int changed = 0;
  for (auto& m : j["meshes"])
    if (m.value("name", "") == "skirt")
      for (auto& p : m["primitives"]) {
        p["material"] = flag;
        ++changed;
      }
  std::string text = j.dump();
  while (text.size() % 4) text += ' ';
  std::string out(12, '\0');
  const std::uint32_t magic = 0x46546C67, version = 2, total = std::uint32_t(12 + 8 + text.size() + rest.size());
  std::memcpy(out.data(), &magic, 4);
  std::memcpy(out.data() + 4, &version, 4);
  std::memcpy(out.data() + 8, &total, 4);
  const std::uint32_t len = std::uint32_t(text.size()), type = 0x4E4F534A;
  out.append(reinterpret_cast<const char*>(&len), 4).append(reinterpret_cast<const char*>(&type), 4).append(text).append(rest);
  std::ofstream(file, std::ios::binary | std::ios::trunc) << out;
  return changed;
}

int recolourFolder(const fs::path& dir, const std::array<double, 3>& rgb, bool unlit) {
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().extension() == ".glb") n += recolourSkirts(e.path(), rgb, unlit);
  return n;
}

// A pixel of the flag render that shows a skirt: changed from the normal render, towards magenta
// (the skirts are thin and drawn anti-aliased, so their pixels are a blend with the ground).
bool isFlag(const unsigned char* flag, const unsigned char* normal) {
  int d = 0;
  for (int c = 0; c < 3; ++c) d += std::abs(int(flag[c]) - int(normal[c]));
  return d > 40 && int(flag[0]) > int(flag[1]) + 40 && int(flag[2]) > int(flag[1]) + 40;
}

// A pixel of the flag render that moved towards magenta from the normal render, even a little
// (the faint anti-aliased fringe of a skirt): not a sign that the two renders show other tiles.
bool towardsFlag(const unsigned char* flag, const unsigned char* normal) {
  const int dr = int(flag[0]) - int(normal[0]), dg = int(flag[1]) - int(normal[1]), db = int(flag[2]) - int(normal[2]);
  return dg < -15 && (dr + db) / 2 - dg > 30;
}

// Mean colour distance (sum over channels) between `img` at the pixels of `mask` and the mean of
// `img` over the unmasked pixels within 4 pixels of each.
double seamContrast(const std::vector<unsigned char>& img, const std::vector<bool>& mask, int w, int h) {
  double sum = 0;
  std::size_t n = 0;
  for (int y = 4; y < h - 4; ++y)
    for (int x = 4; x < w - 4; ++x) {
      const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
      if (!mask[i]) continue;
      double m[3] = {0, 0, 0};
      int k = 0;
      for (int dy = -4; dy <= 4; ++dy)
        for (int dx = -4; dx <= 4; ++dx) {
          const std::size_t q = std::size_t(y + dy) * std::size_t(w) + std::size_t(x + dx);
          if (mask[q]) continue;
          for (int c = 0; c < 3; ++c) m[c] += img[3 * q + std::size_t(c)];
          ++k;
        }
      if (k == 0) continue;
      double d = 0;
      for (int c = 0; c < 3; ++c) d += std::abs(double(img[3 * i + std::size_t(c)]) - m[c] / k);
      sum += d;
      ++n;
    }
  return n ? sum / double(n) : 0.0;
}

}  // namespace

TEST(View, ChromiumShowsSkirtsLikeTheGroundBesideThem) {
  TG_REQUIRE_CESIUM();
  const fs::path dir = tg::test::scratchDir("view_skirts");
  tg::RegionOptions o;
  o.width = 512;
  o.height = 512;
  o.resolution = 1;
  o.orthoResolution = 1;
  o.lasDensity = 0;
  o.seed = 5;
  tg::generateRegion(o, dir / "region");
  const Json j = {
      {"Sources",
       {{{"id", "Dem"}, {"type", "localAccess"}, {"path", (dir / "region" / "dem.tif").string()}},
        {{"id", "Photo"}, {"type", "localAccess"}, {"path", (dir / "region" / "ortho.tif").string()}}}},
      {"Populate", {{{"source", "Dem"}, {"id", "Heights"}}, {{"source", "Photo"}, {"id", "Ortho"}}}},
      {"Build", {{{"operation", "HeightMapToMesh"}, {"input", "Heights"}, {"id", "Terrain"}, {"args", {{"mode", "adaptive"}}}}}},
      {"Outputs", {{{"format", "3DTILES"}, {"data", {"Terrain", "Ortho"}}, {"file", "normal/tileset.json"}, {"constraints", {{"tile_size", 64}}}}}}};
  std::ofstream(dir / "skirts.json") << j.dump(2);
  tg::App app;
  tg::Diagnostics d;
  app.build(dir / "skirts.json", dir / "out", {}, d);
  ASSERT_TRUE(fs::exists(dir / "out/normal/tileset.json")) << d.format();
  fs::remove_all(dir / "out/flag");
  fs::copy(dir / "out/normal", dir / "out/flag", fs::copy_options::recursive);
  ASSERT_GT(recolourFolder(dir / "out/flag", {1.0, 0.0, 1.0}, true), 4);

  // The two renders must show the same tiles (CesiumJS loads them asynchronously; on a busy
  // machine a screenshot may come before the last refinement): outside the skirts they must be
  // the same picture, else both are drawn again (at most 3 times).
  std::map<std::string, std::vector<unsigned char>> shot;
  std::vector<bool> skirt;
  int w = 0, h = 0;
  std::size_t shown = 0, mismatched = 0;
  for (int attempt = 0; attempt < 3; ++attempt) {
    for (const char* name : {"normal", "flag"}) {
      tg::test::CesiumCheckOptions opt;
      opt.screenshot = dir / (std::string(name) + ".png");
      opt.backdrop = false;
      opt.range = 0.3;  // close and oblique: several levels in view
      const auto r = tg::test::cesiumCheck(dir / "out" / name, opt);
      ASSERT_TRUE(r.ran) << r.output;
      ASSERT_TRUE(r.report["ok"]) << r.output;
      shot[name] = tg::test::pixelsOf(opt.screenshot, w, h);
      ASSERT_FALSE(shot[name].empty());
    }
    skirt.assign(std::size_t(w) * std::size_t(h), false);
    shown = mismatched = 0;
    for (std::size_t i = 0; i < skirt.size(); ++i) {
      skirt[i] = isFlag(&shot["flag"][3 * i], &shot["normal"][3 * i]);
      shown += skirt[i] ? 1 : 0;
    }
    // Other pixels that differ, neither next to a skirt nor faintly magenta (a skirt's
    // anti-aliased fringe blends too little of it to count as a flag pixel); where they are says
    // what differed.
    int x0 = w, y0 = h, x1 = -1, y1 = -1;
    for (int y = 1; y < h - 1; ++y)
      for (int x = 1; x < w - 1; ++x) {
        const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
        bool nearSkirt = false;
        for (int dy = -1; dy <= 1 && !nearSkirt; ++dy)
          for (int dx = -1; dx <= 1 && !nearSkirt; ++dx) nearSkirt = skirt[i + std::size_t(dy * w + dx)];
        if (nearSkirt || towardsFlag(&shot["flag"][3 * i], &shot["normal"][3 * i])) continue;
        int delta = 0;
        for (int c = 0; c < 3; ++c) delta += std::abs(int(shot["flag"][3 * i + std::size_t(c)]) - int(shot["normal"][3 * i + std::size_t(c)]));
        if (delta <= 60) continue;
        ++mismatched;
        x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
      }
    if (double(mismatched) < 0.002 * double(skirt.size())) break;
    std::cout << "attempt " << attempt + 1 << ": " << mismatched << " pixels differ outside the skirts, within x " << x0 << "-"
              << x1 << ", y " << y0 << "-" << y1 << "; drawn again\n";
  }
  ASSERT_LT(double(mismatched), 0.002 * double(skirt.size())) << "the two renders show different tiles in 3 attempts";
  // The same pixels if the skirts were plain white (the seam the issue reported): the measure's
  // failing case, so that a passing normal render means something.
  std::vector<unsigned char> white = shot["normal"];
  for (std::size_t i = 0; i < skirt.size(); ++i)
    if (skirt[i]) white[3 * i] = white[3 * i + 1] = white[3 * i + 2] = 255;
  const double normal = seamContrast(shot["normal"], skirt, w, h), whiteContrast = seamContrast(white, skirt, w, h);
  std::cout << "close oblique view: " << shown << " skirt pixels shown (" << 100.0 * double(shown) / double(skirt.size())
            << " %), " << mismatched << " other pixels differ; contrast with the ground beside them: " << normal
            << " (textured skirts), " << whiteContrast << " (were they white)\n";
  ASSERT_GT(shown, 20u) << "no skirt shows in this view: the measure has nothing to measure";
  EXPECT_GT(whiteContrast, 3.0 * normal) << "the measure does not tell white skirts from textured ones";
  // measured (the same in every run once the view is still): 14 textured (thin skirt pixels are
  // blends with the ground), 393 were they white, and 44 when the skirts took the texture
  // coordinates of other vertices of their tile (the dark dashes along tile borders of issue 10)
  EXPECT_LT(normal, 25.0) << "skirts stand out from the ground beside them";
}
