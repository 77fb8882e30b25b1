// Polygon rasterisation through GDAL (see rasterize.hpp).
#include "io/rasterize.hpp"

#include <gdal_alg.h>

#include "core/diagnostics.hpp"
#include "io/gdal_util.hpp"

namespace tg::io {

std::vector<std::uint8_t> rasterizePolygons(const GridGeometry& grid, const std::vector<Polygon>& polygons) {
  std::vector<std::uint8_t> mask(grid.cells(), 0);
  if (grid.width <= 0 || grid.height <= 0 || polygons.empty()) return mask;
  ensureGdal();
  GdalErrorCapture capture;
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  if (!mem) throw Error("GDAL has no MEM driver, so polygons cannot be rasterised");
  DatasetPtr ds(mem->Create("", grid.width, grid.height, 1, GDT_Byte, nullptr));
  if (!ds) throw Error("GDAL could not make a " + std::to_string(grid.width) + " x " + std::to_string(grid.height) + " raster: " + capture.message());
  double gt[6] = {grid.x0, grid.dx, 0.0, grid.y0, 0.0, grid.dy};
  ds->SetGeoTransform(gt);
  std::vector<OGRGeometryH> geoms;
  for (const Polygon& p : polygons) {
    OGRGeometryH g = OGR_G_CreateGeometry(wkbPolygon);
    for (const Ring& ring : p.rings) {
      if (ring.size() < 3) continue;
      OGRGeometryH r = OGR_G_CreateGeometry(wkbLinearRing);
      for (const Point3& q : ring) OGR_G_AddPoint_2D(r, q.x, q.y);
      OGR_G_AddPoint_2D(r, ring.front().x, ring.front().y);
      OGR_G_AddGeometryDirectly(g, r);
    }
    geoms.push_back(g);
  }
  const int band = 1;
  const std::vector<double> burn(geoms.size(), 1.0);
  const CPLErr err = GDALRasterizeGeometries(GDALDataset::ToHandle(ds.get()), 1, &band, static_cast<int>(geoms.size()), geoms.data(),
                                             nullptr, nullptr, burn.data(), nullptr, nullptr, nullptr);
  for (OGRGeometryH g : geoms) OGR_G_DestroyGeometry(g);
  if (err != CE_None) throw Error("GDAL could not rasterise the polygons: " + capture.message());
  if (ds->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, grid.width, grid.height, mask.data(), grid.width, grid.height, GDT_Byte, 0, 0,
                                     nullptr) != CE_None)
    throw Error("GDAL could not read the rasterised polygons back: " + capture.message());
  return mask;
}

}  // namespace tg::io
