tg_library(tg_tiles
  SOURCES tiles.cpp
  PUBLIC_DEPS tg_data tg_terrain tg_export
  PRIVATE_DEPS Threads::Threads)
