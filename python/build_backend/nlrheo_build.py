"""nlrheo's PEP 517 build backend: `pip install .` from the repository's root (docs/python.md).

Why an in-tree backend: the module is one CMake target (python/CMakeLists.txt) linked against
Debian's PETSc, SUNDIALS and pybind11, and Debian 12 packages no CMake-aware backend
(scikit-build-core is not in bookworm) while this project's machines reach no PyPI. This file
needs the standard library only, so `requires = []` and pip's build isolation downloads nothing.

build_wheel configures the repository with CMake (Release, no tests) in BUILD_DIR, builds the
`nlrheo_python` target, which assembles the whole package in BUILD_DIR/python/nlrheo/ (the .py
files, the _core extension, the example scenes), and zips that folder with the wheel's metadata.
The C++ plot scripts and default scenes are compiled into _core: nothing is read from the
source tree at run time.

Settings (pip's `--config-settings KEY=VALUE`, or the environment):
  build-dir   the CMake build folder (default: build-pip/ in the repository; reused, so a
              second install rebuilds only what changed; ccache, when present, makes a fresh
              folder cheap too)
  CMAKE_ARGS  extra arguments to the configure step (environment, shell-quoted), e.g.
              "-DNLRHEO_WERROR=ON" (CI, so that ccache hits the objects of its main build)
  CMAKE_BUILD_PARALLEL_LEVEL  parallel jobs (environment; CMake reads it; default: all cores)
"""
import base64
import hashlib
import io
import os
import pathlib
import re
import shlex
import subprocess
import sys
import sysconfig
import tarfile
import tomllib
import zipfile

ROOT = pathlib.Path(__file__).resolve().parents[2]
TARGET = "nlrheo_python"
# Wheels are reproducible: every entry gets this timestamp (the earliest a zip file can hold).
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def _project():
    with open(ROOT / "pyproject.toml", "rb") as f:
        return tomllib.load(f)["project"]


def _version():
    """The version CMake gives the program (`nlrheo --version`), from the top-level project()."""
    text = (ROOT / "CMakeLists.txt").read_text()
    m = re.search(r"project\(\s*nlrheo\s+VERSION\s+([0-9][0-9.]*)", text)
    if not m:
        raise RuntimeError("CMakeLists.txt: no `project(nlrheo VERSION x.y.z ...)` to take the version from")
    return m.group(1)


def _dist_info_name():
    return f"{_project()['name']}-{_version()}.dist-info"


def _metadata():
    p = _project()
    lines = ["Metadata-Version: 2.1", f"Name: {p['name']}", f"Version: {_version()}"]
    if "description" in p:
        lines.append(f"Summary: {p['description']}")
    if "requires-python" in p:
        lines.append(f"Requires-Python: {p['requires-python']}")
    if "license" in p and "text" in p["license"]:
        lines.append(f"License: {p['license']['text']}")
    for dep in p.get("dependencies", []):
        lines.append(f"Requires-Dist: {dep}")
    for label, url in p.get("urls", {}).items():
        lines.append(f"Project-URL: {label}, {url}")
    return "\n".join(lines) + "\n"


def _tag():
    """cpXY-cpXY-<platform>: the extension is built for this interpreter and links this system's
    libraries (PETSc, SUNDIALS), so the wheel is for this machine's kind only."""
    py = f"cp{sys.version_info.major}{sys.version_info.minor}"
    plat = sysconfig.get_platform().replace("-", "_").replace(".", "_")
    return f"{py}-{py}-{plat}"


def _wheel_file():
    return f"Wheel-Version: 1.0\nGenerator: nlrheo_build\nRoot-Is-Purelib: false\nTag: {_tag()}\n"


def _run(cmd):
    # pip shows this output with -v, and on failure.
    print("nlrheo_build:", " ".join(shlex.quote(str(c)) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True, stdout=sys.stderr)


def _build_dir(config_settings):
    setting = (config_settings or {}).get("build-dir")
    return pathlib.Path(setting).resolve() if setting else ROOT / "build-pip"


def _build(config_settings):
    """Configures and builds the module; returns the package folder CMake assembled."""
    build = _build_dir(config_settings)
    configure = ["cmake", "-S", ROOT, "-B", build, "-DCMAKE_BUILD_TYPE=Release", "-DBUILD_TESTING=OFF",
                 f"-DPython3_EXECUTABLE={sys.executable}"]
    configure += shlex.split(os.environ.get("CMAKE_ARGS", ""))
    _run(configure)
    jobs = os.environ.get("CMAKE_BUILD_PARALLEL_LEVEL") or str(os.cpu_count() or 1)
    _run(["cmake", "--build", build, "--target", TARGET, "-j", jobs])
    return build / "python" / "nlrheo"


def _package_files(package):
    """(path in the wheel, file) for every file the package needs: its .py files, the extension
    built for this interpreter, the example scenes. Stale extensions of other interpreters and
    byte-code caches in the build folder are left out."""
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    files = []
    for f in sorted(package.rglob("*")):
        rel = f.relative_to(package)
        if f.is_dir() or "__pycache__" in rel.parts:
            continue
        if f.name.startswith("_core.") and not f.name.endswith(suffix):
            continue
        if f.suffix not in (".py", ".toml", ".so"):
            continue
        files.append((f"nlrheo/{rel.as_posix()}", f))
    if not any(name.endswith(suffix) for name, _ in files):
        raise RuntimeError(f"{package}: no _core{suffix} after the build")
    return files


def _record_line(name, data):
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{name},sha256={digest},{len(data)}"


def _write_zip_entry(zf, name, data, executable=False):
    info = zipfile.ZipInfo(name, ZIP_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if executable else 0o644) << 16
    zf.writestr(info, data)


# ---- PEP 517 hooks ---------------------------------------------------------------------------

def get_requires_for_build_wheel(config_settings=None):
    return []  # CMake, the compilers and the libraries are Debian's (scripts/setup.sh)


def get_requires_for_build_sdist(config_settings=None):
    return []


def prepare_metadata_for_build_wheel(metadata_directory, config_settings=None):
    info = pathlib.Path(metadata_directory) / _dist_info_name()
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text(_metadata())
    (info / "WHEEL").write_text(_wheel_file())
    return info.name


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    return pack_wheel(_build(config_settings), wheel_directory)


def pack_wheel(package, wheel_directory):
    """The wheel of the package folder `package` (as CMake assembles it) in `wheel_directory`;
    returns its file name. Separate from the build so that tests/python/test_build_backend.py
    can check the wheel's format on the build tree's package."""
    name = f"{_project()['name']}-{_version()}-{_tag()}.whl"
    info = _dist_info_name()
    records = []
    with zipfile.ZipFile(pathlib.Path(wheel_directory) / name, "w") as zf:
        for arcname, f in _package_files(package):
            data = f.read_bytes()
            _write_zip_entry(zf, arcname, data, executable=f.suffix == ".so")
            records.append(_record_line(arcname, data))
        for arcname, text in ((f"{info}/METADATA", _metadata()), (f"{info}/WHEEL", _wheel_file()),
                              (f"{info}/top_level.txt", "nlrheo\n")):
            data = text.encode()
            _write_zip_entry(zf, arcname, data)
            records.append(_record_line(arcname, data))
        records.append(f"{info}/RECORD,,")
        _write_zip_entry(zf, f"{info}/RECORD", ("\n".join(records) + "\n").encode())
    return name


def build_sdist(sdist_directory, config_settings=None):
    """The files git tracks, with PKG-INFO, as name-version.tar.gz (needs a git checkout)."""
    base = f"{_project()['name']}-{_version()}"
    tracked = subprocess.run(["git", "-C", ROOT, "ls-files", "-z"], check=True, capture_output=True).stdout
    name = f"{base}.tar.gz"
    with tarfile.open(pathlib.Path(sdist_directory) / name, "w:gz", format=tarfile.PAX_FORMAT) as tf:
        for rel in sorted(p for p in tracked.decode().split("\0") if p):
            if (ROOT / rel).is_file():
                tf.add(ROOT / rel, arcname=f"{base}/{rel}", recursive=False)
        data = _metadata().encode()
        info = tarfile.TarInfo(f"{base}/PKG-INFO")
        info.size = len(data)
        tf.addfile(info, io.BytesIO(data))
    return name
