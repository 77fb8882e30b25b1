tg_library(tg_terrain
  SOURCES grid.cpp adaptive.cpp tin_block.cpp error.cpp points_to_grid.cpp flatten.cpp sampler.cpp
          terrain_mesh.cpp drape.cpp feature_lines.cpp fuse.cpp water.cpp landcover.cpp
  PUBLIC_DEPS tg_data
  PRIVATE_DEPS Threads::Threads)
