tg_library(tg_synth
  SOURCES region.cpp region_dem.cpp
  PUBLIC_DEPS tg_data
  PRIVATE_DEPS tg_io)
