#!/usr/bin/env bash
# Runs the libFuzzer targets (Debian's clang, ASan + UBSan) for a bounded time each on a kept
# corpus: fuzz_scene (the description language), fuzz_las (the LAS reader), fuzz_ows (OGC server
# answers). Any crash, leak, sanitizer report, over-allocation or timeout fails the script and
# leaves the input under build/fuzz/artifacts/.
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET]   (default 60; env FUZZ_SECONDS)
#
# The corpus starts from tests/fuzz/<target>/ (kept in git), the descriptions of tests/scene and
# examples/, LAS files of ../shared/data (their first 16 KiB), its small LAZ samples, small cuts of
# its layered IGN LAZ and point-wise LAZ of LASzip 1.x and format 5 made from its samples (test_las
# LasFuzz.*SeedsForTheCorpus) when present, and the OWS answers the ctest regression makes with GDAL
# (test_ows_fuzz, TG_FUZZ_SEED_DIR); what libFuzzer finds on top stays in build/fuzz/corpus/ for the
# next run.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-${FUZZ_SECONDS:-60}}"
build=build/fuzz
export CCACHE_DIR="${CCACHE_DIR:-$PWD/.ccache}"
launcher=()
command -v ccache >/dev/null 2>&1 && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
CC=clang CXX=clang++ cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTG_FUZZ=ON -DTG_SANITIZE=ON \
  -DTG_WERROR=OFF "${launcher[@]}" >/dev/null
cmake --build "$build" -j "$(nproc)" --target fuzz_scene fuzz_las fuzz_ows test_ows_fuzz test_las

corpus="$build/corpus"
mkdir -p "$corpus"/{scene,las,ows} "$build/artifacts"
cp -f tests/fuzz/scene/*.json tests/scene/valid/*.json tests/scene/invalid/*.json examples/*.json "$corpus/scene/" 2>/dev/null || true
data="${TG_SHARED_DATA:-../shared/data}"
if [ -d "$data" ]; then
  find "$data" -maxdepth 2 -name '*.las' -size -2000M | sort | head -12 | while read -r f; do
    head -c 16384 "$f" > "$corpus/las/$(basename "$f" .las)"
  done
  # LAZ whole (the chunk table is at the end): the small point-wise samples
  find "$data/laz_samples" -maxdepth 1 -name '*.laz' -size -64k 2>/dev/null | sort | while read -r f; do
    cp -f "$f" "$corpus/las/$(basename "$f")"
  done
fi
TG_FUZZ_SEED_DIR="$PWD/$corpus/ows" "$build/tests/io/test_ows_fuzz" --gtest_brief=1 >/dev/null
# layered LAZ (format 8): small cuts of the shared IGN file, and LASzip 1.x and format 5 LAZ made by the
# tests' encoder from the shared samples, made by the LAS test (nothing kept in git)
TG_FUZZ_SEED_DIR="$PWD/$corpus/las" "$build/tests/io/test_las" \
  --gtest_filter='LasFuzz.LayeredSeedsForTheCorpus:LasFuzz.PointwiseSeedsForTheCorpus' --gtest_brief=1 >/dev/null
for f in tests/fuzz/ows/*; do
  # kept text answers are named <decoder digit>_<name>: the input is decoder, width, height, body
  d="$(basename "$f" | cut -c1)"
  { printf "\\x0$d\\x07\\x07"; cat "$f"; } > "$corpus/ows/kept_$(basename "$f")"
done

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:allocator_may_return_null=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
status=0
for t in scene:tests/scene/fuzz_scene las:tests/io/fuzz_las ows:tests/io/fuzz_ows; do
  name="${t%%:*}"
  bin="$build/${t#*:}"
  echo "fuzz: $name for ${seconds} s ($(ls "$corpus/$name" | wc -l) corpus inputs)"
  if ! "$bin" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=1024 -malloc_limit_mb=512 -max_len=262144 \
       -print_final_stats=1 -artifact_prefix="$build/artifacts/$name-" "$corpus/$name" > "$build/$name.log" 2>&1; then
    echo "fuzz: $name FAILED (see $build/$name.log and $build/artifacts/)"
    tail -40 "$build/$name.log"
    status=1
  else
    grep -E '^stat::number_of_executed_units|^stat::peak_rss_mb' "$build/$name.log" | sed "s/^/fuzz: $name /"
  fi
done
exit $status
