# tests for src/scene: parsing, validation (tests/scene/invalid/*.json + *.expected), JSON Schema
tg_test(test_scene
  SOURCES test_scene.cpp test_catalog.cpp test_scene_fuzz.cpp fuzz_scene.cpp test_expr.cpp
  DEPS tg_scene)
target_compile_definitions(test_scene PRIVATE TG_SCENE_TESTS="${CMAKE_CURRENT_SOURCE_DIR}")

# Optional libFuzzer target (clang only, -DTG_FUZZ=ON; scripts/fuzz.sh).
if(TG_FUZZ)
  add_executable(fuzz_scene fuzz_scene.cpp test_catalog.cpp)
  target_link_libraries(fuzz_scene PRIVATE tg_scene)
  tg_target(fuzz_scene)
  target_compile_options(fuzz_scene PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_scene PRIVATE -fsanitize=fuzzer)
endif()
