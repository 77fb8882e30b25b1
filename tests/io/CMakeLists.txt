# tests for src/io: local sources through GDAL/OGR, on the shared datasets and on fixtures made
# with gdal-bin tools (gdal_translate, gdal_create, gdalwarp, ogr2ogr) in scratch folders.
tg_test(test_io
  SOURCES test_sources.cpp test_raster_sources.cpp test_vector_sources.cpp test_height_sampler.cpp
  DEPS tg_io)

# LAS reader (src/io/las_*): shared LAS files, hand-built 1.4 files, acquisitions, and the fuzz
# regression that feeds the libFuzzer entry point (fuzz_las.cpp) deterministic mutations.
tg_test(test_las
  SOURCES test_las.cpp test_las_fuzz.cpp fuzz_las.cpp test_laz.cpp test_laz_encoder.cpp test_laz_waveforms.cpp test_laz_pointwise.cpp laz_pointwise_encoder.cpp test_laz_channels.cpp laz_layered_encoder.cpp test_copc.cpp
  DEPS tg_io)

# OWS answer decoders (src/io/ows_w*.cpp): the fuzz regression of fuzz_ows.cpp (no server needed).
tg_test(test_ows_fuzz
  SOURCES test_ows_fuzz.cpp fuzz_ows.cpp
  DEPS tg_io GDAL::GDAL)

# Optional libFuzzer targets (clang only, -DTG_FUZZ=ON; tests/CMakeLists.txt, scripts/fuzz.sh).
if(TG_FUZZ)
  foreach(target fuzz_las fuzz_ows)
    add_executable(${target} ${target}.cpp)
    target_link_libraries(${target} PRIVATE tg_io GDAL::GDAL)
    tg_target(${target})
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# Geoserver sources (src/io/ows, src/io/http) against real OGC servers on 127.0.0.1: MapServer
# behind lighttpd and PyWPS (scripts/ows-server.sh), and a fault-injecting server
# (fault_server.py). The servers start once for the whole binary, so it runs as ONE CTest test.
add_executable(test_ows test_ows.cpp)
target_link_libraries(test_ows PRIVATE tg_io tg_synth tg_app tg_test_support GTest::gtest_main)
tg_target(test_ows)
add_dependencies(test_ows theatergen)  # the CLI flags --cache / --offline are run too
add_test(NAME test_ows COMMAND test_ows)
set_tests_properties(test_ows PROPERTIES TIMEOUT 900)
