"""Pickling across processes (multiprocessing spawn) and the GIL released while the engine
works."""

import multiprocessing as mp
import os
import pickle
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import omniwarp
from conftest import CALIB_DIR, SAMPLE_CALIB, noise


def _undistort_in_worker(u, img):
    # Runs in a fresh interpreter (spawn): `u` was rebuilt from its pickle there.
    return u(img), u.backend, u.engine, os.getpid()


def test_pickle_holds_text_and_view(small_cam):
    u = omniwarp.Undistorter(
        small_cam, backend="native", view="cylindrical", hfov=140, size=(80, 40), yaw=5.5,
        interp="bicubic", fill=(1, 2, 3),
    )
    blob = pickle.dumps(u)
    # The calibration text and the options, not the engine's state.
    text = (CALIB_DIR / "small_kb4_160x120.yml").read_text()
    assert text.encode() in blob
    assert b"cylindrical" in blob and b"5.5" in blob and b"1,2,3" in blob
    again = pickle.loads(blob)
    img = noise((120, 160, 3), np.uint8)
    assert np.array_equal(again(img), u(img))
    assert again.view_json() == u.view_json()
    assert again.size == u.size and again.backend == "native"


def test_pickle_with_target_camera(small_cam):
    target = omniwarp.Camera.load(CALIB_DIR / "small_basalt_eucm_160x120.json")
    u = omniwarp.Undistorter(small_cam, backend="native", view="camera", view_camera=target)
    img = noise((120, 160), np.uint16)
    assert np.array_equal(pickle.loads(pickle.dumps(u))(img), u(img))


def test_pickle_across_processes_spawn(cam, small_cam):
    ctx = mp.get_context("spawn")
    jobs = [
        (omniwarp.Undistorter(small_cam, backend="native", hfov=100, size=(96, 64)), np.uint8),
        (omniwarp.Undistorter(cam, backend="auto", view="equirect", size=(256, 128)), np.float32),
    ]
    with ctx.Pool(2) as pool:
        for u, dtype in jobs:
            img = noise((u.camera.height, u.camera.width, 3), dtype, seed=2)
            out, backend, engine, pid = pool.apply(_undistort_in_worker, (u, img))
            assert pid != os.getpid()
            assert backend == u.backend
            if engine == u.engine:
                assert np.array_equal(out, u(img))
            else:  # `auto` resolved on the worker to another engine: the same contract
                assert np.abs(out.astype(np.float64) - u(img)).mean() < 0.01


_GIL_SCRIPT = textwrap.dedent(
    """
    import sys, threading, time
    import numpy as np
    import omniwarp
    cam = omniwarp.Camera.load(sys.argv[1])
    # A bicubic cylinder of the full image, on one core with backend `cpu`.
    u = omniwarp.Undistorter(cam, backend=sys.argv[2], view="cylindrical", hfov=160,
                             size=(int(sys.argv[3]), int(sys.argv[3]) // 2), interp="bicubic")
    img = np.random.default_rng(0).integers(0, 255, (1600, 1600, 3), dtype=np.uint8)
    u(img)
    n = 8

    def work(k):
        for _ in range(k):
            u(img)

    def one():
        t = time.perf_counter(); work(n); return time.perf_counter() - t

    def two():
        ts = [threading.Thread(target=work, args=(n // 2,)) for _ in range(2)]
        t = time.perf_counter()
        for x in ts: x.start()
        for x in ts: x.join()
        return time.perf_counter() - t

    # Best of 3, the two interleaved so that a change of the machine's load hits both.
    t1 = t2 = float("inf")
    for _ in range(3):
        t1 = min(t1, one())
        t2 = min(t2, two())
    print(t1, t2)
    """
)


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs 2 cores")
def test_two_threads_faster_than_one():
    """With a single-threaded engine (the f64 reference, `cpu`: no rayon), two Python threads
    undistorting finish the same work faster than one: the GIL is released while the engine
    works. (Not the native engine with RAYON_NUM_THREADS=1: both threads' calls would queue on
    rayon's one worker, whatever the GIL.)"""
    env = dict(os.environ)
    r = subprocess.run(
        [sys.executable, "-c", _GIL_SCRIPT, str(SAMPLE_CALIB), "cpu", "800"],
        env=env, capture_output=True, text=True, timeout=600,
    )
    assert r.returncode == 0, r.stderr
    t1, t2 = map(float, r.stdout.split())
    print(f"one thread {t1:.3f} s, two threads {t2:.3f} s, speed-up {t1 / t2:.2f}")
    # The same 8 calls: serially (the sum of single-thread times) and split over 2 threads.
    assert t2 < 0.85 * t1, f"one thread {t1:.3f} s, two threads {t2:.3f} s"


def test_python_runs_while_the_engine_works(cam):
    """A Python thread makes progress during one long engine call (it could not if the call
    held the GIL)."""
    u = omniwarp.Undistorter(cam, backend="cpu", view="cylindrical", hfov=160, size=(1600, 800),
                             interp="bicubic")
    img = noise((1600, 1600, 3), np.uint8)
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    start = time.perf_counter()
    t.start()
    time.sleep(0.01)
    c0 = len(ticks)
    call = time.perf_counter()
    u(img)
    end = time.perf_counter()
    done.set()
    t.join()
    during = [x for x in ticks if call < x < end]
    assert end - call > 0.05, "the call is too short to tell"
    # One tick per ~1 ms while the call runs; with the GIL held there would be ~none.
    assert len(during) >= 0.2 * (end - call) / 0.001, (len(during), end - call, c0, start)
