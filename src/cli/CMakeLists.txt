# cpp-httplib (Debian libcpp-httplib-dev: header + shared library, found through pkg-config).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
tg_library(tg_app
  SOURCES app.cpp built_theater.cpp process.cpp query.cpp view.cpp view_page.cpp
  PUBLIC_DEPS tg_scene tg_graph tg_ops tg_io tg_outputs tg_synth tg_plugin tg_query tg_serve
  PRIVATE_DEPS PkgConfig::HTTPLIB Threads::Threads)
# `theatergen view` finds CesiumJS in the source tree's tools/ (npm ci) unless told otherwise.
target_compile_definitions(tg_app PRIVATE TG_CESIUM_DIR="${PROJECT_SOURCE_DIR}/tools/node_modules/cesium/Build/Cesium")
# MPI (Debian's OpenMPI) is optional: without it the CLI builds, and mpirun runs whole builds.
find_package(MPI COMPONENTS C QUIET)
add_executable(theatergen main.cpp cluster.cpp)
target_link_libraries(theatergen PRIVATE tg_app CLI11::CLI11)
if(MPI_C_FOUND)
  target_link_libraries(theatergen PRIVATE MPI::MPI_C)
  target_compile_definitions(theatergen PRIVATE THEATERGEN_MPI)
endif()
target_compile_definitions(theatergen PRIVATE TG_VERSION="${PROJECT_VERSION}")
tg_target(theatergen)
