# One place that gives every theatergen target the same language level and warnings.
#   tg_target(<target>)  - C++20, no extensions, strict warnings (errors when TG_WERROR=ON)
option(TG_WERROR "Treat compiler warnings as errors" ON)
option(TG_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)

function(tg_target target)
  set_target_properties(${target} PROPERTIES
    CXX_STANDARD 20 CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF
    POSITION_INDEPENDENT_CODE ON)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
    -Woverloaded-virtual -Wformat=2 -Wimplicit-fallthrough
    # GCC 12 false positives on std::string at -O2+ (GCC PR 105651)
    $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>
    $<$<BOOL:${TG_WERROR}>:-Werror>)
  if(TG_SANITIZE)
    # GCC 12 reports false maybe-uninitialized inside libstdc++ (<regex>, std::function) under -fsanitize.
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
                           $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# tg_library(<name> SOURCES ... DEPS ...) : a static library for one src/ folder.
function(tg_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  tg_target(${name})
endfunction()
