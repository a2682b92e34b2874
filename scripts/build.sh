#!/usr/bin/env bash
# Installs the Debian packages (scripts/setup.sh), configures and builds nlrheo in build/.
# BUILD_DIR and BUILD_TYPE may be set in the environment.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
bash "$root/scripts/setup.sh"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE="${BUILD_TYPE:-Release}" >/dev/null
cmake --build "$build" -j "$(nproc)"
echo "build: $build/src/cli/nlrheo"
