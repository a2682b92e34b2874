#!/usr/bin/env bash
# The tree is formatted as .clang-format says (clang-format 14, Debian 12's): every C++ file of
# src/, include/, solvers/, tests/, benchmarks/ and python/. Exit 1 with the files that are not,
# 77 (skipped) without that clang-format. Fix with: clang-format -i <files>.
set -u
root=${1:?usage: check_format.sh SOURCE_DIR}
cf=$(command -v clang-format-14 || command -v clang-format || true)
if [ -z "$cf" ] || ! "$cf" --version | grep -q "version 14\."; then
  echo "check_format: clang-format 14 not found; skipped"
  exit 77
fi
cd "$root" || exit 1
mapfile -t files < <(find src include solvers tests benchmarks python -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.inc' \) | sort)
bad=$("$cf" --dry-run "${files[@]}" 2>&1 | grep -oE '^[^:]+:[0-9]+:[0-9]+: (warning|error)' | cut -d: -f1 | sort -u)
if [ -n "$bad" ]; then
  echo "not formatted (clang-format -i these):"
  echo "$bad"
  exit 1
fi
echo "check_format: ${#files[@]} files formatted"
