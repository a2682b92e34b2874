#!/usr/bin/env bash
# The PETSc split (docs/architecture.md#petsc-module): the program and the Python extension load
# neither PETSc nor MPI, directly (ELF NEEDED) or through another library (ldd); a 1D solve, a
# 1D solve whose Newton backtracks (the incline) and a 1D sweep do not open the module at run
# time; the module libnlrheo_petsc.so links PETSc and exports its table; and an installed tree
# (`cmake --install`) finds its own module and solves a 2D scene with it.
# Usage: check_petsc_split.sh BUILD_DIR NLRHEO_BINARY PYTHON_EXTENSION MODULE SOURCE_DIR
set -u
build=$1 bin=$2 ext=$3 module=$4 src=$5
fail() {
  echo "check_petsc_split: $*"
  exit 1
}
# (muparser and its OpenMP runtime too: opened by field2d expressions only, scene/expression2d.cpp)
pattern='petsc|libmpi|openmpi|scalapack|hypre|mumps|hdf5|libmuparser|libgomp'
files=("$bin")
# The sanitizer build of .ci/run builds no Python extension: then the program alone is checked.
if [ -e "$ext" ]; then files+=("$ext"); else echo "check_petsc_split: $ext not built; the program only"; fi
for f in "${files[@]}"; do
  needed=$(readelf -d "$f" | grep NEEDED) || fail "readelf -d $f found no NEEDED entries"
  if echo "$needed" | grep -Ei "$pattern"; then fail "$f: its NEEDED list names PETSc/MPI (above)"; fi
  if ldd "$f" | grep -Ei "$pattern"; then fail "$f: loads PETSc/MPI through its libraries (above)"; fi
done
readelf -d "$module" | grep NEEDED | grep -q petsc || fail "$module does not link PETSc: not the module?"
nm -D --defined-only "$module" | grep -q ' T nlrheo_petsc_module_table$' ||
  fail "$module does not export nlrheo_petsc_module_table"

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# At run time: a 1D solve and a 1D sweep never open the module (the dynamic loader's own log).
LD_DEBUG=files "$bin" solve -o "$tmp/solve1d" --no-plot -q 2> "$tmp/ld1.log" || fail "1D solve failed"
if grep -E "calling init: .*(libnlrheo_petsc|libmuparser)" "$tmp/ld1.log"; then fail "a 1D solve opened the above"; fi
LD_DEBUG=files "$bin" sweep "$src/data/scenes/shear_cell_frictional.toml" --param cell.Y_b --from 0.9 --to 1.1 \
  --steps 3 --set grid.n=101 -o "$tmp/sweep1d" --no-plot -q 2> "$tmp/ld2.log" || fail "1D sweep failed"
if grep -E "calling init: .*(libnlrheo_petsc|libmuparser)" "$tmp/ld2.log"; then fail "a 1D sweep opened the above"; fi
# The shipped incline from its guess: its Newton backtracks, which the serial path does itself
# (solvers/newton1d_serial.cpp); it used to hand such solves to SNES, and so open the module.
LD_DEBUG=files "$bin" solve "$src/data/scenes/incline.toml" -o "$tmp/incline" --no-plot -q 2> "$tmp/ld4.log" ||
  fail "1D incline solve failed"
if grep -E "calling init: .*(libnlrheo_petsc|libmuparser)" "$tmp/ld4.log"; then fail "a 1D incline solve opened the above"; fi
cmake --install "$build" --prefix "$tmp/prefix" > "$tmp/install.log" 2>&1 || fail "cmake --install: $(cat "$tmp/install.log")"
installed="$tmp/prefix/bin/nlrheo"
version=$(env -u NLRHEO_PETSC_MODULE "$installed" --version) || fail "$installed --version failed"
echo "$version" | grep -qF "$tmp/prefix/lib/nlrheo/libnlrheo_petsc.so" ||
  fail "the installed program does not pick the installed module: $version"
LD_DEBUG=files env -u NLRHEO_PETSC_MODULE "$installed" solve "$src/data/scenes/field2d_shear_band.toml" \
  --set grid.n_x=41 --set grid.n_z=20 -o "$tmp/out" --no-plot -q 2> "$tmp/ld3.log" ||
  fail "the installed program's 2D solve failed"
grep -q "calling init: $tmp/prefix/lib/nlrheo/libnlrheo_petsc.so" "$tmp/ld3.log" ||
  fail "the installed program's 2D solve did not open the installed module"
[ -s "$tmp/out/field.csv" ] || fail "the installed program's 2D solve wrote no field.csv"
echo "check_petsc_split: ${files[*]} free of PETSc/MPI; the installed module found and used"
