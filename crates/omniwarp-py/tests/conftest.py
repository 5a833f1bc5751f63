"""Shared fixtures of the omniwarp Python tests.

The comparisons with the CLI run the `omniwarp` binary named by OMNIWARP_CLI (the Rust harness
crates/omniwarp-cli/tests/python.rs sets it to the binary cargo built), else
$CARGO_TARGET_DIR/debug/omniwarp or target/debug/omniwarp; without one they are skipped with
the reason printed (-rs), and fail when OMNIWARP_REQUIRE_CLI=1.
"""

import os
import pathlib
import subprocess

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]
SAMPLE_CALIB = REPO / "assets" / "matsuren_0" / "calib_results.txt"
SAMPLE_JPEG = REPO / "assets" / "matsuren_0" / "image.jpg"
CALIB_DIR = REPO / "tests" / "fixtures" / "calib"


def _cli_path():
    env = os.environ.get("OMNIWARP_CLI")
    if env:
        return pathlib.Path(env)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    for profile in ("debug", "release"):
        p = target / profile / "omniwarp"
        if p.exists():
            return p
    return None


@pytest.fixture(scope="session")
def cli():
    """A function running the CLI with arguments, raising on a non-zero exit."""
    path = _cli_path()
    if path is None or not path.exists():
        msg = "no omniwarp CLI binary (set OMNIWARP_CLI or build it: cargo build -p omniwarp-cli)"
        if os.environ.get("OMNIWARP_REQUIRE_CLI") == "1":
            pytest.fail(msg)
        pytest.skip(msg)

    def run(*args, check=True):
        r = subprocess.run([str(path), *map(str, args)], capture_output=True, text=True)
        if check and r.returncode != 0:
            raise AssertionError(f"omniwarp {' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr}")
        return r

    return run


@pytest.fixture(scope="session")
def cam():
    import omniwarp

    return omniwarp.Camera.load(SAMPLE_CALIB)


@pytest.fixture(scope="session")
def small_cam():
    """A 160 x 120 Kannala-Brandt camera (fast tests)."""
    import omniwarp

    return omniwarp.Camera.load(CALIB_DIR / "small_kb4_160x120.yml")


@pytest.fixture(scope="session")
def sample_bgr():
    """The sample camera's photo, decoded by OpenCV (1600 x 1600 BGR uint8)."""
    import cv2

    img = cv2.imread(str(SAMPLE_JPEG), cv2.IMREAD_COLOR)
    assert img is not None and img.shape == (1600, 1600, 3)
    return img


def noise(shape, dtype, seed=0):
    """Smooth-ish random test content of `dtype` (full range for integers, 0..1 for float)."""
    rng = np.random.default_rng(seed)
    if np.dtype(dtype) == np.float32:
        return rng.random(shape, dtype=np.float32)
    top = np.iinfo(dtype).max
    return rng.integers(0, top, size=shape, endpoint=True).astype(dtype)
