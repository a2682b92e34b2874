#!/usr/bin/env bash
# Installs, builds and runs the default test suite (every label but `slow`).
# `bash scripts/test.sh -L slow` runs the long physics checks instead; other ctest arguments pass through.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
bash "$root/scripts/build.sh"
if [ $# -eq 0 ]; then set -- -LE slow; fi
status=0
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" "$@" || status=$?
# ctest shows a passing test's output only in its log: the pytest summary line, for the record.
grep -h -E "^[0-9]+ passed|^=+ .*(passed|failed)" "$build/Testing/Temporary/LastTest.log" 2>/dev/null |
  sed 's/^/pytest (python.pytest): /' || true
exit $status
