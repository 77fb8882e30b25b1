cmake_minimum_required(VERSION 3.25)
project(theatergen VERSION 0.1.0 LANGUAGES C CXX)

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(TheatergenTarget)

option(TG_BUILD_TESTS "Build the test suite" ON)
set(TG_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of real public datasets used by end-to-end tests (skipped when absent)")

find_package(GDAL 3.6 CONFIG REQUIRED)
find_package(PROJ CONFIG REQUIRED)
find_package(GEOS 3.10 CONFIG REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(Threads REQUIRED)
# gzip of quantized-mesh tiles (src/tiles/quantized_mesh.cpp): Debian zlib1g-dev.
find_package(ZLIB REQUIRED)
# Compressed glTF geometry (EXT_meshopt_compression): Debian libmeshoptimizer-dev 0.18 ships a CMake
# config; the writer (src/export) encodes with it, the tests' glTF reader decodes with it.
find_package(meshoptimizer 0.18 CONFIG REQUIRED)
# WebP textures (EXT_texture_webp): Debian libwebp-dev, pkg-config only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(WEBP REQUIRED IMPORTED_TARGET libwebp)
# Ray casting against the buildings and roads of the simulation queries (src/query/features.cpp):
# Debian libembree-dev 3.13 ships a CMake config (target `embree`).
find_package(embree 3 CONFIG REQUIRED)

add_subdirectory(src)
add_subdirectory(plugins)
add_subdirectory(bench)
if(TG_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
