#!/bin/sh
# 2D solver cost of benchmarks/RESULTS.md (issues 5 and 29): one cold solve per process of the
# modulated shear cell (data/scenes/field2d_modulated_cell.toml) on N x N grids, beside one PETSc
# multigrid Poisson solve on the same DMDA (the yardstick, timed in the same process), for
#   today     the shipped defaults (grid sequencing, Gauss-Seidel smoothing, ksp_rtol 1e-5)
#   before    the solver of issue 5 (no sequencing, PETSc's Chebyshev smoother, ksp_rtol 1e-8)
# at 1 rank, and today's at 2 ranks, then (c) the coupled flows (issue 27) on their own grids:
# the split bottom of RESULTS.md#coupled-flows (NGF) and data/scenes/channel.toml (gradient law),
# into results/scaling_2d_flow.csv. Writes benchmarks/results/scaling_2d.csv and scaling_2d.png;
# the load average before each run goes to stderr (timings on a shared machine need it; the CPU
# seconds columns are what the comparison rests on).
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
# The malloc that `nlrheo` restarts itself with for 2D scenes (docs/numerics.md#huge-pages); the
# benchmark is not the program, so it is set here. NLRHEO_MALLOC_TUNING=0 measures without.
if [ "${NLRHEO_MALLOC_TUNING:-1}" != 0 ] && [ -z "${GLIBC_TUNABLES:-}" ]; then
  export GLIBC_TUNABLES=glibc.malloc.hugetlb=1:glibc.malloc.trim_threshold=4294967296
fi
# OpenMPI's shared-memory single-copy (CMA) is slow or refused in containers: 2x on this VM.
mpi="mpirun -n 2 --mca btl_vader_single_copy_mechanism none${GLIBC_TUNABLES:+ -x GLIBC_TUNABLES}"
# PETSc's own PCMG smoother (Chebyshev with its eigenvalue estimate, SOR) as issue 5 had it.
before_options="-mg_levels_ksp_type chebyshev -mg_levels_ksp_chebyshev_esteig 0,0.1,0,1.1 -mg_levels_ksp_max_it 2 -mg_levels_pc_type sor -mg_levels_pc_sor_local_symmetric"
before_keys="--set solver.grid_sequence=false --set solver.ksp_rtol=1e-8"
row() {  # label, then the command
  label=$1
  shift
  echo "load: $(cut -d' ' -f1 /proc/loadavg)  $label" >&2
  "$@" 2>/dev/null | sed "s/^/$label,/" | tee -a "$out"
}
echo "config,$("$bench" --n 16 --header 2>/dev/null | head -1)" > "$out"
for n in 128 256 512 1024 2048; do
  [ "$n" -le "$max1" ] || break
  row today "$bench" --n "$n"
  # shellcheck disable=SC2086
  PETSC_OPTIONS="$before_options" row before "$bench" --n "$n" $before_keys
done
for n in 128 256 512 1024 2048; do
  [ "$n" -le "$max2" ] || break
  # shellcheck disable=SC2086
  row today $mpi "$bench" --n "$n"
done
/usr/bin/python3 "$root/benchmarks/plot_2d_scaling.py" "$out" "$root/benchmarks/results/scaling_2d.png"

flow_out=$root/benchmarks/results/scaling_2d_flow.csv
split="--set split_bottom.R_s=40 --set split_bottom.R=60 --set split_bottom.H=12 --set split_bottom.Omega=0.01"
"$bench" --flow "$root/data/scenes/split_bottom.toml" $split --set grid.n_r=16 --set grid.n_z=8 --header \
  2>/dev/null | head -1 > "$flow_out"
for n in 64 128 256; do
  echo "load: $(cut -d' ' -f1 /proc/loadavg)  split_bottom $n" >&2
  # shellcheck disable=SC2086
  "$bench" --flow "$root/data/scenes/split_bottom.toml" $split --set grid.n_r=$n --set grid.n_z=$((n / 2)) \
    2>/dev/null | tee -a "$flow_out"
done
for n in 20 40 80; do  # cells across the whole width; the solver takes the half
  echo "load: $(cut -d' ' -f1 /proc/loadavg)  channel $n" >&2
  "$bench" --flow "$root/data/scenes/channel.toml" --set grid.n_y=$((2 * n)) --set grid.n_z=$((2 * n)) \
    2>/dev/null | tee -a "$flow_out"
done
