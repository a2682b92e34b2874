#!/usr/bin/env bash
# Velocity profiles and nu, nlrheo's DEM vs LAMMPS, on the same cell and forcing (issue 14, 6).
#
#   benchmarks/run_profiles_vs_lammps.sh      # NLRHEO=build/src/cli/nlrheo OUT=build/bench_profiles_lammps
#
# Two cases of the paper's frictional cell (data/scenes/dem_shear_cell_frictional.toml: 2000
# grains, mu_p = 0.4, e = 0.9, H = 45, Delta = 5, rows of 36 glued grains as walls), velocity
# control, k_n/P = 1e3, dt = t_c/50:
#   case g0.42_Uw0.66: buffer g = 0.42, U_w = 0.66 (Y_b ~ 0.7-0.8, by the mu_c used);
#   case g0.74_Uw0.56: g = 0.74, U_w = 0.56 (Y_b ~ 0.5-0.6); ONLY=<case> runs one of them.
# 1. Our side, two runs per case:
#    - "nlrheo": `nlrheo dem` at the case's g and U_w, both walls under P_w = 1
#      (normal_control = "both"), k_n/P = 1e3, seed 3, 100 time units of transient, T_OURS =
#      1200 averaged in 24 blocks: the committed run Yb0.8_kn1e3 of data/calibration/
#      nu_diagnosis/velocity_controlled/runs/ has exactly these settings, so case g0.42_Uw0.66's
#      run repeats it (bit for bit: profiles.csv equal but for its version line). This run is also LAMMPS's start (below). About 1.3e6 steps, a few minutes on
#      one thread;
#    - "nlrheo committed": the committed run of that folder at the same g and U_w, no DEM time:
#      Yb0.8_kn1e3 (case g0.42_Uw0.66) and Yb0.6_long (case g0.74_Uw0.56: k_n/P = 1e4 and
#      100 + 3000 time units; no committed run has g = 0.74 at k_n/P = 1e3).
# 2. LAMMPS (Debian package `lammps`, installed here if missing), per case:
#    - start: the final.data of our run (types 1 free, 2 bottom wall, 3 top wall), stretched in
#      y so that the gap is that run's time-averaged gap under P_w = 1 (lammps_prepare below);
#    - input: benchmarks/lammps_cell.sh (gran/hooke/history, the same k_n, k_t = k_n/2,
#      gamma_n, mu_p and dt; walls moved at +-U_w along x by fix move),
#      plus the buffer forcing about the walls' mid-plane y0;
#    - T_TRANSIENT (200) time units of transient, both walls moving oppositely in y at
#      v = gain (P - P_w), P the mean of the two walls' normal stresses, gain SERVO_GAIN (0.02)
#      in the first half and a quarter of it in the second, so that the gap becomes LAMMPS's
#      own gap under P_w = 1. WALLS=pressure (default): the servo stays on (gain/4) while
#      averaging, so P_w = 1 throughout, as in our cell. WALLS=servo: the walls are fixed in y
#      after the transient (P_w then drifted to 0.71 and 1.23 in the two cases: LAMMPS's
#      packing keeps compacting or dilating at fixed gap). WALLS=fixed: no servo, the gap stays
#      at our run's mean gap (in case g0.42_Uw0.66 that gave P_w = 0.40 in LAMMPS, not 1);
#    - then T_AVERAGE (1200) time units averaged in BLOCKS (24) blocks (fix ave/chunk and fix
#      ave/time, ave one): per bin of 0.5 d (origin y0) of the free grains vx, density/number,
#      density/mass, m vx and the per-atom stress (compute stress/atom); the walls' total forces
#      (compute reduce sum fx fy per wall group) and the gap; transient.dat: P and gap per 10
#      time units of the transient;
#    - benchmarks/lammps_profile_meta.py turns those into profile.chunk (mass-weighted u_x,
#      sigma_yy and sigma_xy per bin area, sigma_yy_cg = sigma_yy over +-1 d) and
#      profile.chunk.meta.toml (tau = wall |F_x| / L_x, P_b = mean sigma_yy over
#      |y - y0| <= H/2, z_center = y0, pressure_column sigma_yy_cg).
# 3. `nlrheo calibrate --rheology RHEOLOGY PROFILE -o ...` on each profile alone, the same mu(I)
#    for all (RHEOLOGY defaults to data/calibration/frictional/calibration/rheology.toml), and
#    prints a table, per case and run: Y_b, tau, P_b, the sinh-fit length l +- err, the
#    profile's flags and nu +- err of each estimator in calibration.json's nu_estimates
#    (sinh_lengths, bulk_creep, whole_profile; per_run when there is one profile), and
#    sinh_lengths again with --include-degenerate (the flagged fits kept).
# Cost: per case our run (~1.3e6 steps of 2072 grains, ~2e7 particle-steps/s on one thread) and
# one LAMMPS run of 2072 atoms x (T_TRANSIENT + T_AVERAGE) / dt ~ 1.4e6 steps (~15 min on a
# loaded core), one after the other, all under nice 19 (NICE= to change).
# Resumable: a LAMMPS run whose log ends with "Total wall time" and whose prof.chunk exists is
# not rerun, nor is one of our runs with a completed run.json. Output in OUT/<case>/: ours/,
# lammps_servo/, lammps_pressure/ or lammps_fixed/ (in.profile, log.lammps, prof.chunk, walls.dat, transient.dat,
# profile.chunk + .meta.toml), cal_ours/, cal_committed/, cal_lammps_<WALLS>/ (each also _incl/).
# The table lists every LAMMPS variant found in OUT. Not part of CI.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build}
NLRHEO=${NLRHEO:-$BUILD/src/cli/nlrheo}
OUT=${OUT:-$BUILD/bench_profiles_lammps}
RHEOLOGY=${RHEOLOGY:-$ROOT/data/calibration/frictional/calibration/rheology.toml}
T_OURS=${T_OURS:-1200}
T_TRANSIENT=${T_TRANSIENT:-200}
T_AVERAGE=${T_AVERAGE:-1200}
BLOCKS=${BLOCKS:-24}
WALLS=${WALLS:-pressure}
SERVO_GAIN=${SERVO_GAIN:-0.02}
NICE=${NICE-nice -n 19}
SCENE=$ROOT/data/scenes/dem_shear_cell_frictional.toml
COMMITTED=$ROOT/data/calibration/nu_diagnosis/velocity_controlled/runs
# name g U_w committed-run
CASES="g0.42_Uw0.66 0.42 0.66 Yb0.8_kn1e3
g0.74_Uw0.56 0.74 0.56 Yb0.6_long"
[ -n "${ONLY:-}" ] && CASES=$(echo "$CASES" | awk -v o="$ONLY" '$1 == o')

mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
RHEOLOGY=$(cd "$(dirname "$RHEOLOGY")" && pwd)/$(basename "$RHEOLOGY")
[ -x "$NLRHEO" ] || { echo "no nlrheo binary at NLRHEO=$NLRHEO" >&2; exit 1; }
# shellcheck source=benchmarks/lammps_cell.sh
. "$ROOT/benchmarks/lammps_cell.sh"
lammps_ensure

COMMON_SET=(--set dem.kn_over_P=1e3 --set walls.normal_control=both --set dem.seed=3
            --set run.sample_every=0.2 --set run.checkpoint_every=50)
completed() { [ -f "$1/run.json" ] && grep -q '"status": "completed"' "$1/run.json"; }

# Our DEM run at (g, U_w) into $1: $4 = t_transient, $5 = t_average, $6 = blocks.
run_ours() {
  completed "$1" && return 0
  $NICE "$NLRHEO" dem "$SCENE" -o "$1" --threads 1 --no-plot -q "${COMMON_SET[@]}" \
    --set buffer.g="$2" --set walls.U_w="$3" --set run.t_transient="$4" \
    --set run.t_average="$5" --set measure.blocks="$6"
}

# The LAMMPS start and parameters from our run ($1): writes $2/packing.data, its final.data
# with every y scaled about the mid-plane y = 0 (where normal_control = "both" keeps the cell)
# so that the top wall grains' mean y is the run's time average walls.top_wall_centre_z (the
# wall's z fluctuates by ~0.1 d; at k_n/P = 1e3, starting from a final state 0.2 d short of
# the mean gap gave P_w = 1.6 instead of 1 in a short test), and $2/params.txt ("key value": L_x, dt, k_n, gamma_n, mu_p, H,
# Delta, z_c, the walls' mid-plane y0, the bins' bounds: whole bins of 0.5 d from y0 covering
# every free grain, and the gap before and after the scaling).
lammps_prepare() {
python3 - "$1/run.json" "$1/final.data" "$2" <<'PY'
import json, math, sys
j = json.load(open(sys.argv[1]))
s = j["scene"]
kn = s["dem"]["kn_over_P"] * s["walls"]["P_w"]
e = s["dem"]["e"]
zeta = -math.log(e) / math.sqrt(math.pi ** 2 + math.log(e) ** 2)
m_eff = 0.5 * math.pi * 0.25          # two grains of d = 1 (as benchmarks/dem_throughput)
lines = open(sys.argv[2]).read().splitlines()
atoms, sec = {1: [], 2: [], 3: []}, None
for k, line in enumerate(lines):
    w = line.split("#")[0].split()
    if not w:
        continue
    if w[0] in ("Atoms", "Velocities"):
        sec = w[0]
        continue
    if sec == "Atoms":
        atoms[int(w[1])].append(k)
def y_of(k):
    return float(lines[k].split()[5])
mean = lambda t: sum(y_of(k) for k in atoms[t]) / len(atoms[t])
gap0 = mean(3) - mean(2)
scale = j["walls"]["top_wall_centre_z"]["mean"] / mean(3)
for t in (1, 2, 3):
    for k in atoms[t]:
        w = lines[k].split()
        w[5] = repr(float(w[5]) * scale)
        lines[k] = " ".join(w)
for k, line in enumerate(lines):
    if line.endswith("ylo yhi"):
        w = line.split()
        lines[k] = f"{float(w[0]) * scale!r} {float(w[1]) * scale!r} ylo yhi"
open(sys.argv[3] + "/packing.data", "w").write("\n".join(lines) + "\n")
y0 = 0.5 * (mean(2) + mean(3))
half = lambda k: 0.5 * float(lines[k].split()[2])
top = max(y_of(k) + half(k) for k in atoms[1]) - y0
bot = y0 - min(y_of(k) - half(k) for k in atoms[1])
n_up, n_dn = math.ceil(top / 0.5) + 2, math.ceil(bot / 0.5) + 2   # +1 d: the servo may widen the gap
H, D = s["cell"]["H"], s["cell"]["Delta"]
with open(sys.argv[3] + "/params.txt", "w") as f:
    for k, v in [("Lx", j["L_x"]), ("dt", j["time_step"]["dt"]), ("kn", kn), ("kt", 0.5 * kn),
                 ("gamma_n", 2 * zeta * math.sqrt(kn / m_eff)), ("mu", s["dem"]["mu_p"]),
                 ("H", H), ("Delta", D), ("z_c", 0.5 * (H + D)), ("y0", y0), ("P_w", s["walls"]["P_w"]),
                 ("ylo", y0 - 0.5 * n_dn), ("yhi", y0 + 0.5 * n_up),
                 ("gap_final", gap0), ("gap", mean(3) - mean(2)), ("y_scale", scale)]:
        f.write(f"{k} {v!r}\n")
PY
}

run_lammps() {  # $1: case folder, $2: g, $3: U_w
  local dir=$1/lammps_$WALLS
  mkdir -p "$dir"
  lammps_prepare "$1/ours" "$dir"
  p() { awk -v k="$1" '$1 == k { print $2 }' "$dir/params.txt"; }
  local dt; dt=$(p dt)
  # Steps: samples every ~0.2 time units, a block = BLOCKS-th of T_AVERAGE (a whole number of
  # samples), the transient a whole number of blocks (fix ave/* output on multiples of Nfreq).
  read -r NEVERY NFREQ NT NA < <(awk -v dt="$dt" -v tt="$T_TRANSIENT" -v ta="$T_AVERAGE" -v nb="$BLOCKS" 'BEGIN {
    ne = int(0.2 / dt + 0.5); if (ne < 1) ne = 1
    nf = int(ta / nb / dt / ne + 0.5) * ne; if (nf < ne) nf = ne
    nt = int(tt / dt / nf + 0.999999) * nf
    print ne, nf, nt, nb * nf }')
  local NT1=$((NT / 2)) NT2=$((NT - NT / 2)) NS; NS=$(awk -v dt="$dt" 'BEGIN { print int(10 / dt / 100 + 0.5) * 100 }')
  if [ -f "$dir/prof.chunk" ] && [ -f "$dir/log.lammps" ] && grep -q "^Total wall time" "$dir/log.lammps"; then
    echo "  LAMMPS ($WALLS): done before ($dir), not rerun"
  else
    {
      lammps_cell_setup packing.data "$(p kn)" "$(p kt)" "$(p gamma_n)" "$(p mu)" "$dt" "$3"
      lammps_forcing "$2" "$(p z_c)" "$(p y0)"
      cat <<LMP
compute fbot bot reduce sum fx fy
compute ftop top reduce sum fx fy
variable pwall equal (c_ftop[2]-c_fbot[2])/(2*lx)
variable gap equal xcm(top,y)-xcm(bot,y)
LMP
      if [ "$WALLS" != fixed ]; then
        cat <<LMP
# transient with both walls servoed to P_w = $(p P_w) (the mean of the two walls' normal
# stresses), moving oppositely in y at v = +-gain (P - P_w), as our normal_control = "both"
variable gain equal $SERVO_GAIN
variable vs equal v_gain*(v_pwall-$(p P_w))
variable vsn equal -v_vs
variable uw equal $3
variable muw equal -$3
unfix 2
unfix 3
fix 2 bot move variable NULL NULL NULL v_muw v_vsn NULL
fix 3 top move variable NULL NULL NULL v_uw v_vs NULL
LMP
      fi
      cat <<LMP
fix 4 all enforce2d
fix 12 all ave/time 100 $((NS / 100)) $NS v_pwall v_gap file transient.dat
thermo_style custom step v_pwall v_gap
thermo 20000
# transient: $NT steps ($(awk -v n="$NT" -v dt="$dt" 'BEGIN { printf "%.6g", n * dt }') time units)
run $NT1
LMP
      if [ "$WALLS" = fixed ]; then
        echo "run $NT2"
      else
        cat <<LMP
variable gain equal $(awk -v g="$SERVO_GAIN" 'BEGIN { print g / 4 }')
run $NT2
LMP
      fi
      if [ "$WALLS" = servo ]; then
        cat <<LMP
# the walls fixed in y at the gap reached, moving at +-U_w along x
unfix 2
unfix 3
unfix 4
fix 2 bot move linear -$3 0 0
fix 3 top move linear $3 0 0
fix 4 all enforce2d
LMP
      fi
      cat <<LMP
unfix 12
# averaging: $BLOCKS blocks of $NFREQ steps, one sample every $NEVERY steps
compute s free stress/atom NULL
variable mvx atom mass*vx
compute bins free chunk/atom bin/1d y $(p y0) 0.5 units box bound y $(p ylo) $(p yhi) discard yes
fix 10 free ave/chunk $NEVERY $((NFREQ / NEVERY)) $NFREQ bins vx density/number density/mass v_mvx c_s[1] c_s[2] c_s[4] norm all ave one file prof.chunk
fix 11 all ave/time $NEVERY $((NFREQ / NEVERY)) $NFREQ c_fbot[1] c_fbot[2] c_ftop[1] c_ftop[2] v_gap ave one file walls.dat
run $NA
LMP
    } > "$dir/in.profile"
    echo "  LAMMPS ($WALLS): $((NT + NA)) steps in $dir ($(date -u +%H:%M:%S) UTC)"
    (cd "$dir" && $NICE lmp -in in.profile -log log.lammps -screen none)
    echo "  LAMMPS: done $(date -u +%H:%M:%S) UTC, $(awk '/^Loop time of/ { t += $4 } END { printf "%.0f s", t }' "$dir/log.lammps")"
  fi
  local gap_end; gap_end=$(awk '!/^#/ { g = $3 } END { print g }' "$dir/transient.dat" 2>/dev/null || true)
  python3 "$ROOT/benchmarks/lammps_profile_meta.py" --chunk "$dir/prof.chunk" --walls "$dir/walls.dat" \
    --lx "$(p Lx)" --y0 "$(p y0)" --H "$(p H)" --Delta "$(p Delta)" --out "$dir/profile.chunk" \
    --note "g = $2, U_w = $3, k_n = $(p kn), dt = $dt; transient $NT steps, then $BLOCKS blocks of $NFREQ steps" \
    --note "packing: final.data of nlrheo dem run $1/ours (100 + $T_OURS time units at the same g, U_w, P_w = $(p P_w)), y scaled by $(p y_scale) to that run's mean gap $(p gap) (wall-grain centres; its final state: $(p gap_final))" \
    --note "walls: $WALLS$(case $WALLS in servo) echo " (servo to P_w = $(p P_w) during the transient, gain $SERVO_GAIN then /4), then fixed in y";; pressure) echo " (servo to P_w = $(p P_w) throughout, gain $SERVO_GAIN, then /4 from mid-transient on)";; esac); gap over the last 10 time units of the transient ${gap_end:-?}" \
    | sed "s/^/  LAMMPS ($WALLS) profile: /"
}

calibrate() {  # $1: input, $2: output folder; $2_incl: the same with --include-degenerate
  "$NLRHEO" calibrate --rheology "$RHEOLOGY" "$1" -o "$2" --no-plot -q ||
    echo "  calibrate failed on $1 (exit $?)" >&2
  "$NLRHEO" calibrate --rheology "$RHEOLOGY" --include-degenerate "$1" -o "$2_incl" --no-plot -q ||
    echo "  calibrate --include-degenerate failed on $1 (exit $?)" >&2
}

echo "nlrheo: $NLRHEO ($("$NLRHEO" --version 2>/dev/null | head -1 || true))"
echo "LAMMPS: $(lmp -h | awk '/^Large-scale/ { sub(/^.*Simulator - /, ""); print; exit }' || true)"
echo "rheology: $RHEOLOGY; T_TRANSIENT = $T_TRANSIENT, T_AVERAGE = $T_AVERAGE, BLOCKS = $BLOCKS, T_OURS = $T_OURS"
while read -r name g U_w committed; do
  [ -n "$name" ] || continue
  c=$OUT/$name
  mkdir -p "$c"
  echo "case $name: g = $g, U_w = $U_w"
  echo "  nlrheo dem: $c/ours ($(date -u +%H:%M:%S) UTC)"
  run_ours "$c/ours" "$g" "$U_w" 100 "$T_OURS" 24
  echo "  committed: $COMMITTED/$committed"
  run_lammps "$c" "$g" "$U_w"
  calibrate "$c/ours" "$c/cal_ours"
  calibrate "$COMMITTED/$committed" "$c/cal_committed"
  calibrate "$c/lammps_$WALLS/profile.chunk" "$c/cal_lammps_$WALLS"
  echo "$committed" > "$c/committed.txt"
done <<< "$CASES"

# The table: one row per case and run.
python3 - "$OUT" <<'PY'
import json, os, sys
out = sys.argv[1]
est = ["sinh_lengths", "bulk_creep", "whole_profile"]
def pm(v, e):
    if v is None:
        return "-"
    return "{:.3g}".format(v) + (" ± {:.2g}".format(e) if e is not None else "")
def nu_of(j, k):
    e = (j.get("nu_estimates") or {}).get(k)
    if not e:
        return "-"
    pr = e.get("per_run") or []
    if len(pr) == 1:
        return pm(pr[0].get("nu"), pr[0].get("nu_err"))
    return pm(e.get("value"), e.get("error"))
def load(f):
    return json.load(open(f)) if os.path.isfile(f) else None
rows = []
for case in sorted(os.listdir(out)):
    cf = os.path.join(out, case, "committed.txt")
    if not os.path.isfile(cf):
        continue
    committed = open(cf).read().strip()
    for code, sub in (("nlrheo", "cal_ours"), ("nlrheo committed " + committed, "cal_committed"),
                      ("LAMMPS, walls servoed in the transient", "cal_lammps_servo"),
                      ("LAMMPS, walls under P_w = 1 throughout", "cal_lammps_pressure"),
                      ("LAMMPS, gap fixed at our mean", "cal_lammps_fixed")):
        if sub.startswith("cal_lammps") and not os.path.isdir(os.path.join(out, case, sub)):
            continue
        j = load(os.path.join(out, case, sub, "calibration.json"))
        ji = load(os.path.join(out, case, sub + "_incl", "calibration.json"))
        if j is None:
            rows.append([case, code, "no calibration.json"] + [""] * 8)
            continue
        p = (j.get("profiles") or [{}])[0]
        rows.append([case, code, pm(p.get("Y_b"), p.get("Y_b_err")), pm(p.get("tau"), p.get("tau_err")),
                     pm(p.get("P_b"), p.get("P_b_err")), pm(p.get("ell"), p.get("ell_err")),
                     ", ".join(p.get("flags") or []) or "-", nu_of(j, "sinh_lengths"),
                     nu_of(ji, "sinh_lengths") if ji else "-", nu_of(j, "bulk_creep"), nu_of(j, "whole_profile")])
head = ["case", "run", "Y_b", "tau", "P_b", "sinh l", "flags", "nu sinh_lengths",
        "nu sinh_lengths (flagged kept)", "nu bulk_creep", "nu whole_profile"]
print("| " + " | ".join(head) + " |")
print("| " + " | ".join("---" for _ in head) + " |")
for r in rows:
    print("| " + " | ".join(r) + " |")
PY
