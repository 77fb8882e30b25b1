# tests for src/outputs: the registry, and the terrain recipe and history the formats read
tg_test(test_outputs SOURCES test_outputs.cpp DEPS tg_app tg_io tg_synth)
