tg_library(tg_export
  SOURCES gltf.cpp image_encode.cpp scene_files.cpp obj.cpp collada.cpp
  PUBLIC_DEPS tg_data)
target_compile_definitions(tg_export PRIVATE TG_VERSION="${PROJECT_VERSION}")
