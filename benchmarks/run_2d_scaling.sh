#!/bin/sh
# 2D solver scaling table of benchmarks/RESULTS.md (issue 5): one cold solve per process of the
# modulated shear cell (data/scenes/field2d_modulated_cell.toml) on N x N grids, three
# preconditioners, 1 and 2 ranks. Writes benchmarks/results/scaling_2d.csv and scaling_2d.png.
# Usage: benchmarks/run_2d_scaling.sh [build-dir] [max N]      (defaults: build, 1024)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
max=${2:-1024}
bench=$build/benchmarks/bench_2d_scaling
out=$root/benchmarks/results/scaling_2d.csv
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
"$bench" --n 16 --header | head -1 > "$out"
for n in 64 128 256 512 1024 2048; do
  [ "$n" -le "$max" ] || break
  for pc in gamg mg hypre; do
    "$bench" --n "$n" --pc "$pc" | tee -a "$out"
  done
done
for n in 256 512 1024 2048; do
  [ "$n" -le "$max" ] || break
  for pc in gamg mg hypre; do
    mpirun -n 2 --oversubscribe "$bench" --n "$n" --pc "$pc" | tee -a "$out"
  done
done
/usr/bin/python3 "$root/benchmarks/plot_2d_scaling.py" "$out" "$root/benchmarks/results/scaling_2d.png"
