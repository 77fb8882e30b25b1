#!/usr/bin/env bash
# Sets up, builds with sanitizers (ASan + UBSan) and runs every test, then the libFuzzer targets
# for a bounded time each (scripts/fuzz.sh; FUZZ_SECONDS per target, default 45; 0 skips them).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
./scripts/build.sh asan
ctest --preset asan -j "$(nproc)"
if [ "${FUZZ_SECONDS:-45}" != 0 ]; then
  ./scripts/fuzz.sh "${FUZZ_SECONDS:-45}"
fi
