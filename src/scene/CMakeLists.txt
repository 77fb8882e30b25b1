tg_library(tg_scene
  SOURCES parse.cpp validate.cpp catalog.cpp schema.cpp expr.cpp
  PUBLIC_DEPS tg_core tg_geo)
