#!/usr/bin/env bash
# Installs, builds and runs the main job on its embedded default: `nlrheo solve` on the paper's
# frictional shear cell, written to out/ (profile.csv, summary.json, profile.png).
# Extra arguments go to `nlrheo solve` (e.g. --set cell.Y_b=1.2).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/build.sh"
"${BUILD_DIR:-$root/build}/src/cli/nlrheo" solve -o "$root/out" "$@"
