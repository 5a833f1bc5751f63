#!/usr/bin/env python3
"""The service as a fleet: HAProxy and 3 replicas of `omniwarp serve` on loopback, sharing one
calibration directory, under load (Python standard library only; installs nothing).

Starts HAProxy with deploy/fleet/haproxy.cfg (its addresses from the environment) and three
replicas of the binary, then runs the scenarios and prints one JSON summary, also written under
bench/results/:

  steady           concurrency 16, the bundled 1600x1600 JPEG in, 640x480 JPEG out
                   -> {requests, rps, p50_ms, p99_ms, errors}
  rolling_restart  each replica in turn: SIGTERM, wait until it exits, start it again, wait
                   until HAProxy sees it up; under load -> {requests, failed}
  kill9            kill -9 of one replica under load, then start it again and wait until it
                   answers requests through HAProxy -> {requests, failed, in_flight} (in_flight:
                   the requests that replica was serving when it was killed, read from its
                   /metrics just before)
  puts             camera PUTs and DELETEs through HAProxy under load, each acknowledged one
                   read back from every replica directly at once (stale: a replica served other
                   bytes), and every camera checked on every replica after a kill -9 of each
                   replica in turn (lost: an acknowledged camera missing or different)
                   -> {acknowledged, lost, stale}
  overload         concurrency far above the fleet's slots (3 x (workers + queue))
                   -> {requests, rejected_503 (with Retry-After), crashed, peak_rss_mb (per
                   replica, VmHWM)}

    python3 bench/fleet.py                 # the full run (several minutes)
    python3 bench/fleet.py --quick         # every scenario, smaller (under 3 minutes, 2 cores)
    python3 bench/fleet.py --quick --scenarios rolling_restart,puts --bin target/debug/omniwarp

Loopback only; every load is bounded in requests and seconds. Exit status 1 when a goal is
missed: a failed request in the rolling restart, kill9 failures above its in-flight count or
the fleet not back to full capacity, a lost or stale camera, a crashed replica, a 503 without
Retry-After, or any error in the steady load.
"""

import argparse
import csv
import http.client
import io
import json
import os
import pathlib
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
SCENARIOS = ["steady", "rolling_restart", "kill9", "puts", "overload"]
REPLICAS = ["r1", "r2", "r3"]


def log(msg):
    print(f"[fleet {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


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
        return None
    k = (len(sorted_values) - 1) * p / 100.0
    lo, hi = int(k), min(int(k) + 1, len(sorted_values) - 1)
    return sorted_values[lo] + (sorted_values[hi] - sorted_values[lo]) * (k - lo)


def request(port, method, path, body=None, headers=None, timeout=60):
    """One request on its own connection: (status, headers dict lower-case, body) or raises."""
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        c.request(method, path, body=body, headers=headers or {})
        r = c.getresponse()
        data = r.read()
        return r.status, {k.lower(): v for k, v in r.getheaders()}, data
    finally:
        c.close()


class Replica:
    def __init__(self, fleet, name, port):
        self.fleet, self.name, self.port = fleet, name, port
        self.proc = None
        self.log = open(fleet.tmp / f"{name}.log", "ab")
        # r2 is the one kill9 kills: it logs every request's start and end (debug), from
        # which kill9 counts what it had in flight when it died.
        self.log_level = "debug" if name == "r2" else "warn"
        self.log_offset = 0

    def start(self):
        cmd = [self.fleet.a.bin, "serve", "--addr", f"127.0.0.1:{self.port}",
               "--calib-dir", str(self.fleet.calib_dir), "--backend", self.fleet.a.backend,
               "--workers", str(self.fleet.a.workers), "--queue", str(self.fleet.a.queue),
               "--drain-ms", str(self.fleet.a.drain_ms), "--log-level", self.log_level]
        # A restart may find the port's previous listener still closing: retry the bind.
        for attempt in range(50):
            self.log.flush()
            self.log_offset = pathlib.Path(self.log.name).stat().st_size
            self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self.log)
            line = self.proc.stdout.readline().decode().strip()
            if line.startswith("listening on http://"):
                break
            self.proc.wait()
            time.sleep(0.1)
        else:
            raise RuntimeError(f"{self.name} did not start: {line!r} (see {self.log.name})")
        self.wait_ready()

    def wait_ready(self, within=60):
        deadline = time.monotonic() + within
        while time.monotonic() < deadline:
            try:
                if request(self.port, "GET", "/readyz", timeout=5)[0] == 200:
                    return
            except OSError:
                pass
            time.sleep(0.05)
        raise RuntimeError(f"{self.name}: /readyz not 200 within {within} s")

    def alive(self):
        return self.proc is not None and self.proc.poll() is None

    def metric(self, name):
        _, _, body = request(self.port, "GET", "/metrics", timeout=10)
        for line in body.decode().splitlines():
            if line.startswith(name + " ") or line.startswith(name + "{"):
                return float(line.rsplit(" ", 1)[1])
        return None

    def terminate(self, within=120):
        """SIGTERM, then wait until the process exits: its exit status."""
        self.proc.send_signal(signal.SIGTERM)
        return self.proc.wait(timeout=within)

    def kill9(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()

    def unfinished_requests(self):
        """The requests this process's log (since its start) shows started and not finished
        (needs --log-level debug: tower-http's `started`/`finished processing request`)."""
        with open(self.log.name, "rb") as f:
            f.seek(self.log_offset)
            text = f.read().decode(errors="replace")
        started, finished = set(), set()
        for line in text.splitlines():
            m = re.search(r"request\{id=(\S+) ", line)
            if not m:
                continue
            if "started processing request" in line:
                started.add(m.group(1))
            elif "finished processing request" in line or "response failed" in line:
                finished.add(m.group(1))
        return len(started - finished)


class Fleet:
    def __init__(self, a):
        self.a = a
        self.tmp = pathlib.Path(tempfile.mkdtemp(prefix="omniwarp-fleet-"))
        self.calib_dir = self.tmp / "cameras"
        self.calib_dir.mkdir()
        self.sock = str(self.tmp / "haproxy.sock")
        self.lb_port = free_port()
        self.replicas = {n: Replica(self, n, free_port()) for n in REPLICAS}
        self.haproxy = None

    def start(self):
        for r in self.replicas.values():
            r.start()
        env = dict(os.environ, OMNIWARP_LB=f"127.0.0.1:{self.lb_port}",
                   OMNIWARP_HAPROXY_SOCK=self.sock,
                   **{f"OMNIWARP_{n.upper()}": f"127.0.0.1:{r.port}" for n, r in self.replicas.items()})
        self.haproxy_log = open(self.tmp / "haproxy.log", "ab")
        self.haproxy = subprocess.Popen([self.a.haproxy, "-db", "-f", self.a.config], env=env,
                                        stdout=self.haproxy_log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if self.haproxy.poll() is not None:
                raise RuntimeError(f"haproxy exited {self.haproxy.returncode}: "
                                   f"{(self.tmp / 'haproxy.log').read_text()[-2000:]}")
            try:
                if all(s == "UP" for s in self.status().values()):
                    return
            except OSError:
                pass
            time.sleep(0.05)
        raise RuntimeError("haproxy did not see every replica up within 30 s")

    def status(self, field="status"):
        """HAProxy's view of each replica (`status`: UP, DOWN, ...; `scur`: the requests it has
        on that replica now, one connection each), from its stats socket."""
        with socket.socket(socket.AF_UNIX) as s:
            s.settimeout(5)
            s.connect(self.sock)
            s.sendall(b"show stat\n")
            data = b""
            while chunk := s.recv(65536):
                data += chunk
        text = data.decode().lstrip("# ")
        out = {}
        for row in csv.DictReader(io.StringIO(text)):
            if row.get("pxname") == "replicas" and row.get("svname") in self.replicas:
                out[row["svname"]] = row[field].split(" ")[0]
        return out

    def wait_status(self, name, want, within=30):
        deadline = time.monotonic() + within
        while time.monotonic() < deadline:
            if self.status().get(name) == want:
                return
            time.sleep(0.05)
        raise RuntimeError(f"haproxy: {name} not {want} within {within} s")

    def restart(self, name):
        r = self.replicas[name]
        r.start()
        self.wait_status(name, "UP")

    def stop(self):
        for r in self.replicas.values():
            if r.alive():
                r.proc.kill()
                r.proc.wait()
        if self.haproxy and self.haproxy.poll() is None:
            self.haproxy.terminate()
            try:
                self.haproxy.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.haproxy.kill()
        if not self.a.keep:
            shutil.rmtree(self.tmp, ignore_errors=True)


class Load:
    """`concurrency` client threads sending POST /undistort through HAProxy, each on its own
    keep-alive connection, until stop() or `max_requests` or `max_seconds`."""

    def __init__(self, port, path, body, ctype, concurrency, max_requests, max_seconds):
        self.port, self.path, self.body, self.ctype = port, path, body, ctype
        self.max_requests, self.deadline = max_requests, time.monotonic() + max_seconds
        self.lock = threading.Lock()
        self.sent = 0
        self.results = []  # (start, end, status or "conn:Error", replica, retry_after)
        self.stopping = threading.Event()
        self.threads = [threading.Thread(target=self.client, daemon=True) for _ in range(concurrency)]

    def conn(self):
        return http.client.HTTPConnection("127.0.0.1", self.port, timeout=120)

    def client(self):
        h = self.conn()
        while not self.stopping.is_set():
            with self.lock:
                if self.sent >= self.max_requests or time.monotonic() > self.deadline:
                    break
                self.sent += 1
            t0 = time.monotonic()
            replica = retry = None
            try:
                h.request("POST", self.path, body=self.body, headers={"Content-Type": self.ctype})
                resp = h.getresponse()
                resp.read()
                status = resp.status
                replica = resp.getheader("X-Omniwarp-Replica")
                retry = resp.getheader("Retry-After")
                if (resp.getheader("Connection") or "").lower() == "close":
                    h.close()
                    h = self.conn()
            except (OSError, http.client.HTTPException) as e:
                status = f"conn:{type(e).__name__}"
                h.close()
                h = self.conn()
            with self.lock:
                self.results.append((t0, time.monotonic(), status, replica, retry))
        h.close()

    def start(self):
        self.t0 = time.monotonic()
        for t in self.threads:
            t.start()
        return self

    def stop(self):
        self.stopping.set()
        return self.join()

    def join(self):
        for t in self.threads:
            t.join()
        self.wall = time.monotonic() - self.t0
        return self

    def count(self):
        with self.lock:
            return len(self.results)

    def failures(self):
        return [r for r in self.results if r[2] != 200]


def by_status(results):
    out = {}
    for r in results:
        out[str(r[2])] = out.get(str(r[2]), 0) + 1
    return out


def wait_requests(load, n, within):
    deadline = time.monotonic() + within
    start = load.count()
    while load.count() < start + n and time.monotonic() < deadline:
        time.sleep(0.05)


class Bench:
    def __init__(self, a, fleet):
        self.a, self.fleet = a, fleet
        self.image = pathlib.Path(a.image).read_bytes()
        self.ctype = "image/png" if a.image.lower().endswith(".png") else "image/jpeg"
        self.calib = pathlib.Path(a.calib).read_text()
        self.path = f"/v1/cameras/sample/undistort?{a.query}"
        self.goals_missed = []

    def load(self, concurrency, seconds, max_requests=10**9):
        return Load(self.fleet.lb_port, self.path, self.image, self.ctype, concurrency,
                    max_requests, seconds).start()

    def setup(self):
        st, _, body = request(self.fleet.lb_port, "PUT", "/v1/cameras/sample", self.calib,
                              {"Content-Type": "text/plain"})
        if st not in (200, 201):
            raise RuntimeError(f"PUT sample camera: {st} {body[:200]!r}")

    def miss(self, what):
        log(f"GOAL MISSED: {what}")
        self.goals_missed.append(what)

    def steady(self):
        q = self.a.quick
        load = self.load(16, 10 if q else 60, 400 if q else 100000).join()
        ok = sorted(e - s for s, e, st, _, _ in load.results if st == 200)
        errors = len(load.results) - len(ok)
        if errors:
            self.miss(f"steady: {errors} errors {by_status(load.failures())}")
        log(f"steady: {len(load.results)} requests in {load.wall:.1f} s, by status "
            f"{by_status(load.results)}, by replica "
            f"{ {r: sum(1 for x in load.results if x[3] == r) for r in REPLICAS} }")
        return {
            "requests": len(load.results),
            "rps": round(len(load.results) / load.wall, 2),
            "p50_ms": round(percentile(ok, 50) * 1000, 1) if ok else None,
            "p99_ms": round(percentile(ok, 99) * 1000, 1) if ok else None,
            "errors": errors,
        }

    def rolling_restart(self):
        load = self.load(self.a.concurrency, 600)
        wait_requests(load, 10, 30)
        for name in REPLICAS:
            r = self.fleet.replicas[name]
            t0 = time.monotonic()
            code = r.terminate()
            t1 = time.monotonic()
            self.fleet.restart(name)
            log(f"rolling_restart: {name} exited {code} {t1 - t0:.2f} s after SIGTERM, back up "
                f"{time.monotonic() - t1:.2f} s later; {load.count()} requests so far")
            if code != 0:
                self.miss(f"rolling_restart: {name} exited {code}")
            wait_requests(load, 5, 30)
        wait_requests(load, 10, 30)
        load.stop()
        failed = load.failures()
        if failed:
            self.miss(f"rolling_restart: {len(failed)} failed {by_status(failed)}")
        return {"requests": len(load.results), "failed": len(failed)}

    def kill9(self):
        load = self.load(self.a.concurrency, 600)
        wait_requests(load, 20, 30)
        victim = self.fleet.replicas["r2"]
        # The requests it has now: HAProxy's open requests on it (one connection each: sent,
        # being sent or being answered), and at least what the replica itself counts (less
        # the /metrics request).
        own = max(0, int(victim.metric("omniwarp_http_requests_in_flight") or 0) - 1)
        before = int(self.fleet.status("scur").get("r2", 0))
        t_kill = time.monotonic()
        victim.kill9()
        # What it had in flight when it died: its own log's requests started and not finished
        # (those it had begun to read), and at least HAProxy's count just before the kill.
        logged = victim.unfinished_requests()
        in_flight = max(before, logged, own)
        log(f"kill9: r2 killed with {in_flight} request(s) in flight (its log: {logged} "
            f"started and not finished; just before the kill HAProxy had {before} on it, the "
            f"replica counted {own})")
        wait_requests(load, 10, 30)
        self.fleet.restart("r2")
        t_back = time.monotonic()
        # Back to full capacity: r2 answers requests through HAProxy again.
        deadline = time.monotonic() + 30
        served = 0
        while time.monotonic() < deadline:
            with load.lock:
                served = sum(1 for s, _, _, rep, _ in load.results if rep == "r2" and s > t_back)
            if served >= 5:
                break
            time.sleep(0.05)
        wait_requests(load, 10, 30)
        load.stop()
        failed = load.failures()
        status = self.fleet.status()
        log(f"kill9: failures {by_status(failed)} (all within "
            f"{max((s for s, *_ in failed), default=t_kill) - t_kill:.2f} s of the kill), r2 served "
            f"{served} request(s) after its restart, haproxy {status}")
        if len(failed) > in_flight:
            self.miss(f"kill9: {len(failed)} failed > {in_flight} in flight")
        if served < 5 or any(v != "UP" for v in status.values()):
            self.miss(f"kill9: not back to full capacity (r2 served {served}, {status})")
        return {"requests": len(load.results), "failed": len(failed), "in_flight": in_flight}

    def puts(self):
        q = self.a.quick
        n_ops = 60 if q else 400
        ids = [f"fleet{i}" for i in range(4 if q else 8)]
        load = self.load(max(2, self.a.concurrency // 2), 600)
        wait_requests(load, 5, 30)
        lb = self.fleet.lb_port
        expected = {}  # id -> bytes (acknowledged PUT), None (acknowledged DELETE / never put)
        unknown = set()  # ids whose last write was not acknowledged
        acknowledged = stale = lost = 0
        unacknowledged = 0
        kill_every = n_ops // len(REPLICAS) + 1
        kills = 0
        lines = self.calib.split("\n")

        def mismatches(cid):
            """The live replicas that do not serve camera `cid` as last acknowledged (its
            bytes, or 404 after a DELETE): (name, status) each."""
            want = expected[cid]
            out = []
            for name, r in self.fleet.replicas.items():
                if not r.alive():
                    continue
                st, _, body = request(r.port, "GET", f"/v1/cameras/{cid}",
                                      headers={"Accept": "text/plain"})
                if (st != 404) if want is None else (st != 200 or body != want):
                    out.append((name, st))
            return out

        def check_all(when):
            nonlocal lost
            for cid in ids:
                if cid in unknown or cid not in expected:
                    continue
                for name, st in mismatches(cid):
                    lost += 1
                    log(f"puts: LOST {cid} on {name} {when}: {st}")

        for i in range(n_ops):
            cid = ids[i % len(ids)]
            if i % 7 == 6 and expected.get(cid):
                st = None
                try:
                    st, _, _ = request(lb, "DELETE", f"/v1/cameras/{cid}")
                except OSError as e:
                    log(f"puts: DELETE {cid}: {e}")
                if st == 204:
                    acknowledged += 1
                    expected[cid] = None
                    unknown.discard(cid)
                else:
                    unacknowledged += 1
                    unknown.add(cid)
            else:
                # A distinct file each time: the first comment line carries the op number.
                text = "\n".join([lines[0] + f" (fleet op {i})"] + lines[1:]).encode()
                st = None
                try:
                    st, _, _ = request(lb, "PUT", f"/v1/cameras/{cid}", text,
                                       {"Content-Type": "text/plain"})
                except OSError as e:
                    log(f"puts: PUT {cid}: {e}")
                if st in (200, 201):
                    acknowledged += 1
                    expected[cid] = text
                    unknown.discard(cid)
                else:
                    unacknowledged += 1
                    unknown.add(cid)
                    continue
            if cid in unknown:
                continue
            # Every replica's next request serves what was acknowledged.
            for name, st in mismatches(cid):
                stale += 1
                log(f"puts: STALE {cid} on {name} after op {i}: {st}")
            if i % kill_every == kill_every // 2 and kills < len(REPLICAS):
                name = REPLICAS[kills]
                kills += 1
                self.fleet.replicas[name].kill9()
                log(f"puts: {name} killed (-9) after op {i}")
                check_all(f"with {name} dead")  # the others still serve everything
                self.fleet.restart(name)
                check_all(f"after {name} restarted")
        check_all("at the end")
        load.stop()
        log(f"puts: {acknowledged} acknowledged, {unacknowledged} not acknowledged, {kills} "
            f"kill(s); undistort load {len(load.results)} requests, {by_status(load.results)}")
        if lost or stale:
            self.miss(f"puts: lost {lost}, stale {stale}")
        return {"acknowledged": acknowledged, "lost": lost, "stale": stale}

    def overload(self):
        q = self.a.quick
        conc = 96 if q else 192
        slots = 3 * (self.a.workers + self.a.queue)
        load = self.load(conc, 10 if q else 30, 1500 if q else 20000)
        load.join()
        crashed = [n for n, r in self.fleet.replicas.items() if not r.alive()]
        rss = {n: round((vm_hwm_kib(r.proc.pid) or 0) / 1024, 1)
               for n, r in self.fleet.replicas.items() if r.alive()}
        r503 = [x for x in load.results if x[2] == 503]
        no_retry = sum(1 for x in r503 if x[4] is None)
        others = {k: v for k, v in by_status(load.results).items() if k not in ("200", "503")}
        log(f"overload: concurrency {conc} against {slots} slots: {by_status(load.results)}, "
            f"{no_retry} 503(s) without Retry-After, crashed {crashed}, peak RSS {rss} MiB")
        if crashed:
            self.miss(f"overload: crashed {crashed}")
        if no_retry:
            self.miss(f"overload: {no_retry} 503s without Retry-After")
        if others:
            self.miss(f"overload: other answers {others}")
        if not r503:
            self.miss("overload: no 503 at all (not overloaded)")
        return {"requests": len(load.results), "rejected_503": len(r503) - no_retry,
                "crashed": len(crashed), "peak_rss_mb": rss}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(ROOT / "target/release/omniwarp"), help="the omniwarp binary")
    ap.add_argument("--haproxy", default=shutil.which("haproxy") or "haproxy")
    ap.add_argument("--config", default=str(ROOT / "deploy/fleet/haproxy.cfg"))
    ap.add_argument("--quick", action="store_true", help="every scenario at a smaller scale")
    ap.add_argument("--scenarios", default=",".join(SCENARIOS),
                    help=f"comma-separated, of {','.join(SCENARIOS)}")
    ap.add_argument("--backend", default="native", help="the replicas' --backend")
    ap.add_argument("--workers", type=int, default=2, help="each replica's --workers")
    ap.add_argument("--queue", type=int, default=16, help="each replica's --queue")
    ap.add_argument("--drain-ms", type=int, default=1000, help="each replica's --drain-ms")
    ap.add_argument("--concurrency", type=int, default=None,
                    help="load during rolling_restart/kill9 (puts: half) (default 16, --quick 8)")
    ap.add_argument("--query", default="size=640x480&format=jpeg", help="the undistort query")
    ap.add_argument("--image", default=str(ROOT / "assets/matsuren_0/image.jpg"))
    ap.add_argument("--calib", default=str(ROOT / "assets/matsuren_0/calib_results.txt"))
    ap.add_argument("--json", help="where to write the summary (default bench/results/fleet[_quick].json)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary directory (logs)")
    a = ap.parse_args()
    a.concurrency = a.concurrency or (8 if a.quick else 16)
    wanted = [s for s in a.scenarios.split(",") if s]
    unknown = [s for s in wanted if s not in SCENARIOS]
    if unknown:
        sys.exit(f"unknown scenario(s) {unknown}: expected some of {SCENARIOS}")
    if not shutil.which(a.haproxy):
        sys.exit(f"haproxy not found ({a.haproxy}): apt-get install haproxy")
    if not os.access(a.bin, os.X_OK):
        sys.exit(f"{a.bin}: not an executable (cargo build --release -p omniwarp-cli)")

    fleet = Fleet(a)
    summary = {}
    t0 = time.monotonic()
    try:
        fleet.start()
        log(f"haproxy on 127.0.0.1:{fleet.lb_port}, replicas "
            f"{ {n: r.port for n, r in fleet.replicas.items()} }, calib dir {fleet.calib_dir}")
        bench = Bench(a, fleet)
        bench.setup()
        for s in SCENARIOS:
            if s in wanted:
                t = time.monotonic()
                summary[s] = getattr(bench, s)()
                log(f"{s}: {json.dumps(summary[s])} ({time.monotonic() - t:.1f} s)")
    finally:
        fleet.stop()
    log(f"done in {time.monotonic() - t0:.1f} s on {os.cpu_count()} CPU(s), load "
        f"{os.getloadavg()[0]:.2f}")
    out = pathlib.Path(a.json) if a.json else ROOT / "bench/results" / (
        "fleet_quick.json" if a.quick else "fleet.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(summary, indent=2)
    out.write_text(text + "\n")
    print(text)
    if bench.goals_missed:
        log(f"{len(bench.goals_missed)} goal(s) missed: {bench.goals_missed}")
        sys.exit(1)


if __name__ == "__main__":
    main()
