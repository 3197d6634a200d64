"""Fixtures of the Python module's tests (ctest runs them with pytest: tests/CMakeLists.txt).

The shared real data is found as the C++ tests find it: ISHOT_SHARED_DATA, else the CMake
setting passed in ISHOT_SHARED_DATA_DEFAULT. A missing file skips the test, or fails it with
ISHOT_REQUIRE_SHARED_DATA=1 (CI). ``ishot_cli`` runs the build's ``ishot`` (ISHOT_BINARY_DIR)."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess

import pytest


def _shared_root() -> pathlib.Path:
    return pathlib.Path(os.environ.get("ISHOT_SHARED_DATA")
                        or os.environ.get("ISHOT_SHARED_DATA_DEFAULT", "../shared/data"))


@pytest.fixture(scope="session")
def shared():
    """shared("real/...") -> the path of a shared data file, or skip/fail when it is missing."""
    def find(relative: str) -> pathlib.Path:
        path = _shared_root() / relative
        if not path.exists():
            message = f"shared data file missing: {path} (set ISHOT_SHARED_DATA)"
            if os.environ.get("ISHOT_REQUIRE_SHARED_DATA") == "1":
                pytest.fail(message + "; ISHOT_REQUIRE_SHARED_DATA=1")
            pytest.skip(message)
        return path
    return find


@pytest.fixture(scope="session")
def ishot_cli():
    """ishot_cli("info", "--json", path) -> CompletedProcess of the build's `ishot`."""
    binary = pathlib.Path(os.environ.get("ISHOT_BINARY_DIR", "build")) / "tools" / "ishot"
    if not binary.exists():
        pytest.fail(f"{binary} does not exist: set ISHOT_BINARY_DIR to the build folder")

    def run(*args, check: bool = True) -> subprocess.CompletedProcess:
        result = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True)
        if check and result.returncode != 0:
            raise AssertionError(f"ishot {' '.join(map(str, args))} exited "
                                 f"{result.returncode}:\n{result.stdout}\n{result.stderr}")
        return result
    return run


def cli_json(result: subprocess.CompletedProcess) -> dict:
    return json.loads(result.stdout)


@pytest.fixture(scope="session")
def tiny_map(ishot_cli):
    """The tiny simulated scenario (seed 3) with its intensity LUT, ISHOT-C map and voting model:
    the same cached folder, made under the same lock, as the C++ tests' (tests/support/
    tiny_map.hpp), in <build>/test-cache/tiny-seed3."""
    import fcntl

    build = pathlib.Path(os.environ.get("ISHOT_BINARY_DIR", "build"))
    cache = build / "test-cache"
    cache.mkdir(parents=True, exist_ok=True)
    done = cache / "tiny-seed3"
    with open(cache / "tiny-seed3.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (done / "model.yaml").exists():
            work = cache / f"tiny-seed3.making-{os.getpid()}"
            w = str(work)
            ishot_cli("simulate", "--scenario", "tiny", "--seed", "3", "--out", w)
            ishot_cli("calibrate-intensity", f"{w}/calibration/drive.pcap", "--mount",
                      f"{w}/calibration/mount.yaml", "--trajectory",
                      f"{w}/calibration/trajectory.tum", "--quiet", "--out", f"{w}/intensity.yaml")
            ishot_cli("build-map", "--recording", f"{w}/map", "--intensity", f"{w}/intensity.yaml",
                      "--threads", "2", "--out", f"{w}/map.ishotdb")
            ishot_cli("fit-model", "--db", f"{w}/map.ishotdb", "--scans", f"{w}/train",
                      "--intensity", f"{w}/intensity.yaml", "--threads", "2", "--out",
                      f"{w}/model.yaml")
            work.rename(done)
    return done
