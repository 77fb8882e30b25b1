# tests for src/query: the surface against the grid mesher, sight lines against a brute-force
# reference (synthetic region, taunton), viewsheds against per-cell references and gdal_viewshed;
# buildings and roads (Embree) against brute-force references, top surfaces, features.
tg_test(test_query SOURCES test_terrain_query.cpp test_distance.cpp test_heights.cpp DEPS tg_query tg_terrain tg_synth tg_io tg_geo PROJ::proj)
tg_test(test_query_features SOURCES test_features.cpp DEPS tg_app tg_query tg_synth tg_io)
add_dependencies(test_query_features theatergen)
tg_test(test_query_built SOURCES test_built_theater.cpp DEPS tg_app tg_query tg_synth tg_io tg_geo)
add_dependencies(test_query_built theatergen)
