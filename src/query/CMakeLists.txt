tg_library(tg_query
  SOURCES terrain_query.cpp viewshed.cpp viewshed_overlay.cpp distance.cpp answers.cpp features.cpp
  PUBLIC_DEPS tg_data
  PRIVATE_DEPS tg_terrain Threads::Threads embree)
