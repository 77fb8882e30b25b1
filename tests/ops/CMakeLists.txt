# tests for src/ops (one tg_test per operation)
tg_test(test_texture SOURCES test_texture.cpp DEPS tg_app tg_io tg_synth GDAL::GDAL PROJ::proj)
tg_test(test_buildings SOURCES test_buildings.cpp DEPS tg_app tg_geom tg_terrain GDAL::GDAL)
tg_test(test_flatten SOURCES test_flatten.cpp DEPS tg_app tg_io tg_synth)
tg_test(test_pointcloud_dem SOURCES test_pointcloud_dem.cpp DEPS tg_app tg_io tg_synth tg_terrain)
tg_test(test_roads SOURCES test_roads.cpp DEPS tg_app tg_io tg_synth tg_ops)

tg_test(test_vegetation SOURCES test_vegetation.cpp DEPS tg_app tg_ops tg_terrain)
