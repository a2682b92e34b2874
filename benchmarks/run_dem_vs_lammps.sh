#!/usr/bin/env bash
# DEM throughput, nlrheo vs LAMMPS, on the same packing of the paper's cell (issue 3).
#
#   benchmarks/run_dem_vs_lammps.sh            # BUILD=build STEPS=20000 by default
#
# 1. builds and runs benchmarks/dem_throughput, which prepares the cell (2000 frictional grains,
#    k_n/P = 1e4, dt = t_c/50), times our stepping loop (forcing off/on, 1 and 2 threads) and
#    exports the packing as a LAMMPS data file with the contact parameters;
# 2. runs LAMMPS (Debian package `lammps`, installed here if missing) on that data file:
#    pair_style gran/hooke/history with the same k_n, k_t = k_n/2, mu_p, dt and no tangential
#    damping, nve/sphere disc, enforce2d, wall grains moving at +-U_w (fix move: frozen walls,
#    the top wall does not move in z), neighbour skin 0.2 d as ours; 1 process, and 2 MPI
#    ranks (Debian's build has no OPENMP package); then 1 process with the buffer forcing of
#    our forcing-on runs, f_y = m g [-exp(-(y - z_c)^2/2) + exp(-(y + z_c)^2/2)] on the free
#    grains (an atom-style variable and fix addforce; LAMMPS y is our z, and its mass of a
#    sphere atom, density * pi d^3/6 with the data file's density 1.5/d, is our pi r^2);
# 3. prints particle-steps per second side by side (particles = all atoms, wall grains included).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build}
OUT=${OUT:-$BUILD/bench_dem}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
BUILD=$(cd "$BUILD" && pwd)
STEPS=${STEPS:-20000}

# shellcheck source=benchmarks/lammps_cell.sh
. "$ROOT/benchmarks/lammps_cell.sh"
lammps_ensure

cmake --build "$BUILD" --target dem_throughput >/dev/null
mkdir -p "$OUT"
"$BUILD/benchmarks/dem_throughput" --out "$OUT" --steps "$STEPS" | tee "$OUT/nlrheo.txt"

param() { awk -v k="$1" '$1 == k { print $2 }' "$OUT/lammps_params.txt"; }
# The buffer forcing (forcing-on input only), before enforce2d, which must be the last fix.
FORCING=$(lammps_forcing "$(param g)" "$(param z_c)")
write_input() {  # $1: file, $2: extra fixes
  {
    lammps_cell_setup "$OUT/packing.data" "$(param kn)" "$(param kt)" "$(param gamma_n)" \
      "$(param mu)" "$(param dt)" "$(param U_w)"
    echo "$2"
    cat <<LMP
fix 4 all enforce2d
thermo 10000
run 200
run $STEPS
LMP
  } > "$1"
}
write_input "$OUT/in.shear" ""
write_input "$OUT/in.shear_forcing" "$FORCING"

rate_of() {  # particle-steps/s from the last "Loop time" line of a LAMMPS log
  awk '/^Loop time of/ { t = $4; n = $9; m = $12 } END { if (t > 0) printf "%.4g", m * n / t }' "$1"
}
cpu_rate_of() {  # the same per CPU-second of the process (LAMMPS prints "% CPU use")
  awk '/^Loop time of/ { t = $4; n = $9; m = $12 } /CPU use with/ { c = $1 } \
       END { sub("%", "", c); if (t > 0 && c > 0) printf "%.4g", m * n / (t * c / 100) }' "$1"
}
(cd "$OUT" && lmp -in in.shear -log log.serial -screen none)
R1=$(rate_of "$OUT/log.serial")
C1=$(cpu_rate_of "$OUT/log.serial")
(cd "$OUT" && lmp -in in.shear_forcing -log log.serial_forcing -screen none)
RF=$(rate_of "$OUT/log.serial_forcing")
CF=$(cpu_rate_of "$OUT/log.serial_forcing")
# Debian's LAMMPS has no OPENMP package; it is an MPI build, so 2 cores means 2 ranks.
R2="n/a"
if command -v mpirun >/dev/null 2>&1 && (cd "$OUT" && OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
    mpirun -np 2 lmp -in in.shear -log log.mpi2 -screen none) >/dev/null 2>&1; then
  R2=$(rate_of "$OUT/log.mpi2")
fi
echo
echo "LAMMPS: $(lmp -h | awk '/^Large-scale/ { sub(/^.*Simulator - /, ""); print; exit }' || true)"
printf "%-28s %18s %18s\n" "code (forcing off)" "particle-steps/s" "per CPU-second"
awk '$1 == "off" { printf "%-28s %18s %18s\n", "nlrheo, " $2 " thread(s)", $3, ($2 == 1 ? $4 : "-") }' "$OUT/nlrheo.txt"
printf "%-28s %18s %18s\n" "LAMMPS, 1 process" "$R1" "$C1"
printf "%-28s %18s %18s\n" "LAMMPS, 2 MPI ranks" "$R2" "-"
printf "%-28s %18s %18s\n" "code (forcing on, g = $(param g))" "" ""
awk '$1 ~ /^g=/ { printf "%-28s %18s %18s\n", "nlrheo, " $2 " thread(s)", $3, ($2 == 1 ? $4 : "-") }' "$OUT/nlrheo.txt"
printf "%-28s %18s %18s\n" "LAMMPS, 1 process" "$RF" "$CF"
N1=$(awk '$1 == "off" && $2 == 1 { print $3 }' "$OUT/nlrheo.txt")
M1=$(awk '$1 == "off" && $2 == 1 { print $4 }' "$OUT/nlrheo.txt")
NF=$(awk '$1 ~ /^g=/ && $2 == 1 { print $3 }' "$OUT/nlrheo.txt")
MF=$(awk '$1 ~ /^g=/ && $2 == 1 { print $4 }' "$OUT/nlrheo.txt")
awk -v a="$N1" -v b="$R1" -v c="$M1" -v d="$C1" 'BEGIN { if (b > 0) printf "forcing off: nlrheo 1 thread / LAMMPS 1 process: %.2f (wall clock), %.2f (per CPU-second)\n", a / b, c / d }'
awk -v a="$NF" -v b="$RF" -v c="$MF" -v d="$CF" 'BEGIN { if (b > 0) printf "forcing on:  nlrheo 1 thread / LAMMPS 1 process: %.2f (wall clock), %.2f (per CPU-second)\n", a / b, c / d }'
