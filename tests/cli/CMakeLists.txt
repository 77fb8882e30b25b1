# End-to-end tests: descriptions built through the App (and the CLI binary) on real shared data.
# GDAL is linked here only as an independent referee that reads the rasters the tests compare to.
tg_test(test_e2e SOURCES test_e2e.cpp test_cli.cpp test_memory.cpp test_honest_data.cpp DEPS tg_app tg_terrain GDAL::GDAL)
add_dependencies(test_e2e theatergen)

# The real-data examples (examples/real/), built as shipped on ../shared/data.
tg_test(test_examples SOURCES test_examples.cpp DEPS tg_app)

# External processes (O2) and plugins.
tg_test(test_process SOURCES test_process.cpp DEPS tg_app)
add_dependencies(test_process theatergen)
tg_test(test_plugins SOURCES test_plugins.cpp DEPS tg_graph)
target_link_libraries(test_plugins PRIVATE ${CMAKE_DL_LIBS})
add_dependencies(test_plugins theatergen theatergen_example theatergen_wrong_version theatergen_no_note)
tg_plugin_module(theatergen_wrong_version SOURCES plugin_wrong_version.cpp
                 OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests/plugins-wrong-version)
tg_plugin_module(theatergen_no_note SOURCES plugin_no_note.cpp
                 OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests/plugins-no-note)

# Incremental builds (node cache, kept outputs).
tg_test(test_incremental SOURCES test_incremental.cpp DEPS tg_app tg_synth)
add_dependencies(test_incremental theatergen)

# theatergen view and the CesiumJS headless-Chromium harness (skipped without chromium / tools/node_modules).
tg_test(test_view SOURCES test_view.cpp test_view_skirts.cpp DEPS tg_app tg_synth)
add_dependencies(test_view theatergen)

# Decisions (issue 15): quality measures, choose, conditions, incremental decisions; GDAL makes the copies.
tg_test(test_decisions SOURCES test_decisions.cpp DEPS tg_app GDAL::GDAL)
add_dependencies(test_decisions theatergen)
