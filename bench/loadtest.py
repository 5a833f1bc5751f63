#!/usr/bin/env python3
"""Load test of `omniwarp serve` over loopback (Python standard library only).

Starts the binary on a free loopback port with a temporary calibration directory, PUTs the
bundled sample camera, then sends a bounded number of undistort requests (the bundled
1600x1600 JPEG) at a fixed concurrency, each client thread on its own keep-alive connection.
Stops at --requests or --max-seconds, whichever comes first. Reports throughput, latency
percentiles, answers by status, the server's peak resident memory (VmHWM) and whether it is
still healthy at the end.

    python3 bench/loadtest.py                      # 2000 requests, concurrency 16
    python3 bench/loadtest.py --overload           # tiny queue, concurrency 32: shows 503s

Never talks to anything but 127.0.0.1. Exit status 1 when the server crashed, answered a
5xx other than 503, or (outside --overload) any error at all.
"""

import argparse
import http.client
import json
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent


def vm_hwm_kib(pid):
    try:
        for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except OSError:
        pass
    return None


def percentile(sorted_values, p):
    if not sorted_values:
        return float("nan")
    k = (len(sorted_values) - 1) * p / 100.0
    lo, hi = int(k), min(int(k) + 1, len(sorted_values) - 1)
    return sorted_values[lo] + (sorted_values[hi] - sorted_values[lo]) * (k - lo)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(ROOT / "target/release/omniwarp"), help="the omniwarp binary")
    ap.add_argument("--requests", type=int, default=2000, help="requests to send (at most)")
    ap.add_argument("--concurrency", type=int, default=16)
    ap.add_argument("--max-seconds", type=float, default=300.0, help="stop sending after this long")
    ap.add_argument("--query", default="size=640x480&format=jpeg", help="the undistort query")
    ap.add_argument("--image", default=str(ROOT / "assets/matsuren_0/image.jpg"))
    ap.add_argument("--calib", default=str(ROOT / "assets/matsuren_0/calib_results.txt"))
    ap.add_argument("--backend", default="auto")
    ap.add_argument("--workers", type=int, default=None, help="server --workers (default: its own)")
    ap.add_argument("--queue", type=int, default=None, help="server --queue (default: its own)")
    ap.add_argument("--overload", action="store_true",
                    help="server with --workers 1 --queue 2 and concurrency 32 (unless given): 503s expected")
    ap.add_argument("--json", help="also write the summary here")
    a = ap.parse_args()
    if a.overload:
        a.workers = a.workers or 1
        a.queue = 2 if a.queue is None else a.queue
        if a.concurrency == 16:
            a.concurrency = 32

    image = pathlib.Path(a.image).read_bytes()
    ctype = "image/jpeg" if a.image.lower().endswith((".jpg", ".jpeg")) else "image/png"
    calib = pathlib.Path(a.calib).read_text()
    tmp = tempfile.mkdtemp(prefix="omniwarp-loadtest-")
    cmd = [a.bin, "serve", "--addr", "127.0.0.1:0", "--calib-dir", tmp, "--backend", a.backend,
           "--log-level", "warn"]
    if a.workers:
        cmd += ["--workers", str(a.workers)]
    if a.queue is not None:
        cmd += ["--queue", str(a.queue)]
    server = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    try:
        line = server.stdout.readline().strip()
        if not line.startswith("listening on http://"):
            sys.exit(f"server did not start: {line!r}")
        host, port = line.removeprefix("listening on http://").rsplit(":", 1)
        assert host == "127.0.0.1", host
        port = int(port)

        def conn():
            return http.client.HTTPConnection("127.0.0.1", port, timeout=120)

        c = conn()
        c.request("PUT", "/v1/cameras/sample", body=calib, headers={"Content-Type": "text/plain"})
        r = c.getresponse()
        r.read()
        if r.status not in (200, 201):
            sys.exit(f"PUT camera: {r.status}")
        c.request("GET", "/readyz")
        r = c.getresponse()
        ready = json.loads(r.read())
        c.close()

        path = f"/v1/cameras/sample/undistort?{a.query}"
        lock = threading.Lock()
        sent = [0]
        results = []  # (status, seconds, retry_after)
        deadline = time.monotonic() + a.max_seconds

        def client():
            h = conn()
            while True:
                with lock:
                    if sent[0] >= a.requests or time.monotonic() > deadline:
                        break
                    sent[0] += 1
                t0 = time.monotonic()
                try:
                    h.request("POST", path, body=image, headers={"Content-Type": ctype})
                    resp = h.getresponse()
                    resp.read()
                    status, retry = resp.status, resp.getheader("Retry-After")
                    if resp.getheader("Connection", "").lower() == "close":
                        h.close()
                        h = conn()
                except (OSError, http.client.HTTPException) as e:
                    status, retry = f"conn:{type(e).__name__}", None
                    h.close()
                    h = conn()
                dt = time.monotonic() - t0
                with lock:
                    results.append((status, dt, retry))
            h.close()

        load_before = os.getloadavg()[0]
        start = time.monotonic()
        threads = [threading.Thread(target=client) for _ in range(a.concurrency)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        wall = time.monotonic() - start
        load_after = os.getloadavg()[0]

        hwm = vm_hwm_kib(server.pid)
        alive = server.poll() is None
        healthy = False
        if alive:
            try:
                c = conn()
                c.request("GET", "/healthz")
                healthy = c.getresponse().status == 200
                c.close()
            except OSError:
                healthy = False

        by_status = {}
        for s, _, _ in results:
            by_status[str(s)] = by_status.get(str(s), 0) + 1
        ok = sorted(dt for s, dt, _ in results if s == 200)
        allv = sorted(dt for _, dt, _ in results)
        n503 = by_status.get("503", 0)
        retry_ok = all(r is not None for s, _, r in results if s == 503)
        errors = len(results) - len(ok)
        summary = {
            "backend": ready.get("backend"),
            "query": a.query,
            "image_bytes": len(image),
            "requests": len(results),
            "concurrency": a.concurrency,
            "workers": a.workers,
            "queue": a.queue,
            "wall_s": round(wall, 3),
            "throughput_rps": round(len(results) / wall, 2) if wall > 0 else None,
            "ok_rps": round(len(ok) / wall, 2) if wall > 0 else None,
            "by_status": by_status,
            "errors": errors,
            "p50_ms_ok": round(percentile(ok, 50) * 1000, 1),
            "p99_ms_ok": round(percentile(ok, 99) * 1000, 1),
            "p50_ms_all": round(percentile(allv, 50) * 1000, 1),
            "p99_ms_all": round(percentile(allv, 99) * 1000, 1),
            "max_ms_all": round(allv[-1] * 1000, 1) if allv else None,
            "mean_ms_ok": round(statistics.fmean(ok) * 1000, 1) if ok else None,
            "server_peak_rss_mib": round(hwm / 1024, 1) if hwm else None,
            "cpus": os.cpu_count(),
            "load_1min_before_after": [round(load_before, 2), round(load_after, 2)],
            "server_alive": alive,
            "server_healthy_after": healthy,
            "every_503_has_retry_after": retry_ok,
        }
        print(json.dumps(summary, indent=2))
        if a.json:
            pathlib.Path(a.json).write_text(json.dumps(summary, indent=2) + "\n")
        bad_5xx = sum(v for k, v in by_status.items() if k.startswith("5") and k != "503")
        conn_errors = sum(v for k, v in by_status.items() if k.startswith("conn"))
        failed = not healthy or bad_5xx or conn_errors or not retry_ok
        if not a.overload and errors:
            failed = True
        if a.overload and n503 == 0:
            print("note: no 503 seen; raise --concurrency or lower --queue", file=sys.stderr)
        return 1 if failed else 0
    finally:
        if server.poll() is None:
            server.terminate()
            try:
                server.wait(timeout=30)
            except subprocess.TimeoutExpired:
                server.kill()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
