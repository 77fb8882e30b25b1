tg_library(tg_ops
  SOURCES register_all.cpp heightmap_to_mesh.cpp
  add_buildings.cpp
  texture_mesh.cpp
  pointcloud_to_dem.cpp
  flatten_terrain.cpp rederive.cpp
  roads.cpp road_surface.cpp conform_roads.cpp road_extract.cpp choose.cpp
  PUBLIC_DEPS tg_graph tg_terrain tg_geom)
