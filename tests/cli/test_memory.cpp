// Issue 11, item 7: every node is estimated before it is read, against --max-memory.
//
// The fixture is a sparse GeoTIFF of 100,000 x 100,000 cells (a few KiB on disk, 40 GB as
// floats, 560 GB as a grid mesh): before the estimate, meshing it whole into a GLB only ended when
// an allocation failed outright.
#include <gtest/gtest.h>

#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <fstream>

#include "support/support.hpp"

namespace fs = std::filesystem;
using tg::test::run;

namespace {

std::string exe() { return tg::test::theatergenExe().string(); }

// A 100,000 x 100,000 Float32 GeoTIFF (1 m cells, EPSG:3946) whose tiles are all absent.
fs::path sparseDem(const fs::path& dir) {
  GDALAllRegister();
  const fs::path file = dir / "huge.tif";
  GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("GTiff");
  char** opts = nullptr;
  opts = CSLSetNameValue(opts, "TILED", "YES");
  opts = CSLSetNameValue(opts, "SPARSE_OK", "TRUE");
  opts = CSLSetNameValue(opts, "BIGTIFF", "YES");
  GDALDataset* ds = drv->Create(file.c_str(), 100000, 100000, 1, GDT_Float32, opts);
  CSLDestroy(opts);
  EXPECT_NE(ds, nullptr);
  if (!ds) return file;
  double gt[6] = {1800000, 1, 0, 5300000, 0, -1};
  ds->SetGeoTransform(gt);
  OGRSpatialReference srs;
  srs.importFromEPSG(3946);
  ds->SetSpatialRef(&srs);
  GDALClose(ds);
  return file;
}

fs::path description(const fs::path& dir, const std::string& bbox) {
  const fs::path file = dir / ("d" + std::to_string(std::hash<std::string>{}(bbox) % 1000) + ".json");
  std::ofstream(file) << R"({
    "Sources": [ { "id": "S", "type": "localAccess", "path": "huge.tif", "format": "GTiff" } ],
    "Populate": [ { "source": "S", "id": "Dem")" << bbox << R"( } ],
    "Build": [ { "operation": "HeightMapToMesh", "input": "Dem", "id": "Terrain" } ],
    "Outputs": [ { "format": "GLTF", "data": ["Terrain"], "file": "out/t.glb" } ]
  })";
  return file;
}

}  // namespace

TEST(MemoryLimit, AHugeAcquisitionIsRefusedBeforeAnythingIsRead) {
  const fs::path dir = tg::test::scratchDir("memory_huge");
  sparseDem(dir);
  ASSERT_LT(fs::file_size(dir / "huge.tif"), 10u << 20) << "the fixture is sparse";
  const fs::path whole = description(dir, "");
  std::string out;
  // The default limit (3/4 of this machine's memory) is far below 560 GB.
  EXPECT_EQ(run({exe(), "build", whole.string(), "--no-cache"}, &out), 1) << out;
  EXPECT_NE(out.find("/Build/0"), std::string::npos) << "names the block: " << out;
  EXPECT_NE(out.find("'Terrain' would hold about 522 GiB"), std::string::npos) << out;
  EXPECT_NE(out.find("grid terrain of 'Dem': 10000000000 cells at 56 bytes each"), std::string::npos) << "says what it counted: " << out;
  EXPECT_NE(out.find("more than --max-memory"), std::string::npos) << out;
  EXPECT_NE(out.find("tiled output"), std::string::npos) << "suggests a tiled output: " << out;
  EXPECT_NE(out.find("smaller bbox or a coarser \"resolution\" on 'Dem'"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir / "out" / "t.glb"));

  // 200 m x 200 m of it fits, and builds.
  const fs::path small = description(dir, R"(, "bbox": [1850000, 5250000, 1850200, 5250200])");
  EXPECT_EQ(run({exe(), "build", small.string(), "--no-cache"}, &out), 0) << out;
  EXPECT_TRUE(fs::exists(dir / "out" / "t.glb"));
  fs::remove(dir / "out" / "t.glb");

  // An explicit limit: 202 x 202 cells (the bbox and its one-cell margin) of 4 bytes, and 56 bytes
  // per cell meshed, need about 2.3 MB.
  EXPECT_EQ(run({exe(), "build", small.string(), "--no-cache", "--max-memory", "2M"}, &out), 1) << out;
  EXPECT_NE(out.find("'Terrain' would hold about 2.18 MiB"), std::string::npos) << out;
  EXPECT_NE(out.find("more than --max-memory 2.00 MiB"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir / "out" / "t.glb"));
  EXPECT_EQ(run({exe(), "build", small.string(), "--no-cache", "--max-memory", "3M"}, &out), 0) << out;
  // Not a size: a usage error.
  EXPECT_EQ(run({exe(), "build", small.string(), "--max-memory", "8X"}, &out), 2) << out;
  EXPECT_NE(out.find("not a size"), std::string::npos) << out;
}
