//! Prometheus metrics in the text exposition format, kept by hand (a few counters and
//! histograms do not need a metrics crate).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Upper bounds (seconds) of the latency histogram buckets: 1 ms to 30 s.
const LATENCY_BUCKETS: [f64; 14] = [
    0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0,
];

#[derive(Debug, Clone, Default)]
struct Histogram {
    /// Count per bucket (not cumulative; summed when written).
    counts: [u64; LATENCY_BUCKETS.len()],
    count: u64,
    sum: f64,
}

impl Histogram {
    fn observe(&mut self, v: f64) {
        if let Some(i) = LATENCY_BUCKETS.iter().position(|&b| v <= b) {
            self.counts[i] += 1;
        }
        self.count += 1;
        self.sum += v;
    }

    fn write(&self, out: &mut String, name: &str, labels: &str) {
        let mut cumulative = 0;
        for (b, c) in LATENCY_BUCKETS.iter().zip(self.counts) {
            cumulative += c;
            let _ = writeln!(out, "{name}_bucket{{{labels},le=\"{b}\"}} {cumulative}");
        }
        let _ = writeln!(out, "{name}_bucket{{{labels},le=\"+Inf\"}} {}", self.count);
        let _ = writeln!(out, "{name}_sum{{{labels}}} {}", self.sum);
        let _ = writeln!(out, "{name}_count{{{labels}}} {}", self.count);
    }
}

#[derive(Debug, Default)]
struct Http {
    /// (route, method, status) -> count; routes are the route table's and methods come from
    /// [`method_label`], so the map is bounded.
    requests: BTreeMap<(String, &'static str, u16), u64>,
    /// route -> latency.
    latency: BTreeMap<String, Histogram>,
}

/// Everything `/metrics` reports that is not read live from the queue and the cache.
#[derive(Debug, Default)]
pub struct Metrics {
    http: Mutex<Http>,
    /// op ("lut", "remap") -> backend time.
    backend: Mutex<BTreeMap<&'static str, Histogram>>,
    /// Requests being served now.
    pub in_flight: AtomicU64,
}

/// Live values read when `/metrics` is rendered.
#[derive(Debug, Default)]
pub struct Gauges {
    /// Jobs waiting for a worker.
    pub queue_waiting: u64,
    /// Jobs being run.
    pub queue_running: u64,
    /// The queue's capacity.
    pub queue_capacity: u64,
    /// Jobs refused (queue full).
    pub queue_rejected: u64,
    /// Worker threads.
    pub workers: u64,
    /// LUT cache hits, misses, evictions.
    pub cache_hits: u64,
    /// LUT cache misses.
    pub cache_misses: u64,
    /// LUT cache evictions.
    pub cache_evictions: u64,
    /// LUTs held.
    pub cache_entries: u64,
    /// Bytes held.
    pub cache_bytes: u64,
    /// Capacity in bytes.
    pub cache_capacity: u64,
    /// Requests holding a queue slot (reading their body, waiting or running).
    pub queue_admitted: u64,
    /// The most requests holding a slot at once (workers + queue).
    pub queue_slots: u64,
    /// Jobs skipped or stopped early because their request went away.
    pub jobs_cancelled: u64,
    /// Open connections.
    pub connections_open: u64,
    /// The connection limit.
    pub connections_max: u64,
    /// Idle connections closed to make room for new ones.
    pub connections_reaped: u64,
    /// Connections refused (every one busy at the limit).
    pub connections_refused: u64,
}

/// The `method` label of a request: one of the methods of RFC 9110 and PATCH, or "other" for
/// any other token, so that a client inventing methods cannot grow `/metrics`.
pub fn method_label(method: &str) -> &'static str {
    match method {
        "GET" => "GET",
        "HEAD" => "HEAD",
        "POST" => "POST",
        "PUT" => "PUT",
        "DELETE" => "DELETE",
        "OPTIONS" => "OPTIONS",
        "PATCH" => "PATCH",
        "TRACE" => "TRACE",
        "CONNECT" => "CONNECT",
        _ => "other",
    }
}

/// Escapes a label value.
fn label(v: &str) -> String {
    v.replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

impl Metrics {
    fn lock_http(&self) -> std::sync::MutexGuard<'_, Http> {
        self.http.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Counts a finished request and its latency.
    pub fn record_request(&self, route: &str, method: &str, status: u16, seconds: f64) {
        let mut h = self.lock_http();
        *h.requests
            .entry((route.to_string(), method_label(method), status))
            .or_default() += 1;
        h.latency
            .entry(route.to_string())
            .or_default()
            .observe(seconds);
    }

    /// Adds backend (GPU, or CPU on a CPU backend) time spent on `op`.
    pub fn record_backend(&self, op: &'static str, seconds: f64) {
        self.backend
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .entry(op)
            .or_default()
            .observe(seconds);
    }

    /// The exposition text.
    pub fn render(&self, g: &Gauges, backend: &str) -> String {
        let mut out = String::new();
        let family = |out: &mut String, name: &str, kind: &str, help: &str| {
            let _ = writeln!(out, "# HELP {name} {help}");
            let _ = writeln!(out, "# TYPE {name} {kind}");
        };
        family(
            &mut out,
            "omniwarp_backend_info",
            "gauge",
            "The backend the work runs on (always 1).",
        );
        let _ = writeln!(
            out,
            "omniwarp_backend_info{{backend=\"{}\"}} 1",
            label(backend)
        );
        {
            let h = self.lock_http();
            family(
                &mut out,
                "omniwarp_http_requests_total",
                "counter",
                "HTTP requests answered, by route, method and status.",
            );
            for ((route, method, status), n) in &h.requests {
                let _ = writeln!(
                    out,
                    "omniwarp_http_requests_total{{route=\"{}\",method=\"{}\",status=\"{status}\"}} {n}",
                    label(route),
                    label(method)
                );
            }
            family(
                &mut out,
                "omniwarp_http_request_duration_seconds",
                "histogram",
                "HTTP request latency, by route.",
            );
            for (route, hist) in &h.latency {
                hist.write(
                    &mut out,
                    "omniwarp_http_request_duration_seconds",
                    &format!("route=\"{}\"", label(route)),
                );
            }
        }
        family(
            &mut out,
            "omniwarp_http_requests_in_flight",
            "gauge",
            "HTTP requests being served.",
        );
        let _ = writeln!(
            out,
            "omniwarp_http_requests_in_flight {}",
            self.in_flight.load(Ordering::Relaxed)
        );
        family(
            &mut out,
            "omniwarp_backend_seconds",
            "histogram",
            "Time spent in the backend (GPU time, or CPU time on a CPU backend), by operation.",
        );
        for (op, hist) in self
            .backend
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .iter()
        {
            hist.write(
                &mut out,
                "omniwarp_backend_seconds",
                &format!("op=\"{op}\""),
            );
        }
        let gauges: [(&str, &str, &str, u64); 18] = [
            (
                "omniwarp_queue_depth",
                "gauge",
                "Jobs waiting for a worker.",
                g.queue_waiting,
            ),
            (
                "omniwarp_queue_running",
                "gauge",
                "Jobs a worker is running.",
                g.queue_running,
            ),
            (
                "omniwarp_queue_capacity",
                "gauge",
                "Most jobs that can wait (beyond it: 503).",
                g.queue_capacity,
            ),
            (
                "omniwarp_queue_rejected_total",
                "counter",
                "Jobs refused with 503 because the queue was full.",
                g.queue_rejected,
            ),
            (
                "omniwarp_workers",
                "gauge",
                "Worker threads running backend jobs.",
                g.workers,
            ),
            (
                "omniwarp_lut_cache_hits_total",
                "counter",
                "LUT cache hits.",
                g.cache_hits,
            ),
            (
                "omniwarp_lut_cache_misses_total",
                "counter",
                "LUT cache misses.",
                g.cache_misses,
            ),
            (
                "omniwarp_lut_cache_evictions_total",
                "counter",
                "LUTs evicted to stay within the cache's bytes.",
                g.cache_evictions,
            ),
            (
                "omniwarp_lut_cache_entries",
                "gauge",
                "LUTs in the cache.",
                g.cache_entries,
            ),
            (
                "omniwarp_lut_cache_bytes",
                "gauge",
                "Bytes of LUTs in the cache.",
                g.cache_bytes,
            ),
            (
                "omniwarp_lut_cache_capacity_bytes",
                "gauge",
                "The cache's bound in bytes.",
                g.cache_capacity,
            ),
            (
                "omniwarp_queue_admitted",
                "gauge",
                "Requests holding a queue slot: reading their body, waiting or running.",
                g.queue_admitted,
            ),
            (
                "omniwarp_queue_slots",
                "gauge",
                "Most requests holding a slot at once (workers + queue; beyond it: 503).",
                g.queue_slots,
            ),
            (
                "omniwarp_jobs_cancelled_total",
                "counter",
                "Jobs skipped or stopped between stages because their request timed out or its client went away.",
                g.jobs_cancelled,
            ),
            (
                "omniwarp_connections_open",
                "gauge",
                "Open client connections.",
                g.connections_open,
            ),
            (
                "omniwarp_connections_max",
                "gauge",
                "The connection limit (--max-connections).",
                g.connections_max,
            ),
            (
                "omniwarp_connections_reaped_total",
                "counter",
                "Idle connections closed to make room for new ones.",
                g.connections_reaped,
            ),
            (
                "omniwarp_connections_refused_total",
                "counter",
                "Connections refused with 503 because every open one was busy at the limit.",
                g.connections_refused,
            ),
        ];
        for (name, kind, help, v) in gauges {
            family(&mut out, name, kind, help);
            let _ = writeln!(out, "{name} {v}");
        }
        out
    }
}
