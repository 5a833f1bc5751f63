#!/usr/bin/env python3
"""omniwarp's Kannala-Brandt (kb4) LUT and undistortion against OpenCV's fisheye module, in one run.

    python3 bench/compare_kb4.py [--sizes WxH,...] [--runs N] [--backend native|gpu|...]

Uses bench/compare_opencv.py's pinned virtual environment (bench/.venv) and binary. Runs
`omniwarp bench --model kb4 --json --write-workload DIR` and, on the very lens omniwarp timed
(DIR/WxH/camera.json) and the same view (the sf = 4 perspective: Knew = [[W/4, 0, W/2],
[0, W/4, H/2], [0, 0, 1]]), times `cv2.fisheye.initUndistortRectifyMap(K, D, I, Knew, (W, H),
CV_32FC1)` and that map plus `cv2.remap` (RGBA8 bilinear, the fused-undistortion workload).
Prints the ratio omniwarp / OpenCV (below 1: omniwarp is faster) and the largest distance
between the two maps where OpenCV's lands inside the image.
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import compare_opencv as base  # noqa: E402


def median_ms(f, runs):
    f()
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        f()
        times.append((time.perf_counter() - t) * 1e3)
    times.sort()
    return times[len(times) // 2]


def bootstrap():
    """Re-runs this script in compare_opencv.py's pinned venv (made by it when missing)."""
    import os
    import subprocess

    if Path(sys.prefix).resolve() == base.VENV.resolve():
        return
    marker = base.VENV / ".pinned"
    if not marker.exists() or marker.read_text() != "\n".join(base.PINNED):
        subprocess.run([sys.executable, str(Path(base.__file__).resolve()), "--help"],
                       check=True, stdout=subprocess.DEVNULL)
    env = {k: v for k, v in os.environ.items() if k not in base.STRIP_ENV}
    py = str(base.venv_python())
    os.execve(py, [py, str(Path(__file__).resolve()), *sys.argv[1:]], env)


def main():
    bootstrap()
    import cv2
    import numpy as np

    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1920x1080,3840x2160")
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--backend", default="native")
    a = ap.parse_args()
    exe = base.omniwarp_binary()
    with tempfile.TemporaryDirectory() as tmp:
        out = base.run_checked(
            [exe, "bench", "--json", "--model", "kb4", "--backend", a.backend, "--sizes", a.sizes,
             "--runs", a.runs, "--write-workload", tmp],
            "omniwarp bench",
        )
        bench = json.loads(out)
        rows = []
        for size in a.sizes.split(","):
            w, h = (int(v) for v in size.split("x"))
            d = Path(tmp) / f"{w}x{h}"
            cam = json.loads((d / "camera.json").read_text())
            p = cam["params"]
            K = np.array([[p["fx"], 0, p["cx"]], [0, p["fy"], p["cy"]], [0, 0, 1]], np.float64)
            D = np.array([p["k1"], p["k2"], p["k3"], p["k4"]], np.float64).reshape(4, 1)
            knew = np.array([[w / 4, 0, w / 2], [0, w / 4, h / 2], [0, 0, 1]], np.float64)
            eye = np.eye(3)

            def cv_map():
                return cv2.fisheye.initUndistortRectifyMap(K, D, eye, knew, (w, h), cv2.CV_32FC1)

            mx, my = cv_map()
            lut = np.load(d / "lut.npy")
            inside = (mx >= 0) & (my >= 0) & (mx <= w - 1) & (my <= h - 1) & (lut[..., 0] > -1e5)
            diff = float(np.max(np.hypot(lut[..., 0] - mx, lut[..., 1] - my)[inside]))
            src = cv2.imread(str(d / "source_rgba.png"), cv2.IMREAD_UNCHANGED)
            t_map = median_ms(cv_map, a.runs)

            def cv_undistort():
                m1, m2 = cv_map()
                cv2.remap(src, m1, m2, cv2.INTER_LINEAR)

            t_und = median_ms(cv_undistort, a.runs)
            ours = {
                (r["workload"], r["variant"]): r["median_ms"]
                for r in bench["results"]
                if (r["width"], r["height"]) == (w, h)
            }
            o_lut = ours[("lut", "exact")]
            o_und = ours[("undistort", "fused rgba8 bilinear")]
            rows.append((size, o_lut, t_map, o_und, t_und, diff, int(inside.sum())))
    print(f"omniwarp {bench['backend']} vs OpenCV {cv2.__version__} ({cv2.getNumThreads()} threads), kb4 lens, median of {a.runs}")
    print("| size | lut ms | cv2.fisheye map ms | ratio | fused undistort ms | cv2 map+remap ms | ratio | max map diff px (pixels) |")
    print("|---|---|---|---|---|---|---|---|")
    for size, ol, cl, ou, cu, diff, n in rows:
        print(f"| {size} | {ol:.1f} | {cl:.1f} | {ol / cl:.2f} | {ou:.1f} | {cu:.1f} | {ou / cu:.2f} | {diff:.2e} ({n}) |")


if __name__ == "__main__":
    try:
        main()
    except base.Failure as e:
        base.die(str(e))
