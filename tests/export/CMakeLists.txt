# tests for src/export
tg_test(test_export SOURCES test_gltf.cpp DEPS tg_export)
tg_test(test_gltf_compress SOURCES test_gltf_compress.cpp DEPS tg_export PkgConfig::WEBP)
tg_test(test_tiles SOURCES test_tiles.cpp DEPS tg_app)
tg_test(test_tile_cracks SOURCES test_tile_cracks.cpp DEPS tg_app)
tg_test(test_georef SOURCES test_georef.cpp DEPS tg_app)
tg_test(test_model_writers SOURCES test_obj_collada.cpp DEPS tg_export tg_osg)
