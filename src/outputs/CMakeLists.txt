# Output formats: one file per format, registered in register_all.cpp (outputs/output.hpp).
# meshoptimizer simplifies the coarser levels of a paged OpenFlight database (model_pages.cpp).
tg_library(tg_outputs
  SOURCES output.cpp register_all.cpp scene_input.cpp georef_sidecars.cpp
          gltf_output.cpp tileset_output.cpp tiled_input.cpp obj_output.cpp openflight_output.cpp collada_output.cpp model_pages.cpp
          quantized_mesh_output.cpp opendrive_output.cpp geotiff_output.cpp
  PUBLIC_DEPS tg_graph tg_tiles tg_export tg_terrain tg_osg
  PRIVATE_DEPS meshoptimizer::meshoptimizer tg_io)
