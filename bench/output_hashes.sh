#!/usr/bin/env bash
# Builds every example description and prints a SHA-256 of every file it writes, so a change that
# must not change behaviour (a refactoring) can be checked: run it before and after, diff the two.
#
#   bench/output_hashes.sh [BUILD_DIR]      (default: build/release)
#
# The outputs hold absolute paths (asset.extras: the description, the source files), so every
# run builds in the same folder, $TG_HASH_DIR (default /tmp/theatergen-hashes), from copies of
# the descriptions made there, with the shared data folder named by its real path: runs from
# different checkouts of the same code print the same hashes. Runs are serialised (flock).
#
# Inputs: the synthetic regions (theatergen synth, as scripts/example.sh and docs/roads.md make
# them), the real datasets in ../shared/data (or $TG_SHARED_DATA; examples that need a missing
# dataset are listed as skipped), the local MapServer of scripts/ows-server.sh on port 8642 for
# examples/geoserver.json (skipped when it cannot start). Listing 1 runs gdal_contour, so its
# example is built with --allow-exec. Every build is a clean one (--no-cache) with 2 threads.
# Output: "<sha256>  <example>/<file>" lines, sorted, then "skipped: ..." lines. The build cache,
# reports and the example descriptions' copies are not hashed. Takes about 1 min on 2 cores.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
build="$(cd "${1:-$repo/build/release}" && pwd)"
out="${TG_HASH_DIR:-/tmp/theatergen-hashes}"
[ -z "${2:-}" ] || echo "output_hashes: building in $out (TG_HASH_DIR), not in $2: hashes compare only between runs in one folder" >&2
bin="$build/src/cli/theatergen"
data="${TG_SHARED_DATA:-$repo/../shared/data}"
[ -d "$data" ] && data="$(cd "$data" && pwd -P)"
[ -x "$bin" ] || { echo "no theatergen at $bin: build first (scripts/build.sh release)" >&2; exit 2; }
mkdir -p "$out"
out="$(cd "$out" && pwd)"
exec 9>"$out/.lock"
flock 9
rm -rf "$out/builds" "$out/desc" "$out/region" "$out/balzers_region"
mkdir -p "$out/builds" "$out/desc"
# the descriptions, as shipped (a process result lands next to its description: in the copy)
cp -r "$repo/examples/." "$out/desc/"
rm -f "$out/desc/contour.gpkg"
log="$out/log.txt"
: >"$log"
skipped=()

region="$out/region"
"$bin" synth --size 2000 --resolution 1.41044 --las-density 0.5 "$region" >>"$log" 2>&1
balzers="$out/balzers_region"
"$bin" synth "$balzers" --size 1900 --height 2250 --crs EPSG:32632 --x0 537200 --y0 5210830 \
  --las-density 0 >>"$log" 2>&1

# build NAME DESCRIPTION [theatergen build options...]
build_one() {
  local name="$1" desc="$2"
  shift 2
  if ! "$bin" build "$desc" -o "$out/builds/$name" --no-cache --no-progress --threads 2 "$@" >>"$log" 2>&1; then
    echo "output_hashes: building $name failed (see $log)" >&2
    exit 1
  fi
}
need() {  # need NAME PATH: true when PATH exists, else records NAME as skipped
  if [ -e "$2" ]; then return 0; fi
  skipped+=("$1 (no $2)")
  return 1
}

for ex in step_a_terrain step_a_adaptive step_b_buildings step_c_texture step_d_flatten step_e_tiles roads_synthetic; do
  build_one "$ex" "$out/desc/$ex.json" --var data="$region"
done
# The verbatim listing1_contours.json asks gdal_contour for a PNG, which it cannot write
# (tests/cli/test_process.cpp); its GeoPackage variant builds.
build_one listing1_contours_gpkg "$out/desc/listing1_contours_gpkg.json" --var data="$region" --allow-exec
need roads_balzers "$data/balzers_osm/balzers_2013.osm" &&
  build_one roads_balzers "$out/desc/roads_balzers.json" --var terrain="$balzers" --var osm="$data/balzers_osm/balzers_2013.osm"
need roads_taunton "$data/taunton" && build_one roads_taunton "$out/desc/roads_taunton.json" --var data="$data/taunton"
need roads_delft "$data/delft" &&
  build_one roads_delft "$out/desc/roads_delft.json" --var data="$data/delft" \
    --var centrelines="$out/desc/data/delft_centrelines.geojson"
for ex in taunton delft autzen; do
  need "real/$ex" "$data/$ex" && build_one "real_$ex" "$out/desc/real/$ex.json" --var data="$data/$ex"
done

# The geoserver example against the local MapServer (port 8642, as the example expects).
ows="$out/ows"
if "$repo/scripts/ows-server.sh" start "$ows" --port 8642 --theatergen "$bin" --no-wps >>"$log" 2>&1; then
  trap '"$repo/scripts/ows-server.sh" stop "$ows" >/dev/null 2>&1 || true' EXIT
  build_one geoserver "$out/desc/geoserver.json" --allow-exec
else
  skipped+=("geoserver (the local MapServer did not start; see $log)")
fi

(cd "$out/builds" && find . -type f -not -path '*/.theatergen-cache/*' -printf '%P\n' | LC_ALL=C sort |
  while read -r f; do sha256sum "$f"; done)
for s in "${skipped[@]+"${skipped[@]}"}"; do echo "skipped: $s"; done
