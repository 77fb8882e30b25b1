# meshoptimizer encodes compressed geometry, libwebp the WebP textures (both found at the top level).
tg_library(tg_export
  SOURCES gltf.cpp gltf_instances.cpp gltf_metadata.cpp gltf_feature_table.cpp gltf_compress.cpp image_encode.cpp scene_files.cpp obj.cpp collada.cpp opendrive.cpp opendrive_junctions.cpp
  PUBLIC_DEPS tg_data
  PRIVATE_DEPS meshoptimizer::meshoptimizer PkgConfig::WEBP)
target_compile_definitions(tg_export PRIVATE TG_VERSION="${PROJECT_VERSION}")
