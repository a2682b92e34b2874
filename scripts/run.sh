#!/usr/bin/env bash
# Installs, builds and runs the main job on its embedded default: `nlrheo pipeline` on the
# default campaign (DEM runs of the shear cell -> calibration of mu(I) and nu -> continuum
# prediction of every DEM profile -> report.md), written to out/. Re-running continues an
# interrupted campaign. Extra arguments go to `nlrheo pipeline` (e.g. a campaign file, --jobs 1).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/build.sh"
"${BUILD_DIR:-$root/build}/src/cli/nlrheo" pipeline -o "$root/out" "$@"
