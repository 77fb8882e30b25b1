tg_library(tg_data
  SOURCES mesh.cpp codec.cpp image_ops.cpp instances.cpp
  PUBLIC_DEPS tg_geo)
