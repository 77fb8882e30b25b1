# Tiled terrain outputs: the tileset tiler (quadtree, meshing jobs, resume records), the tileset
# writer (tileset.json) and the GLB split, over the shared tile pieces; quantized-mesh terrain.
tg_library(tg_tiles
  SOURCES tiler.cpp tile_instances.cpp tileset_writer.cpp implicit_writer.cpp glb_split.cpp tile_parts.cpp tile_water.cpp tile_records.cpp georeference.cpp
          quantized_mesh.cpp image_pyramid.cpp
  PUBLIC_DEPS tg_data tg_terrain tg_export
  PRIVATE_DEPS Threads::Threads ZLIB::ZLIB meshoptimizer::meshoptimizer)
