# meshoptimizer (found at the top level) encodes compressed geometry; libwebp (Debian libwebp-dev,
# pkg-config only) the WebP textures.
find_package(PkgConfig REQUIRED)
pkg_check_modules(WEBP REQUIRED IMPORTED_TARGET libwebp)
tg_library(tg_export
  SOURCES gltf.cpp gltf_compress.cpp image_encode.cpp
  PUBLIC_DEPS tg_data
  PRIVATE_DEPS meshoptimizer::meshoptimizer PkgConfig::WEBP)
target_compile_definitions(tg_export PRIVATE TG_VERSION="${PROJECT_VERSION}")
