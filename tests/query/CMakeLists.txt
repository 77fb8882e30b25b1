# tests for src/query: the surface against the grid mesher, sight lines against a brute-force
# reference (synthetic region, taunton), viewsheds against per-cell references and gdal_viewshed.
tg_test(test_query SOURCES test_terrain_query.cpp test_distance.cpp test_heights.cpp DEPS tg_query tg_terrain tg_synth tg_io tg_geo PROJ::proj)
