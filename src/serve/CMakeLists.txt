# `theatergen serve` (the local simulation service) and the folder serving `view` shares; the only
# layer besides cli that knows cpp-httplib (Debian libcpp-httplib-dev, found through pkg-config).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
tg_library(tg_serve
  SOURCES http_files.cpp endpoints.cpp openapi.cpp server.cpp
  PUBLIC_DEPS tg_query PkgConfig::HTTPLIB
  PRIVATE_DEPS tg_io tg_export Threads::Threads)
