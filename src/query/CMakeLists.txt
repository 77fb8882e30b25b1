tg_library(tg_query
  SOURCES terrain_query.cpp viewshed.cpp distance.cpp answers.cpp features.cpp geographic.cpp viewshed_overlay.cpp
  PUBLIC_DEPS tg_data
  PRIVATE_DEPS tg_terrain Threads::Threads embree)
