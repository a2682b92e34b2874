#!/usr/bin/env bash
# Accuracy versus cost of the 1D solver against scipy's solve_bvp (issue 2), in one run:
# builds bench_accuracy_cost (if needed), runs it (it writes the reference that the Python
# peer reads), runs solve_bvp_peer.py, plots. Outputs in benchmarks/results/:
#   accuracy_cost.csv, solve_bvp.csv, speedup.csv, accuracy_cost.png, accuracy_reference.json,
#   accuracy_cost_run.log (everything printed, with date, machine and load),
#   accuracy_reference_profile.csv (reference profile, ~0.4 MB: regenerated, not committed).
#
# Usage: benchmarks/run_accuracy_cost.sh [--quick]      (BUILD_DIR=... to pick the build folder)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
build="${BUILD_DIR:-$root/build-bench}"
results="$here/results"
py=/usr/bin/python3   # Debian's: has numpy, scipy, matplotlib
# One thread for numpy/scipy, as nlrheo runs on one (and so that CPU time counts one thread).
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
quick=()
for a in "$@"; do
  case "$a" in
    --quick) quick=(--quick) ;;
    *) echo "usage: $0 [--quick]" >&2; exit 2 ;;
  esac
done

if [[ ! -f "$build/CMakeCache.txt" ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$build" -j2 --target bench_accuracy_cost

mkdir -p "$results"
log="$results/accuracy_cost_run.log"
{
  echo "date: $(date -u '+%Y-%m-%d %H:%M:%S UTC')"
  echo "machine: $(lscpu | grep "Model name" | sed "s/Model name: *//"), nproc $(env -u OMP_NUM_THREADS nproc)"
  echo "git: $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo '?')"
  echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
  echo
  "$build/benchmarks/bench_accuracy_cost" --out "$results" "${quick[@]}"
  echo "load after nlrheo: $(cut -d' ' -f1-3 /proc/loadavg)"
  echo
  "$py" "$here/solve_bvp_peer.py" --results "$results" "${quick[@]}"
  echo "load after solve_bvp: $(cut -d' ' -f1-3 /proc/loadavg)"
  echo
  "$py" "$here/plot_accuracy_cost.py" --results "$results"
} 2>&1 | tee "$log"
