# benchmarks
add_executable(bench_terrain bench_terrain.cpp)
target_link_libraries(bench_terrain PRIVATE tg_terrain)
tg_target(bench_terrain)

# The paper's Table 1 row "a" through the whole pipeline (synthetic region -> build -> GLB).
add_executable(bench_table1 table1.cpp)
target_link_libraries(bench_table1 PRIVATE tg_app tg_synth)
tg_target(bench_table1)

# Road extraction accuracy (thesis 5.2) on the synthetic region and Delft (docs/roads.md).
add_executable(bench_roads_eval roads_eval.cpp)
target_link_libraries(bench_roads_eval PRIVATE tg_ops tg_io tg_synth)
tg_target(bench_roads_eval)

# Incremental builds: first build vs unchanged rebuild of the example theater (docs/incremental.md).
add_executable(bench_incremental incremental.cpp)
target_link_libraries(bench_incremental PRIVATE tg_app tg_synth)
tg_target(bench_incremental)

# The paper's Table 1 rows "Full large zone" and "Full zone split into 16 tiles" (3D Tiles and
# a 4 x 4 GLB split) at 1 m on growing areas of the synthetic region.
add_executable(bench_tiles bench_tiles.cpp)
target_link_libraries(bench_tiles PRIVATE tg_app tg_synth)
tg_target(bench_tiles)

# LAZ decoding speed (io/laz_decoder.hpp) on laz_samples/autzen_trim.laz (format 3) and the IGN
# file (format 8, layered): points per second per core, CPU seconds beside wall time, optionally
# next to npm laz-perf in the same run, with the ratios (lazperf.js; docs/sources.md).
add_executable(bench_laz bench_laz.cpp)
target_link_libraries(bench_laz PRIVATE tg_io Threads::Threads)
target_compile_definitions(bench_laz PRIVATE TG_BENCH_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
tg_target(bench_laz)

# Simulation queries (issue 13): line-of-sight throughput, the brute-force reference, and a
# viewshed next to gdal_viewshed in the same run (docs/queries.md).
add_executable(bench_query bench_query.cpp)
target_link_libraries(bench_query PRIVATE tg_query tg_io tg_synth tg_app)
tg_target(bench_query)

# theatergen serve (issue 13): single-query HTTP latency p50/p99 and throughput (docs/queries.md).
add_executable(bench_serve bench_serve.cpp)
target_link_libraries(bench_serve PRIVATE tg_serve tg_synth Threads::Threads)
tg_target(bench_serve)

# fogleman/hmm for bench_terrain --hmm (README, "Adaptive mesher vs greedy insertion"): not part
# of the build unless TG_HMM_SRC names a checkout's src/ folder (its triangulator and heightmap
# sources, unchanged); needs glm (Debian libglm-dev) and stb_image.h (libstb-dev).
set(TG_HMM_SRC "" CACHE PATH "fogleman/hmm src/ folder for bench_hmm_driver (optional)")
if(TG_HMM_SRC)
  find_path(TG_GLM_INCLUDE glm/glm.hpp REQUIRED)
  find_path(TG_STB_INCLUDE stb_image.h PATHS /usr/include/stb REQUIRED)
  add_executable(bench_hmm_driver hmm_driver.cpp ${TG_HMM_SRC}/triangulator.cpp ${TG_HMM_SRC}/heightmap.cpp)
  target_include_directories(bench_hmm_driver PRIVATE ${TG_HMM_SRC} ${TG_GLM_INCLUDE} ${TG_STB_INCLUDE})
  set_target_properties(bench_hmm_driver PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
  # hmm's own release flags (its Makefile): -O3 -march=native -flto -DNDEBUG
  target_compile_options(bench_hmm_driver PRIVATE -O3 -march=native -flto -DNDEBUG -w)
  target_link_options(bench_hmm_driver PRIVATE -flto -O3)
  find_package(Threads REQUIRED)
  target_link_libraries(bench_hmm_driver PRIVATE Threads::Threads)
endif()
