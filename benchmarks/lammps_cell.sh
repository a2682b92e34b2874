# LAMMPS input for the paper's shear cell, shared by run_dem_vs_lammps.sh and
# run_profiles_vs_lammps.sh (sourced, not run).
#
# The cell as our DEM has it: a packing written by nlrheo as a LAMMPS data file (atom types
# 1 free, 2 bottom wall, 3 top wall; LAMMPS y is our z; density 1.5/d so that LAMMPS's mass of a
# sphere atom, density pi d^3/6, is our disk mass pi d^2/4), pair_style gran/hooke/history with
# our k_n, k_t = k_n/2, gamma_n (per unit effective mass, as LAMMPS takes it) and mu_p, no
# tangential damping, nve/sphere disc on the free grains, the wall grains glued and moved at
# +-U_w along x (fix move linear: fixed in y), neighbour skin 0.2 d as ours.

# Installs the Debian package lammps when `lmp` is missing.
lammps_ensure() {
  if ! command -v lmp >/dev/null 2>&1; then
    echo "LAMMPS not found: installing the Debian package lammps"
    apt-get install -y lammps >/dev/null
  fi
}

# Prints the cell's set-up, up to the wall motion (the caller adds its fixes, then enforce2d,
# which must be the last fix).
#   lammps_cell_setup DATA_FILE KN KT GAMMA_N MU_P DT U_W
lammps_cell_setup() {
cat <<LMP
dimension 2
units lj
atom_style sphere
atom_modify map array
boundary p f p
comm_modify vel yes
read_data $1
neighbor 0.2 bin
neigh_modify delay 0 every 1 check yes exclude type 2 2 exclude type 3 3 exclude type 2 3
pair_style gran/hooke/history $2 $3 $4 0.0 $5 0
pair_coeff * *
timestep $6
group free type 1
group bot type 2
group top type 3
fix 1 free nve/sphere disc
fix 2 bot move linear -$7 0 0
fix 3 top move linear $7 0 0
LMP
}

# Prints the buffer forcing on the free grains, f_y = m g [-exp(-(y - y0 - z_c)^2/2)
# + exp(-(y - y0 + z_c)^2/2)] (an atom-style variable and fix addforce 5), about y0 = 0 or the
# optional third argument (the walls' mid-plane).
#   lammps_forcing G Z_C [Y0]
lammps_forcing() {
  if [ -z "${3:-}" ]; then
    echo "variable fbuf atom mass*$1*(-exp(-0.5*(y-$2)^2)+exp(-0.5*(y+$2)^2))"
  else
    echo "variable fbuf atom mass*$1*(-exp(-0.5*(y-($3)-$2)^2)+exp(-0.5*(y-($3)+$2)^2))"
  fi
  echo "fix 5 free addforce 0.0 v_fbuf 0.0"
}
