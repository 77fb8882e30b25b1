#!/usr/bin/env bash
# Installs everything theatergen needs on Debian 12, idempotently: Debian packages by name and
# the npm tools (the Khronos glTF-Validator) pinned by tools/package-lock.json.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libgdal-dev gdal-bin libproj-dev proj-bin libgeos-dev
  nlohmann-json3-dev libcli11-dev libgtest-dev libgmock-dev
  libstb-dev libmeshoptimizer-dev libwebp-dev zlib1g-dev
  python3-jsonschema
  libcurl4-openssl-dev libssl-dev
  libxxhash-dev libcpp-httplib-dev chromium
  # Embree: ray casting against buildings and roads in the simulation queries (src/query/features.cpp)
  libembree-dev
  cgi-mapserver lighttpd python3-pywps
  clang libclang-rt-14-dev
  libopenmpi-dev openmpi-bin
  libopenscenegraph-dev openscenegraph
  # netconvert (SUMO) reads the OPENDRIVE output in its tests, an OpenDRIVE reader independent of ours
  sumo
)
# Node.js and npm run the Khronos glTF-Validator. Debian's nodejs + npm are installed only when
# no node/npm is on the PATH (a NodeSource nodejs already ships npm and conflicts with Debian's).
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  PACKAGES+=(nodejs npm)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

if [ ! -f tools/node_modules/gltf-validator/package.json ] || [ ! -f tools/node_modules/cesium/package.json ] ||
   [ ! -f tools/node_modules/playwright-core/package.json ]; then
  echo "setup: installing the node tools: glTF validator, CesiumJS, playwright-core (npm ci in tools/)"
  (cd tools && npm ci --no-audit --no-fund --loglevel=error)
fi
echo "setup: dependencies ready"
