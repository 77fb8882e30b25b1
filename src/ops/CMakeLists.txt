tg_library(tg_ops
  SOURCES register_all.cpp heightmap_to_mesh.cpp
  add_buildings.cpp
  texture_mesh.cpp
  pointcloud_to_dem.cpp
  flatten_terrain.cpp rederive.cpp
  roads.cpp road_surface.cpp conform_roads.cpp road_extract.cpp choose.cpp
  fuse_elevation.cpp
  add_water.cpp water_crossings.cpp
  add_vegetation.cpp vegetation_classes.cpp vegetation_models.cpp vegetation_place.cpp
  add_landcover.cpp
  PUBLIC_DEPS tg_graph tg_terrain tg_geom
  PRIVATE_DEPS tg_io)
