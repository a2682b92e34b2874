#!/usr/bin/env python3
"""The layers of nlrheo's libraries (docs/architecture.md): no file includes a header of a layer
above its own. A layer is a folder: src/<layer>/, include/nlrheo/<layer>/ (solvers/ for the
solvers). Usage: check_layers.py SOURCE_DIR; exit 1 with every offending include listed."""
import pathlib
import re
import sys

# Each layer with the layers below it that it may use (its own is always allowed).
BELOW = {
    "core": [],
    "rheology": ["core"],
    "io": ["core"],
    "scene": ["core", "rheology", "io"],
    "calibration": ["core", "rheology", "io"],
    "solvers": ["core", "rheology", "io", "scene", "calibration"],
    "estimators": ["core", "rheology", "io", "scene", "calibration", "solvers"],
    "dem": ["core", "rheology", "io", "scene"],
    "pipeline": ["core", "rheology", "io", "scene", "calibration", "solvers", "estimators", "dem"],
    "app": ["core", "rheology", "io", "scene", "calibration", "solvers", "dem"],
    "cli": ["core", "rheology", "io", "scene", "calibration", "solvers", "estimators", "dem", "pipeline", "app"],
}
INCLUDE = re.compile(r'^\s*#\s*include\s+"nlrheo/([a-z0-9_]+)/')


def layer_of(root: pathlib.Path, f: pathlib.Path):
    parts = f.relative_to(root).parts
    if parts[0] == "solvers":
        return "solvers"
    if parts[0] == "src" and len(parts) > 2:
        return parts[1]
    if parts[:2] == ("include", "nlrheo") and len(parts) > 3:
        return parts[2]
    return None


def main() -> int:
    root = pathlib.Path(sys.argv[1]).resolve()
    files = [f for d in ("src", "include", "solvers") for f in (root / d).rglob("*")
             if f.suffix in (".cpp", ".hpp", ".inc", ".h")]
    bad, seen = [], set()
    for f in sorted(files):
        layer = layer_of(root, f)
        if layer is None:
            continue
        if layer not in BELOW:
            bad.append(f"{f.relative_to(root)}: layer '{layer}' is not in check_layers.py's table")
            continue
        seen.add(layer)
        for n, line in enumerate(f.read_text(errors="replace").splitlines(), 1):
            m = INCLUDE.match(line)
            if m and m.group(1) != layer and m.group(1) not in BELOW[layer]:
                bad.append(f"{f.relative_to(root)}:{n}: layer '{layer}' includes a header of '{m.group(1)}'")
    if len(seen) < len(BELOW) - 1:  # every layer has files (a renamed folder would pass vacuously)
        bad.append(f"only {sorted(seen)} found under {root}")
    print("\n".join(bad) if bad else f"layers: {len(files)} files, every include within its own layer or below")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
