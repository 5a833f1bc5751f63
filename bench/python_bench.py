#!/usr/bin/env python3
"""The Python package's costs, in one run: the binding against the library, OpenCV from Python,
and Ray Data with one and two actors.

    python bench/python_bench.py [--sizes WxH,...] [--runs N] [--ray-images N] [--json FILE]

Run it with a Python that has the package (built in release: `pip install ./crates/omniwarp-py`),
opencv-python-headless and numpy, and for the Ray part `ray[data]` (without Ray that part is
skipped with a note). It needs the CLI in release (target/release/omniwarp, or --omniwarp).

1. Binding overhead: `omniwarp bench --json --backend native --write-workload DIR` times the
   library in process (8-bit bilinear remap through the view's LUT, as `u(img)` runs on the
   native engine); then, on the calibration and images it wrote, `u(img)` from Python on the
   same engine and view. The script checks that `u.lut()` is bench's LUT, so the work is the
   same. Overhead = Python time / library time - 1.
2. `cv2.remap` with float32 maps (bench's LUT) on the same image, 2 threads, from Python.
3. Ray: `ray.init(num_cpus=2)`, `read_images` of N JPEGs (the bundled sample with noise), the
   `omniwarp.ray.Undistort` actor pool (1 and 2 actors, half a CPU each), then either
   consumed in the driver (decode and undistortion) or written with `write_images` as PNG;
   images/s over the whole job.
"""

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "assets" / "matsuren_0"
# bench's LUT view: the toolbox's perspective undistortion, sf = 4, at the workload's size.
SF = 4.0


def die(msg):
    print(f"error: {msg}", file=sys.stderr)
    sys.exit(1)


def timed(fn, runs):
    """Times of `runs` calls after one warm-up call, in ms."""
    fn()
    out = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t) * 1e3)
    return out


def library_times(exe, size, runs, workdir):
    r = subprocess.run(
        [str(exe), "bench", "--json", "--backend", "native", "--sizes", size, "--runs",
         str(runs), "--write-workload", str(workdir)],
        capture_output=True, text=True)
    if r.returncode != 0:
        die(f"omniwarp bench: exit {r.returncode}: {r.stderr.strip()}")
    res = json.loads(r.stdout)
    got = {}
    for row in res["results"]:
        if row["workload"] == "remap" and row["variant"] in ("rgba8 bilinear", "gray8 bilinear"):
            got[row["variant"].split()[0]] = row
    return res["backend"], got


def binding_rows(exe, size, runs, tmp):
    import cv2
    import omniwarp

    cv2.setNumThreads(2)
    backend, lib = library_times(exe, size, runs, tmp)
    d = tmp / size
    w, h = map(int, size.split("x"))
    cam = omniwarp.Camera.load(d / "calib_results.txt")
    lut = np.load(d / "lut.npy").astype(np.float32)
    # bench's LUT is the invpol or the exact projection's: take the one that matches.
    u = None
    for method in ("invpol", "exact"):
        cand = omniwarp.Undistorter(cam, backend="native", view="perspective", sf=SF,
                                    size=(w, h), method=method)
        mine = cand.lut()
        if mine.shape == lut.shape and np.array_equal(mine, lut):
            u = cand
            break
    if u is None:
        die(f"{size}: no Undistorter reproduces bench's LUT (the workloads would differ)")
    rgba = cv2.imread(str(d / "source_rgba.png"), cv2.IMREAD_UNCHANGED)
    gray = cv2.imread(str(d / "source_gray.png"), cv2.IMREAD_UNCHANGED)
    if rgba is None or rgba.shape[2] != 4 or gray is None or gray.ndim != 2:
        die(f"{size}: bench's source images did not read as RGBA and gray")
    rows = []
    for name, img in (("rgba8", rgba), ("gray8", gray)):
        py = timed(lambda: u(img), runs)
        cv = timed(lambda: cv2.remap(img, lut, None, cv2.INTER_LINEAR), runs)
        libm = lib[name]["median_ms"]
        libmin = lib[name]["min_ms"]
        rows.append(dict(
            size=size, variant=f"{name} bilinear remap", backend=backend,
            library_median_ms=libm, library_min_ms=libmin,
            python_median_ms=statistics.median(py), python_min_ms=min(py),
            overhead_median=statistics.median(py) / libm - 1,
            overhead_min=min(py) / libmin - 1,
            cv2_median_ms=statistics.median(cv), cv2_min_ms=min(cv),
            ratio_vs_cv2=statistics.median(py) / statistics.median(cv),
        ))
    return rows


def ray_rows(n, tmp, batch_size):
    try:
        import ray
    except ImportError as e:
        print(f"note: Ray is not installed ({e}): the Ray part is skipped", file=sys.stderr)
        return []
    import cv2
    import omniwarp.ray

    src = tmp / "ray_in"
    src.mkdir()
    base = cv2.imread(str(SAMPLE / "image.jpg"))
    if base is None:
        die(f"cannot read {SAMPLE / 'image.jpg'}")
    rng = np.random.default_rng(0)
    for i in range(n):
        img = np.clip(base.astype(np.int16) + rng.integers(-8, 9, base.shape), 0, 255)
        if not cv2.imwrite(str(src / f"img{i:03d}.jpg"), img.astype(np.uint8)):
            die(f"writing {src / f'img{i:03d}.jpg'}")
    view = dict(view="cylindrical", hfov=160, size=(1280, 640))
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    ray.data.DataContext.get_current().enable_progress_bars = False
    rows = []
    try:
        for sink in ("none", "png"):
            for actors in (1, 2):
                out = tmp / f"ray_out_{sink}{actors}"
                t = time.perf_counter()
                ds = ray.data.read_images(str(src)).map_batches(
                    omniwarp.ray.Undistort,
                    fn_constructor_kwargs=dict(calib=str(SAMPLE / "calib_results.txt"),
                                               backend="native", **view),
                    batch_format="numpy", batch_size=batch_size, concurrency=actors,
                    num_cpus=0.5,
                )
                if sink == "png":
                    ds.write_images(str(out), column="image", file_format="png")
                    done = len(list(out.glob("*.png")))
                else:
                    # Consumed in the driver and dropped: decode and undistortion only.
                    done = sum(len(b["image"]) for b in ds.iter_batches(batch_format="numpy"))
                dt = time.perf_counter() - t
                if done != n:
                    die(f"Ray with {actors} actors ({sink}) gave {done} of {n} images")
                rows.append(dict(actors=actors, sink=sink, images=n, seconds=dt,
                                 images_per_s=n / dt, batch_size=batch_size,
                                 view="cylindrical hfov 160, 1280x640"))
    finally:
        ray.shutdown()
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1920x1080,3840x2160")
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--ray-images", type=int, default=200)
    ap.add_argument("--batch-size", type=int, default=8)
    ap.add_argument("--omniwarp", default=str(ROOT / "target" / "release" / "omniwarp"))
    ap.add_argument("--json", help="also write the results to this file")
    a = ap.parse_args()
    exe = Path(a.omniwarp)
    if not exe.exists():
        die(f"no CLI at {exe} (cargo build --release -p omniwarp-cli, or --omniwarp PATH)")
    import cv2
    import omniwarp

    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        rows = []
        for size in a.sizes.split(","):
            rows += binding_rows(exe, size, a.runs, tmp)
        ray = ray_rows(a.ray_images, tmp, a.batch_size) if a.ray_images > 0 else []
    try:
        import ray as _ray
        ray_version = _ray.__version__
    except ImportError:
        ray_version = None
    res = dict(
        machine=dict(cpus=os.cpu_count(), python=platform.python_version(),
                     numpy=np.__version__, opencv=cv2.__version__, ray=ray_version,
                     omniwarp=omniwarp.__version__, loadavg=os.getloadavg()),
        runs=a.runs, binding=rows, ray=ray)
    print("| size | workload | library ms (median / min) | u(img) ms (median / min) "
          "| overhead (median / min) | cv2.remap ms (median) | u(img) / cv2.remap |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['size']} | {r['variant']} | {r['library_median_ms']:.2f} / "
              f"{r['library_min_ms']:.2f} | {r['python_median_ms']:.2f} / {r['python_min_ms']:.2f}"
              f" | {100 * r['overhead_median']:+.1f}% / {100 * r['overhead_min']:+.1f}% | "
              f"{r['cv2_median_ms']:.2f} | {r['ratio_vs_cv2']:.2f} |")
    if ray:
        print()
        print("| Ray actors | output | images | s | images/s |")
        print("|---|---|---|---|---|")
        for r in ray:
            sink = "PNG files (write_images)" if r["sink"] == "png" else "none (iter_batches)"
            print(f"| {r['actors']} | {sink} | {r['images']} | {r['seconds']:.1f} | "
                  f"{r['images_per_s']:.2f} |")
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
