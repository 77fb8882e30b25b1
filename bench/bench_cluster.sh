#!/usr/bin/env bash
# bench_cluster: one tileset build (the synthetic region at 1 m, DEM only, adaptive 0.5 m leaves)
# in one process and spread over shares / MPI ranks on this machine, with wall and CPU seconds
# and the check that every way writes the same files (docs/cluster.md).
#   bench/bench_cluster.sh [WORKDIR] [SIZE_KM]      e.g. bench/bench_cluster.sh bench-work 8
# Needs build/release (scripts/build.sh) and, for the MPI rows, mpirun and a theatergen built
# with MPI (theatergen --version says so).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
bin="${THEATERGEN:-$here/build/release/src/cli/theatergen}"
work="$(realpath -m "${1:-bench-work}")"
km="${2:-8}"
mkdir -p "$work"
region="$work/cluster_region_${km}km"
[ -f "$region/dem.tif" ] || "$bin" -q synth --size "$((km * 1000))" --resolution 1 --las-density 0 "$region" >/dev/null
desc="$work/cluster_${km}km.json"
cat > "$desc" <<JSON
{ "Sources": [ { "id": "Dem", "type": "localAccess", "path": "$region/dem.tif" } ],
  "Populate": [ { "source": "Dem", "id": "H" } ],
  "Build": [ { "operation": "HeightMapToMesh", "input": "H", "id": "T", "args": { "mode": "adaptive", "max_error": 0.5 } } ],
  "Outputs": [ { "format": "3DTILES", "data": ["T"], "file": "tiles/tileset.json", "constraints": { "max_error": 0.5 } } ] }
JSON
mpi=()
if command -v mpirun >/dev/null && "$bin" --version | grep -q "MPI 3"; then
  mpi=(mpirun --oversubscribe); [ "$(id -u)" -eq 0 ] && mpi+=(--allow-run-as-root)
fi
# run NAME CMD...: wall and CPU seconds (user + system, children included) of CMD
run() {
  local name="$1"; shift
  /usr/bin/time -f "%e %U %S" -o "$work/time.txt" "$@" >/dev/null 2>&1
  local t; t="$(tail -1 "$work/time.txt")"
  awk -v n="$name" -v t="$t" 'BEGIN { split(t, a, " "); printf "| %s | %.2f | %.2f |\n", n, a[1], a[2] + a[3] }'
}
hashes() { (cd "$1" && find . -path ./.theatergen-cache -prune -o -type f ! -name '*.lat' ! -path './tiles/t/*.json' -print | sort | xargs sha256sum); }
echo "| ${km} km × ${km} km at 1 m, tileset | wall (s) | CPU (s) |"
echo "| --- | ---: | ---: |"
rm -rf "$work/c_one" "$work/c_two" "$work/c_shards" "$work/c_mpi"
run "1 process, 1 thread" "$bin" build "$desc" -o "$work/c_one" --threads 1 -q --no-progress
run "1 process, 2 threads" "$bin" build "$desc" -o "$work/c_two" --threads 2 -q --no-progress
run "share 0/2 (1 thread)" "$bin" build "$desc" -o "$work/c_shards" --threads 1 -q --no-progress --shard 0/2
run "share 1/2 (1 thread)" "$bin" build "$desc" -o "$work/c_shards" --threads 1 -q --no-progress --shard 1/2
run "final build after the shares" "$bin" build "$desc" -o "$work/c_shards" --threads 1 -q --no-progress
if ((${#mpi[@]})); then
  run "mpirun -n 2 (1 thread per rank)" "${mpi[@]}" -n 2 "$bin" build "$desc" -o "$work/c_mpi" --threads 1 -q --no-progress
fi
ref="$(hashes "$work/c_one")"
for d in c_two c_shards c_mpi; do
  [ -d "$work/$d" ] || continue
  if [ "$(hashes "$work/$d")" = "$ref" ]; then echo "$d: the same files as 1 process ($(echo "$ref" | wc -l) files)"
  else echo "$d: DIFFERENT files from 1 process"; fi
done
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg); cores: $(nproc)"
