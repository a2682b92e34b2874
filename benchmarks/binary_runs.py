"""Running the nlrheo binary from a benchmark script that may outlive a rebuild of it: the
binary's identity for the results, and subprocess.run that waits while it is being relinked.
Imported by benchmarks/split_bottom_scaling.py and benchmarks/minimal_dissipation.py."""
import hashlib
import os
import subprocess
import time


def binary_id(path):
    """sha256 prefix and mtime of the binary (it may be rebuilt while the benchmark runs)."""
    with open(path, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()[:12]
    return f"sha256 {digest}, mtime {time.strftime('%Y-%m-%d %H:%M:%S', time.gmtime(os.path.getmtime(path)))} UTC"


def run_binary(cmd, wait=300):
    """subprocess.run, waiting (up to `wait` s) while the binary is missing or not executable
    (being relinked)."""
    t0 = time.time()
    while True:
        try:
            return subprocess.run(cmd, capture_output=True, text=True)
        except (PermissionError, FileNotFoundError, OSError):
            if time.time() - t0 > wait:
                raise
            time.sleep(5)
