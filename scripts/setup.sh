#!/usr/bin/env bash
# Installs every Debian 12 package nlrheo needs to build, test, benchmark and plot.
# Idempotent: packages already present are left alone; apt lists are refreshed only when
# something is missing. Needs root (or sudo).
set -euo pipefail

PKGS=(
  build-essential cmake pkg-config git ccache   # ccache: cheap rebuilds of a clean clone
  petsc-dev libsundials-dev libeigen3-dev       # numerics: SNES/DMDA, pseudo-time, dense algebra
  libtomlplusplus-dev libcli11-dev libfmt-dev nlohmann-json3-dev   # scenes, CLI, output
  libmuparser-dev                               # expressions in 2D scenes
  libopenmpi-dev                                # PETSc is built with it
  libgtest-dev libgmock-dev libbenchmark-dev    # tests and micro-benchmarks
  python3-matplotlib python3-numpy python3-scipy  # PNG plots; scipy is the benchmark peer
  python3-dev pybind11-dev python3-pytest       # the Python module and its tests
  python3-venv                                  # `pip install .` into a venv (README, CI)
  python3-nbclient python3-nbformat python3-ipykernel  # runs examples/tour.ipynb in its test
)

missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PKGS[@]} packages present"
  exit 0
fi

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done"
