#!/usr/bin/env python3
"""omniwarp against OpenCV on the very same workloads, in one run.

    python3 bench/compare_opencv.py [--quick] [--sizes WxH,...] [--runs N] [--rounds R] [--json FILE]

Creates bench/.venv with pinned opencv-python-headless and numpy and re-runs itself there; builds
omniwarp in release when the binary is missing or older than the sources; runs
`omniwarp bench --json --write-workload DIR` (same sizes, same runs) and times OpenCV and NumPy
on the calibration, images and LUT that omniwarp wrote and timed. Prints one Markdown table.
Accuracy is against exact float64 bilinear computed here from the same LUT and image.
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / "bench" / ".venv"
PINNED = ["opencv-python-headless==5.1.0.95", "numpy==2.4.6"]
# numpy on this kind of machine is slowed by these when they are set; the child runs without them.
STRIP_ENV = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")
# The view of every workload: the toolbox's own perspective undistortion, sf = 4.
SF = 4.0
# The source formats of the remap workloads (omniwarp bench has rgb8 with bilinear only).
FORMATS = ("gray8", "rgb8", "rgba8")
# Samples of the lens curve used by the Kannala-Brandt least-squares fit.
KB_FIT_SAMPLES = 2000


class Failure(Exception):
    """A failure reported as one `error:` line."""


def die(msg):
    print(f"error: {msg}", file=sys.stderr)
    sys.exit(1)


# ---------------------------------------------------------------------------------------------
# Bootstrap: the virtual environment, then re-exec inside it.


def venv_python():
    return VENV / "bin" / "python"


def bootstrap():
    in_venv = Path(sys.prefix).resolve() == VENV.resolve()
    env_dirty = any(k in os.environ for k in STRIP_ENV)
    marker = VENV / ".pinned"
    want = "\n".join(PINNED)
    if in_venv and not env_dirty and marker.exists() and marker.read_text() == want:
        return
    if not venv_python().exists():
        r = subprocess.run([sys.executable, "-m", "venv", str(VENV)], capture_output=True, text=True)
        if r.returncode != 0:
            die(f"creating {VENV}: {r.stderr.strip().splitlines()[-1] if r.stderr else r.returncode}")
    if not marker.exists() or marker.read_text() != want:
        print(f"installing {' '.join(PINNED)} into {VENV} ...", file=sys.stderr)
        r = subprocess.run(
            [str(venv_python()), "-m", "pip", "install", "-q", "--disable-pip-version-check", *PINNED],
            capture_output=True,
            text=True,
        )
        if r.returncode != 0:
            last = (r.stderr or r.stdout).strip().splitlines()
            die(f"pip install {' '.join(PINNED)} failed: {last[-1] if last else r.returncode}")
        marker.write_text(want)
    env = {k: v for k, v in os.environ.items() if k not in STRIP_ENV}
    py = str(venv_python())
    os.execve(py, [py, str(Path(sys.argv[0]).resolve()), *sys.argv[1:]], env)


# ---------------------------------------------------------------------------------------------
# omniwarp: build when stale, run its bench and remap.


def target_dir():
    return Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))


def omniwarp_binary():
    exe = target_dir() / "release" / "omniwarp"
    sources = [ROOT / "Cargo.toml", ROOT / "Cargo.lock"]
    for d in ("src", "shaders", "assets", "crates/omniwarp-cli/src"):
        sources += [p for p in (ROOT / d).rglob("*") if p.is_file()]
    newest = max(p.stat().st_mtime for p in sources if p.exists())
    if not exe.exists() or exe.stat().st_mtime < newest:
        print("building omniwarp (cargo build --release) ...", file=sys.stderr)
        r = subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT)
        if r.returncode != 0 or not exe.exists():
            raise Failure(f"cargo build --release failed (exit {r.returncode})")
    return exe


def run_checked(cmd, what):
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if r.returncode != 0:
        lines = r.stderr.strip().splitlines()
        raise Failure(f"{what}: {lines[-1] if lines else f'exit {r.returncode}'}")
    return r.stdout


# ---------------------------------------------------------------------------------------------
# The calibration file and the toolbox's LUT builder, vectorised in float64.


def read_calib(path):
    """calib_results.txt: five data lines, comments and blank lines skipped by content."""
    rows = []
    for line in Path(path).read_text().splitlines():
        s = line.strip()
        if s and not s.startswith("#"):
            rows.append([float(t) for t in s.split()])
    if len(rows) < 5:
        raise Failure(f"{path}: expected 5 data lines, found {len(rows)}")
    ss = rows[0][1 : 1 + int(rows[0][0])]
    invpol = rows[1][1 : 1 + int(rows[1][0])]
    xc, yc = rows[2][:2]
    c, d, e = rows[3][:3]
    height, width = int(rows[4][0]), int(rows[4][1])
    return dict(ss=ss, invpol=invpol, xc=xc, yc=yc, c=c, d=d, e=e, height=height, width=width)


def toolbox_lut(np, cal, w, h, sf):
    """create_perspecive_undistortion_LUT in float64: (H, W, 2) with [..., 0] = col, [..., 1] = row."""
    i, j = np.meshgrid(np.arange(h, dtype=np.float64), np.arange(w, dtype=np.float64), indexing="ij")
    x = i - h / 2.0
    y = j - w / 2.0
    z = -w / sf
    n = np.sqrt(x * x + y * y)
    with np.errstate(divide="ignore", invalid="ignore"):
        theta = np.arctan(z / n)
        rho = np.zeros_like(theta)
        for a in reversed(cal["invpol"]):  # Horner
            rho = rho * theta + a
        u = x / n * rho
        v = y / n * rho
    row = cal["c"] * u + cal["d"] * v + cal["xc"]
    col = cal["e"] * u + v + cal["yc"]
    zero = n == 0
    row[zero] = cal["xc"]
    col[zero] = cal["yc"]
    return np.stack([col, row], axis=-1)


def fit_kannala_brandt(np, cal):
    """K and D (k1..k4) so that OpenCV's fisheye model follows the OCamCalib lens curve.

    The curve is the off-axis angle theta against the sensor radius rho (from ss), sampled from
    the centre to the farthest image corner, as far as the angle keeps growing and stays below
    90 degrees (a pinhole view, which initUndistortRectifyMap makes, sees nothing beyond).
    Kannala-Brandt: rho = f (theta + k1 theta^3 + k2 theta^5 + k3 theta^7 + k4 theta^9), linear
    in (f, f k1, .., f k4), so a plain linear least squares.
    """
    h, w = cal["height"], cal["width"]
    corners = np.array([[0, 0], [0, w - 1], [h - 1, 0], [h - 1, w - 1]], dtype=np.float64)
    rmax = np.max(np.hypot(corners[:, 0] - cal["xc"], corners[:, 1] - cal["yc"]))
    rho = np.linspace(0.0, rmax, KB_FIT_SAMPLES)
    wz = np.polynomial.polynomial.polyval(rho, cal["ss"])
    theta = np.arctan2(rho, -wz)  # angle from the -z optical axis
    ok = np.ones_like(rho, dtype=bool)
    grow = np.diff(theta) > 0
    if not grow.all():
        ok[np.argmin(grow) + 1 :] = False
    ok &= theta < np.pi / 2 * 0.999
    rho, theta = rho[ok], theta[ok]
    a = np.stack([theta ** (2 * k + 1) for k in range(5)], axis=1)
    coef, *_ = np.linalg.lstsq(a, rho, rcond=None)
    f = coef[0]
    dist = coef[1:] / f
    resid = a @ coef - rho
    # OpenCV axes: x = column, y = row; the affine stretch (c, d, e) is left out (c ~ 1, d, e ~ 0).
    k = np.array([[f, 0.0, cal["yc"]], [0.0, f, cal["xc"]], [0.0, 0.0, 1.0]])
    return dict(
        K=k,
        D=dist.reshape(4, 1),
        f=float(f),
        k=[float(v) for v in dist],
        rho_max=float(rho[-1]),
        theta_max_deg=float(np.degrees(theta[-1])),
        resid_max_px=float(np.max(np.abs(resid))),
        resid_rms_px=float(np.sqrt(np.mean(resid ** 2))),
    )


# ---------------------------------------------------------------------------------------------
# Exact float64 bilinear: floor and floor + 1, outside pixels = 0, round half up.


def exact_bilinear(np, img, lut, rows_per_chunk=256):
    h_out, w_out = lut.shape[:2]
    h, w = img.shape[:2]
    ch = 1 if img.ndim == 2 else img.shape[2]
    src = img.reshape(h, w, ch).astype(np.float64)
    out = np.empty((h_out, w_out, ch), dtype=np.uint8)
    for r0 in range(0, h_out, rows_per_chunk):
        part = lut[r0 : r0 + rows_per_chunk].astype(np.float64)
        x, y = part[..., 0], part[..., 1]
        bad = ~(np.isfinite(x) & np.isfinite(y) & (x > -1e5) & (y > -1e5))
        x = np.where(bad, -10.0, x)
        y = np.where(bad, -10.0, y)
        x0 = np.floor(x)
        y0 = np.floor(y)
        fx = (x - x0)[..., None]
        fy = (y - y0)[..., None]
        x0 = x0.astype(np.int64)
        y0 = y0.astype(np.int64)
        acc = np.zeros(x.shape + (ch,), dtype=np.float64)
        for dy, wy in ((0, 1.0 - fy), (1, fy)):
            for dx, wx in ((0, 1.0 - fx), (1, fx)):
                xi = x0 + dx
                yi = y0 + dy
                inside = (xi >= 0) & (xi < w) & (yi >= 0) & (yi < h)
                v = src[np.clip(yi, 0, h - 1), np.clip(xi, 0, w - 1)]
                v[~inside] = 0.0
                acc += wx * wy * v
        out[r0 : r0 + rows_per_chunk] = np.clip(np.floor(acc + 0.5), 0, 255).astype(np.uint8)
    return out.reshape(lut.shape[:2] if ch == 1 else lut.shape[:2] + (ch,))


def abs_err(np, a, b):
    if a.shape != b.shape:
        raise Failure(f"shape mismatch {a.shape} vs {b.shape}")
    d = np.abs(a.astype(np.int16) - b.astype(np.int16))
    return dict(max=int(d.max()), mean=float(d.mean()))


# ---------------------------------------------------------------------------------------------


def fmt_mean(m):
    return f"{m:.4f}" if m == 0 or m >= 1e-3 else f"{m:.1e}"


def median_ms(runs, f):
    f()  # warm-up, as omniwarp bench does
    t = []
    for _ in range(runs):
        s = time.perf_counter()
        f()
        t.append((time.perf_counter() - s) * 1e3)
    t.sort()
    return dict(median_ms=t[len(t) // 2], min_ms=t[0], max_ms=t[-1])


def cpu_model():
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="first size only, 3 runs")
    p.add_argument("--sizes", default="1920x1080,3840x2160", help="output sizes WxH, comma separated")
    p.add_argument("--runs", type=int, help="timed runs per workload on both sides (default 7, 3 with --quick)")
    p.add_argument("--json", metavar="FILE", help="also write the raw figures as JSON")
    p.add_argument("--keep", metavar="DIR", help="write the workloads into DIR and keep them")
    p.add_argument("--rounds", type=int, default=1,
                   help="timing rounds, each omniwarp's bench then OpenCV's timings; every figure is the "
                        "lowest median over the rounds, on both sides (default 1)")
    return p.parse_args()


def main():
    args = parse_args()
    import cv2
    import numpy as np

    sizes = []
    for s in args.sizes.split(","):
        try:
            w, h = (int(v) for v in s.strip().lower().split("x"))
        except ValueError:
            raise Failure(f"--sizes: '{s}' is not WxH")
        if w <= 0 or h <= 0:
            raise Failure(f"--sizes: '{s}' has a zero side")
        sizes.append((w, h))
    if args.quick:
        sizes = sizes[:1]
    runs = args.runs if args.runs else (3 if args.quick else 7)
    if runs < 1:
        raise Failure("--runs must be at least 1")

    rounds = args.rounds
    if rounds < 1:
        raise Failure("--rounds must be at least 1")

    exe = omniwarp_binary()
    load_before = os.getloadavg()
    version = run_checked([exe, "--version"], "omniwarp --version").strip()
    tmp = tempfile.TemporaryDirectory(prefix="omniwarp-cmp-")
    work = Path(args.keep) if args.keep else Path(tmp.name)
    size_arg = ",".join(f"{w}x{h}" for w, h in sizes)

    def omniwarp_bench(r):
        print(f"round {r + 1}/{rounds}: omniwarp bench --sizes {size_arg} --runs {runs} ...", file=sys.stderr)
        cmd = [exe, "bench", "--json", "--sizes", size_arg, "--runs", runs]
        if r == 0:
            cmd += ["--write-workload", work]
        return json.loads(run_checked(cmd, "omniwarp bench"))

    ow = omniwarp_bench(0)
    ow_ms = {(r["width"], r["height"], r["workload"], r["variant"]): r["median_ms"] for r in ow["results"]}
    ow_bytes = {(r["width"], r["height"], r["workload"], r["variant"]): r.get("bytes") for r in ow["results"]}

    machine = dict(
        cpu=cpu_model(),
        cores=os.cpu_count(),
        opencv_threads=cv2.getNumThreads(),
        omniwarp=version,
        omniwarp_backend=ow["backend"],
        adapter=ow.get("adapter"),
        opencv=cv2.__version__,
        numpy=np.__version__,
        python=platform.python_version(),
        runs=runs,
        rounds=rounds,
        loadavg_before=list(load_before),
        loadavg_after=None,
    )
    raw = dict(machine=machine, omniwarp_bench=ow, omniwarp_rounds=[ow], sizes=[])
    interps = (("bilinear", cv2.INTER_LINEAR), ("bicubic", cv2.INTER_CUBIC), ("nearest", cv2.INTER_NEAREST))
    # What OpenCV/NumPy time in every round: (size key, label) -> the function. The data they
    # use is set up once, and the one-off figures (accuracy, fits) are computed once.
    timed = {}
    setups = []

    for w, h in sizes:
        print(f"OpenCV {w}x{h}: setup and accuracy ...", file=sys.stderr)
        d = work / f"{w}x{h}"
        key = f"{w}x{h}"
        lut = np.load(d / "lut.npy")
        if lut.shape != (h, w, 2) or lut.dtype != np.float32:
            raise Failure(f"{d / 'lut.npy'}: expected float32 ({h}, {w}, 2), got {lut.dtype} {lut.shape}")
        mapx = np.ascontiguousarray(lut[..., 0])
        mapy = np.ascontiguousarray(lut[..., 1])
        imgs = {}
        for fmt in FORMATS:
            p = d / f"source_{fmt[:-1]}.png"
            im = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
            if im is None:
                raise Failure(f"{p}: OpenCV could not read it")
            imgs[fmt] = im
        fixed1, fixed2 = cv2.convertMaps(mapx, mapy, cv2.CV_16SC2)
        timed[(key, "convert")] = lambda mapx=mapx, mapy=mapy: cv2.convertMaps(mapx, mapy, cv2.CV_16SC2)
        per = dict(size=[w, h], convert_maps=None, remap={}, accuracy={}, lut={})
        for fmt in FORMATS:
            im = imgs[fmt]
            for iname, iflag in interps:
                if (w, h, "remap", f"{fmt} {iname}") not in ow_ms:
                    continue
                timed[(key, f"{fmt} {iname} float")] = lambda im=im, iflag=iflag, mapx=mapx, mapy=mapy: cv2.remap(
                    im, mapx, mapy, iflag, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
                timed[(key, f"{fmt} {iname} fixed")] = lambda im=im, iflag=iflag, f1=fixed1, f2=fixed2: cv2.remap(
                    im, f1, f2, iflag, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
                if iname == "bilinear":
                    ref = exact_bilinear(np, im, lut)
                    out_f = cv2.remap(im, mapx, mapy, iflag, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
                    out_x = cv2.remap(im, fixed1, fixed2, iflag, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
                    out_png = d / f"omniwarp_{fmt}.png"
                    run_checked(
                        [exe, "remap", "--lut", d / "lut.npy", d / f"source_{fmt[:-1]}.png", "-o", out_png,
                         "--interp", "bilinear", "--border", "constant"],
                        "omniwarp remap",
                    )
                    out_o = cv2.imread(str(out_png), cv2.IMREAD_UNCHANGED)
                    if out_o is None:
                        raise Failure(f"{out_png}: OpenCV could not read omniwarp's output")
                    ef, ex, eo = abs_err(np, out_f, ref), abs_err(np, out_x, ref), abs_err(np, out_o, ref)
                    per["accuracy"][fmt] = dict(opencv_float=ef, opencv_fixed=ex, omniwarp=eo)

        cal = read_calib(d / "calib_results.txt")
        timed[(key, "toolbox lut")] = lambda cal=cal, w=w, h=h: toolbox_lut(np, cal, w, h, SF)
        port = toolbox_lut(np, cal, w, h, SF)
        lut_diff = float(np.max(np.abs(port - lut.astype(np.float64))))
        del port
        kb = fit_kannala_brandt(np, cal)
        p_new = np.array([[w / SF, 0.0, w / 2.0], [0.0, w / SF, h / 2.0], [0.0, 0.0, 1.0]])

        def fisheye_map(kb=kb, p_new=p_new, w=w, h=h):
            return cv2.fisheye.initUndistortRectifyMap(kb["K"], kb["D"], np.eye(3), p_new, (w, h), cv2.CV_32FC1)

        timed[(key, "fisheye map")] = fisheye_map
        fx, fy = fisheye_map()
        # How close the fitted model's view comes to the OCamCalib LUT, inside the source image.
        inside = (lut[..., 0] >= 0) & (lut[..., 0] <= w - 1) & (lut[..., 1] >= 0) & (lut[..., 1] <= h - 1)
        dist = np.hypot(fx.astype(np.float64) - lut[..., 0], fy.astype(np.float64) - lut[..., 1])[inside]
        view_diff = dict(max_px=float(dist.max()), median_px=float(np.median(dist)))
        del fx, fy, dist, inside

        def fisheye_undistort(fisheye_map=fisheye_map, rgba=imgs["rgba8"]):
            m1, m2 = fisheye_map()
            return cv2.remap(rgba, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)

        timed[(key, "fisheye undistort")] = fisheye_undistort
        setups.append((w, h, key, per, lut_diff, kb, view_diff))

    # The timing rounds: omniwarp's bench, then every OpenCV/NumPy timing; each figure is the
    # lowest median over the rounds (on a shared machine the quietest round), on both sides.
    best = {}
    for r in range(rounds):
        if r > 0:
            more = omniwarp_bench(r)
            raw["omniwarp_rounds"].append(more)
            for res in more["results"]:
                k = (res["width"], res["height"], res["workload"], res["variant"])
                if k in ow_ms:
                    ow_ms[k] = min(ow_ms[k], res["median_ms"])
        print(f"round {r + 1}/{rounds}: OpenCV and NumPy ...", file=sys.stderr)
        for k, f in timed.items():
            t = median_ms(runs, f)
            if k not in best or t["median_ms"] < best[k]["median_ms"]:
                best[k] = t

    rows = []  # the table
    for w, h, key, per, lut_diff, kb, view_diff in setups:
        t_convert = best[(key, "convert")]
        per["convert_maps"] = t_convert
        # omniwarp's counterpart: a PreparedLut and its nearest table (the LUT copied, then indexed).
        rows.append((key, "convertMaps 32F -> 16SC2 (maps once); omniwarp: PreparedLut + nearest table",
                     "cv2.convertMaps", t_convert["median_ms"], ow_ms.get((w, h, "prepare", "nearest table")),
                     "", "", (None, ow_bytes.get((w, h, "prepare", "nearest table")))))
        for fmt in FORMATS:
            for iname, _ in interps:
                if (key, f"{fmt} {iname} float") not in best:
                    continue
                t_float = best[(key, f"{fmt} {iname} float")]
                t_fixed = best[(key, f"{fmt} {iname} fixed")]
                o = ow_ms.get((w, h, "remap", f"{fmt} {iname}"))
                per["remap"][f"{fmt} {iname}"] = dict(float_maps=t_float, fixed_maps=t_fixed, omniwarp_ms=o)
                acc_f = acc_x = acc_o = ""
                if fmt in per["accuracy"] and iname == "bilinear":
                    a = per["accuracy"][fmt]
                    ef, ex, eo = a["opencv_float"], a["opencv_fixed"], a["omniwarp"]
                    acc_f = f"{ef['max']} / {fmt_mean(ef['mean'])}"
                    acc_x = f"{ex['max']} / {fmt_mean(ex['mean'])}"
                    acc_o = f"{eo['max']} / {fmt_mean(eo['mean'])}"
                b = ow_bytes.get((w, h, "remap", f"{fmt} {iname}"))
                rows.append((key, f"remap {fmt} {iname}", "cv2.remap float32 maps", t_float["median_ms"], o, acc_f, acc_o, b))
                rows.append((key, f"remap {fmt} {iname}", "cv2.remap 16SC2 maps", t_fixed["median_ms"], o, acc_x, acc_o, b))
                # omniwarp's nearest through its prepared LUT (the index table built once, as
                # the 16SC2 maps are; `prepare nearest table` times the build).
                o_p = ow_ms.get((w, h, "remap", f"{fmt} {iname} prepared"))
                if o_p is not None:
                    b_p = ow_bytes.get((w, h, "remap", f"{fmt} {iname} prepared"))
                    per["remap"][f"{fmt} {iname} prepared"] = dict(float_maps=t_float, fixed_maps=t_fixed, omniwarp_ms=o_p)
                    label = f"remap {fmt} {iname}, omniwarp through its prepared LUT"
                    # Each side's own bytes: OpenCV reads the float maps, omniwarp its table.
                    rows.append((key, label, "cv2.remap float32 maps", t_float["median_ms"], o_p, "", "", (b, b_p)))
                    rows.append((key, label, "cv2.remap 16SC2 maps", t_fixed["median_ms"], o_p, "", "", (b, b_p)))
        o_lut = ow_ms.get((w, h, "lut", "invpol"))
        t_np = best[(key, "toolbox lut")]
        per["lut"]["numpy_toolbox_port"] = dict(time=t_np, max_px_diff_vs_omniwarp=lut_diff)
        rows.append((key, "LUT sf = 4 (invpol)", "NumPy port of the toolbox, f64", t_np["median_ms"], o_lut,
                     f"LUT max diff {lut_diff:.2e} px", "(f32, vs the f64 port)", ow_bytes.get((w, h, "lut", "invpol"))))
        t_fe = best[(key, "fisheye map")]
        per["lut"]["opencv_fisheye"] = dict(
            time=t_fe,
            fit=dict(f=kb["f"], k=kb["k"], rho_max_px=kb["rho_max"], theta_max_deg=kb["theta_max_deg"],
                     resid_max_px=kb["resid_max_px"], resid_rms_px=kb["resid_rms_px"]),
            map_vs_lut=view_diff,
        )
        rows.append((key, "LUT sf = 4 view", "cv2.fisheye.initUndistortRectifyMap (K-B fit; timing only)",
                     t_fe["median_ms"], o_lut,
                     f"K-B fit rms {kb['resid_rms_px']:.2f} px; map vs LUT median {view_diff['median_px']:.2f} px", "",
                     ow_bytes.get((w, h, "lut", "invpol"))))
        t_fu = best[(key, "fisheye undistort")]
        o_fused = ow_ms.get((w, h, "undistort", "fused rgba8 bilinear"))
        per["undistort_rgba8_bilinear"] = dict(opencv_fisheye_map_and_remap=t_fu, omniwarp_fused_ms=o_fused)
        rows.append((key, "undistort rgba8 bilinear, mapping every call (omniwarp: fused kernel)",
                     "cv2.fisheye.initUndistortRectifyMap + cv2.remap (K-B fit; timing only)",
                     t_fu["median_ms"], o_fused, "", "", ow_bytes.get((w, h, "undistort", "fused rgba8 bilinear"))))
        raw["sizes"].append(per)

    machine["loadavg_after"] = list(os.getloadavg())
    machine["bandwidth_gbs"] = ow.get("bandwidth_gbs")
    print_report(machine, rows, raw)
    if args.json:
        Path(args.json).write_text(json.dumps(raw, indent=2) + "\n")
    tmp.cleanup()


def print_report(m, rows, raw):
    print(f"machine: {m['cpu']}, {m['cores']} cores (OpenCV threads: {m['opencv_threads']})")
    print(f"omniwarp: {m['omniwarp']}, backend {m['omniwarp_backend']}, adapter: {m['adapter']}")
    print(f"OpenCV {m['opencv']}, NumPy {m['numpy']}, Python {m['python']}")
    lb, la = m["loadavg_before"], m["loadavg_after"]
    print(f"load average (1 min) before {lb[0]:.2f}, after {la[0]:.2f} (near or above the core count: other processes shared the cores)")
    rounds = m.get("rounds", 1)
    over = f", the lowest over {rounds} alternating rounds" if rounds > 1 else ""
    print(f"median of {m['runs']} runs after one warm-up{over}, same on both sides; omniwarp end to end "
          "(upload, compute, readback), OpenCV/NumPy in memory")
    print("accuracy: max / mean absolute grey-level error against exact f64 bilinear "
          "(floor, floor+1, outside = 0, round half up)")
    print()
    bw = m.get("bandwidth_gbs")
    if bw:
        print(f"memory bandwidth (omniwarp bench, same run): {bw:.1f} GB/s; '% of bw' = the bytes the "
              "workload must move (source read once, LUT read, output written once; omniwarp's count, "
              "used for both sides) per second, as a share of it")
    print("| size | workload | OpenCV / NumPy | OpenCV ms | omniwarp ms | omniwarp / OpenCV | OpenCV % of bw | omniwarp % of bw | OpenCV accuracy | omniwarp accuracy |")
    print("|---|---|---|---:|---:|---:|---:|---:|---|---|")

    def pct(nbytes, ms):
        if not bw or nbytes is None or ms is None or ms <= 0:
            return "-"
        return f"{nbytes / (ms * 1e-3) / 1e9 / bw * 100:.1f}%"

    for size, wl, variant, t_cv, t_ow, a_cv, a_ow, nbytes in rows:
        ow = f"{t_ow:.1f}" if t_ow is not None else "-"
        ratio = f"{t_ow / t_cv:.2f}" if t_ow is not None and t_cv > 0 else "-"
        # One count for both sides, or (OpenCV's, omniwarp's) where they move different bytes.
        b_cv, b_ow = nbytes if isinstance(nbytes, tuple) else (nbytes, nbytes)
        print(f"| {size} | {wl} | {variant} | {t_cv:.1f} | {ow} | {ratio} | {pct(b_cv, t_cv)} | {pct(b_ow, t_ow)} | {a_cv} | {a_ow} |")
    print()
    for s in raw["sizes"]:
        fe = s["lut"]["opencv_fisheye"]
        fit = fe["fit"]
        print(f"{s['size'][0]}x{s['size'][1]}: K-B fit f = {fit['f']:.3f} px, k1..k4 = "
              + ", ".join(f"{k:.6g}" for k in fit["k"])
              + f"; over rho 0..{fit['rho_max_px']:.1f} px (theta up to {fit['theta_max_deg']:.1f} deg): "
              f"radius residual max {fit['resid_max_px']:.3f} px, rms {fit['resid_rms_px']:.3f} px; "
              f"fisheye map vs omniwarp LUT inside the image: median {fe['map_vs_lut']['median_px']:.3f} px, "
              f"max {fe['map_vs_lut']['max_px']:.3f} px")


if __name__ == "__main__":
    bootstrap()
    try:
        main()
    except Failure as e:
        die(str(e))
    except (OSError, ValueError, RuntimeError, ImportError, MemoryError) as e:
        die(f"{type(e).__name__}: {e}")
    except Exception as e:  # OpenCV raises cv2.error
        die(f"{type(e).__name__}: {e}")
