// Fuzz regression (ctest, normal compiler): the libFuzzer entry point of fuzz_ows.cpp fed
// deterministic mutations of real server answers made here with GDAL (PNG grey, RGBA and
// paletted, JPEG, GeoTIFF coverages plain and deflated, a sparse GeoTIFF declaring 40,000 x 40,000
// cells), GML and GeoJSON features, OGC exception reports, and the kept corpus tests/fuzz/ows.
// It must never abort. With TG_FUZZ_SEED_DIR set it also writes the seeds there, as the
// libFuzzer run's starting corpus (scripts/fuzz.sh).
#include <gtest/gtest.h>

#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <cpl_vsi.h>

#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "support/mutate.hpp"
#include "support/support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace fs = std::filesystem;

namespace {

// The bytes of a `w` x `h` raster of `bands` bands written by `driver` (through /vsimem/).
std::string rasterBytes(const char* driver, int w, int h, int bands, GDALDataType type, bool georef, char** options = nullptr,
                        bool palette = false) {
  GDALAllRegister();
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  GDALDataset* ds = mem->Create("", w, h, bands, type, nullptr);
  for (int b = 1; b <= bands; ++b) {
    std::vector<float> v(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<float>((i * 7 + static_cast<std::size_t>(b) * 31) % 200);
    EXPECT_EQ(ds->GetRasterBand(b)->RasterIO(GF_Write, 0, 0, w, h, v.data(), w, h, GDT_Float32, 0, 0, nullptr), CE_None);
  }
  if (palette) {
    GDALColorTable ct;
    for (int i = 0; i < 256; ++i) {
      const GDALColorEntry e{static_cast<short>(i), static_cast<short>(255 - i), 40, static_cast<short>(i < 128 ? 255 : 100)};
      ct.SetColorEntry(i, &e);
    }
    ds->GetRasterBand(1)->SetColorTable(&ct);
    ds->GetRasterBand(1)->SetColorInterpretation(GCI_PaletteIndex);
  }
  if (georef) {
    double gt[6] = {1841000, 2, 0, 5172000, 0, -2};
    ds->SetGeoTransform(gt);
    OGRSpatialReference srs;
    srs.importFromEPSG(3946);
    ds->SetSpatialRef(&srs);
  }
  const std::string name = std::string("/vsimem/fuzz_seed_") + driver;
  GDALDataset* out = GetGDALDriverManager()->GetDriverByName(driver)->CreateCopy(name.c_str(), ds, FALSE, options, nullptr, nullptr);
  GDALClose(out);
  GDALClose(ds);
  vsi_l_offset n = 0;
  GByte* p = VSIGetMemFileBuffer(name.c_str(), &n, TRUE);
  std::string bytes(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n));
  CPLFree(p);
  return bytes;
}

// A GeoTIFF that declares 40,000 x 40,000 cells and holds none (a few hundred bytes).
std::string sparseTiff() {
  GDALAllRegister();
  char** o = CSLSetNameValue(nullptr, "SPARSE_OK", "TRUE");
  o = CSLSetNameValue(o, "TILED", "YES");
  GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create("/vsimem/fuzz_sparse.tif", 40000, 40000, 1, GDT_Float32, o);
  CSLDestroy(o);
  double gt[6] = {1841000, 1, 0, 5172000, 0, -1};
  ds->SetGeoTransform(gt);
  GDALClose(ds);
  vsi_l_offset n = 0;
  GByte* p = VSIGetMemFileBuffer("/vsimem/fuzz_sparse.tif", &n, TRUE);
  std::string bytes(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n));
  CPLFree(p);
  return bytes;
}

// The fuzz input: decoder, asked width and height, body.
std::string input(int which, int w, int h, const std::string& body) {
  return std::string{static_cast<char>(which), static_cast<char>(w - 1), static_cast<char>(h - 1)} + body;
}

std::vector<std::string> seeds() {
  std::vector<std::string> s;
  s.push_back(input(0, 8, 8, rasterBytes("PNG", 8, 8, 1, GDT_Byte, false)));
  s.push_back(input(0, 8, 6, rasterBytes("PNG", 8, 6, 4, GDT_Byte, false)));
  s.push_back(input(0, 8, 8, rasterBytes("PNG", 8, 8, 1, GDT_Byte, false, nullptr, true)));
  s.push_back(input(0, 16, 8, rasterBytes("JPEG", 16, 8, 3, GDT_Byte, false)));
  s.push_back(input(2, 1, 1, rasterBytes("GTiff", 16, 16, 1, GDT_Float32, true)));
  char** deflate = CSLSetNameValue(nullptr, "COMPRESS", "DEFLATE");
  s.push_back(input(2, 1, 1, rasterBytes("GTiff", 16, 12, 1, GDT_Float32, true, deflate)));
  CSLDestroy(deflate);
  s.push_back(input(2, 1, 1, sparseTiff()));
  s.push_back(input(4, 1, 1, rasterBytes("GTiff", 9, 9, 1, GDT_Int16, true)));
  const fs::path kept = tg::test::sourceDir() / "tests/fuzz/ows";
  std::vector<fs::path> files;
  if (fs::is_directory(kept))
    for (const auto& e : fs::directory_iterator(kept))
      if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    // kept text answers: <decoder>_<name>.<ext>, the decoder as a digit
    const std::string name = f.filename().string();
    s.push_back(input(name[0] - '0', 8, 8, tg::test::readFile(f)));
  }
  return s;
}

}  // namespace

TEST(OwsFuzz, MutatedAnswersNeverCrashOrOverAllocate) {
  const std::vector<std::string> s = seeds();
  ASSERT_GE(s.size(), 12u) << "the kept corpus tests/fuzz/ows was not found";
  if (const char* dir = std::getenv("TG_FUZZ_SEED_DIR")) {
    fs::create_directories(dir);
    for (std::size_t i = 0; i < s.size(); ++i) std::ofstream(fs::path(dir) / ("seed" + std::to_string(i)), std::ios::binary) << s[i];
  }
  const std::vector<std::string> tokens = {"<", ">", "</", "<![CDATA[", "&amp;", "&#0;", "\"", "{", "}", "[", "]", "null",
                                           "1e999", "-1e308", "NaN", std::string(4, '\xff'), std::string(4, '\0'),
                                           "<gml:posList>", "\"coordinates\":", "srsName=\"EPSG:4326\""};
  std::size_t runs = 0;
  for (const std::string& m : tg::test::mutants(s, 3000, 20261221, tokens, 1 << 18)) {
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(m.data()), m.size());
    ++runs;
  }
  EXPECT_EQ(runs, 3000u);
}
