find_package(GTest REQUIRED)
include(GoogleTest)

# Shared helpers: paths to shared data and the glTF validator.
add_library(tg_test_support STATIC support/support.cpp support/cesium.cpp support/implicit.cpp support/mutate.cpp support/landcover_read.cpp)
target_include_directories(tg_test_support PUBLIC ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tg_test_support PUBLIC tg_core GTest::gtest PRIVATE meshoptimizer::meshoptimizer)
target_compile_definitions(tg_test_support PUBLIC
  TG_SHARED_DATA="${TG_SHARED_DATA}"
  TG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TG_VALIDATOR="${PROJECT_SOURCE_DIR}/tools/validate-gltf.mjs"
  TG_BINARY_DIR="${PROJECT_BINARY_DIR}")
tg_target(tg_test_support)

# tg_test(<name> SOURCES ... DEPS ...): one GoogleTest executable, its tests registered with CTest.
function(tg_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} tg_test_support GTest::gtest_main)
  tg_target(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

# Optional libFuzzer targets fuzz_las, fuzz_ows (tests/io) and fuzz_scene (tests/scene): the
# libraries they exercise get coverage instrumentation. scripts/fuzz.sh configures and runs them.
option(TG_FUZZ "Build the libFuzzer targets (needs CC=clang CXX=clang++)" OFF)
if(TG_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TG_FUZZ=ON needs clang (configure with CC=clang CXX=clang++)")
  endif()
  foreach(lib tg_core tg_geo tg_scene tg_io)
    target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link)
  endforeach()
endif()

add_subdirectory(core)
add_subdirectory(geo)
add_subdirectory(io)
add_subdirectory(scene)
add_subdirectory(graph)
add_subdirectory(ops)
add_subdirectory(terrain)
add_subdirectory(export)
add_subdirectory(outputs)
add_subdirectory(query)
add_subdirectory(serve)
add_subdirectory(synth)
add_subdirectory(cli)

# The architecture's size limits (docs/architecture.md): no function in src/ over 150 lines, no
# file over 800 (tools/source_sizes.py lists the offenders).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME SourceSizes COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/source_sizes.py ${PROJECT_SOURCE_DIR}/src)
