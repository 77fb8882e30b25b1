find_package(CURL REQUIRED)
find_package(OpenSSL REQUIRED)
tg_library(tg_io
  SOURCES sources.cpp writers.cpp gdal_util.cpp las_header.cpp las_reader.cpp laz_decoder.cpp copc.cpp laz_items.cpp laz_items_v1.cpp laz_fields.cpp laz_point14.cpp laz_items14.cpp
          arith_decoder.cpp raster_reader.cpp gdal_height_sampler.cpp
          vector_reader.cpp nodata_sentinels.cpp source_crs.cpp
          http.cpp rasterize.cpp ows.cpp ows_common.cpp ows_wms.cpp ows_wfs.cpp ows_wcs.cpp ows_wps.cpp ows_where.cpp
  PUBLIC_DEPS tg_data tg_scene
  PRIVATE_DEPS GDAL::GDAL CURL::libcurl OpenSSL::Crypto)
