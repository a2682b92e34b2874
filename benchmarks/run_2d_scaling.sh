#!/bin/sh
# 2D solver scaling table of benchmarks/RESULTS.md (issue 5): one cold solve per process of the
# modulated shear cell (data/scenes/field2d_modulated_cell.toml) on N x N grids, three
# preconditioners, 1 and 2 ranks. Writes benchmarks/results/scaling_2d.csv and scaling_2d.png;
# the load average before each run goes to stderr (timings on a shared machine need it).
# Usage: benchmarks/run_2d_scaling.sh [build-dir] [max N, 1 rank] [max N, 2 ranks]
#        (defaults: build, 2048, 1024)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
max1=${2:-2048}
max2=${3:-1024}
bench=$build/benchmarks/bench_2d_scaling
out=$root/benchmarks/results/scaling_2d.csv
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# OpenMPI's shared-memory single-copy (CMA) is slow or refused in containers: 2x on this VM.
mpi="mpirun -n 2 --mca btl_vader_single_copy_mechanism none"
"$bench" --n 16 --header | head -1 > "$out"
for n in 64 128 256 512 1024 2048; do
  [ "$n" -le "$max1" ] || break
  for pc in mg hypre gamg; do
    echo "load: $(cut -d' ' -f1 /proc/loadavg)" >&2
    "$bench" --n "$n" --pc "$pc" | tee -a "$out"
  done
done
for n in 128 256 512 1024 2048; do
  [ "$n" -le "$max2" ] || break
  for pc in mg hypre gamg; do
    echo "load: $(cut -d' ' -f1 /proc/loadavg)" >&2
    $mpi "$bench" --n "$n" --pc "$pc" | tee -a "$out"
  done
done
/usr/bin/python3 "$root/benchmarks/plot_2d_scaling.py" "$out" "$root/benchmarks/results/scaling_2d.png"
