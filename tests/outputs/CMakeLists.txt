# tests for src/outputs: the registry, and the terrain recipe and history the formats read
tg_test(test_outputs SOURCES test_outputs.cpp DEPS tg_app tg_io tg_synth)
# OBJ, OPENFLIGHT, COLLADA against the GLB of the same build, read back with OpenSceneGraph (tg_osg)
tg_test(test_model_formats SOURCES test_model_formats.cpp DEPS tg_app tg_io tg_synth tg_osg)
# QUANTIZED_MESH: a decoder from the specification reads every tile (zlib for gzip, GDAL for the DEM)
tg_test(test_quantized_mesh SOURCES test_quantized_mesh.cpp DEPS tg_app tg_io tg_synth ZLIB::ZLIB GDAL::GDAL)
# OPENDRIVE against the road mesh of the same build (an XML reader and an OpenDRIVE evaluator of its own)
tg_test(test_opendrive SOURCES test_opendrive.cpp DEPS tg_app tg_io tg_synth)
