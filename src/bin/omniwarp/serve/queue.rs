//! The bounded work queue in front of the backend: a fixed set of worker threads take jobs
//! from a channel of fixed capacity. A job that finds the channel full is refused at once (the
//! route answers 503 with Retry-After) rather than waiting without bound; a job whose request
//! went away (timeout, client gone) before a worker took it is skipped.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

type Job = Box<dyn FnOnce() + Send + 'static>;

/// Gauges the metrics report.
#[derive(Debug, Default)]
pub struct QueueStats {
    /// Jobs waiting for a worker.
    pub waiting: AtomicUsize,
    /// Jobs a worker is running.
    pub running: AtomicUsize,
    /// Jobs refused because the queue was full.
    pub rejected: AtomicUsize,
}

/// Why a job was not queued.
#[derive(Debug, PartialEq, Eq)]
pub enum Refused {
    /// The queue is full: try again later.
    Full,
    /// The service is shutting down.
    Closed,
}

/// A bounded queue and its workers.
pub struct WorkQueue {
    tx: Mutex<Option<SyncSender<Job>>>,
    workers: Mutex<Vec<JoinHandle<()>>>,
    capacity: usize,
    /// Waiting, running and rejected counts.
    pub stats: Arc<QueueStats>,
}

impl std::fmt::Debug for WorkQueue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WorkQueue")
            .field("capacity", &self.capacity)
            .field("stats", &self.stats)
            .finish()
    }
}

impl WorkQueue {
    /// `workers` threads taking jobs from a queue of `capacity` waiting jobs. `delay` is a test
    /// hook: each job sleeps this long first (makes the overload and shutdown tests
    /// deterministic); zero in service.
    pub fn new(workers: usize, capacity: usize, delay: Duration) -> std::io::Result<Self> {
        let (tx, rx) = sync_channel::<Job>(capacity);
        let rx = Arc::new(Mutex::new(rx));
        let stats = Arc::new(QueueStats::default());
        let mut handles = Vec::with_capacity(workers);
        for i in 0..workers.max(1) {
            let rx = rx.clone();
            let stats = stats.clone();
            let handle = std::thread::Builder::new()
                .name(format!("omniwarp-worker-{i}"))
                .spawn(move || worker(&rx, &stats, delay))?;
            handles.push(handle);
        }
        Ok(WorkQueue {
            tx: Mutex::new(Some(tx)),
            workers: Mutex::new(handles),
            capacity,
            stats,
        })
    }

    /// The most jobs that can wait.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Queues `f`; its result comes on the returned channel. When the receiver is dropped
    /// before a worker takes the job, the job is skipped.
    pub fn submit<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<tokio::sync::oneshot::Receiver<T>, Refused> {
        let (result_tx, result_rx) = tokio::sync::oneshot::channel();
        let job: Job = Box::new(move || {
            if result_tx.is_closed() {
                return;
            }
            let _ = result_tx.send(f());
        });
        let guard = self.tx.lock().unwrap_or_else(|p| p.into_inner());
        let Some(tx) = guard.as_ref() else {
            return Err(Refused::Closed);
        };
        // Counted before sending, so a worker never sees the count go below zero.
        self.stats.waiting.fetch_add(1, Ordering::SeqCst);
        match tx.try_send(job) {
            Ok(()) => Ok(result_rx),
            Err(e) => {
                self.stats.waiting.fetch_sub(1, Ordering::SeqCst);
                match e {
                    TrySendError::Full(_) => {
                        self.stats.rejected.fetch_add(1, Ordering::Relaxed);
                        Err(Refused::Full)
                    }
                    TrySendError::Disconnected(_) => Err(Refused::Closed),
                }
            }
        }
    }

    /// Stops taking jobs, lets the workers finish those queued, and waits for them.
    pub fn shutdown(&self) {
        self.tx.lock().unwrap_or_else(|p| p.into_inner()).take();
        let handles = std::mem::take(&mut *self.workers.lock().unwrap_or_else(|p| p.into_inner()));
        for h in handles {
            let _ = h.join();
        }
    }
}

fn worker(rx: &Mutex<Receiver<Job>>, stats: &QueueStats, delay: Duration) {
    loop {
        let job = {
            let rx = rx.lock().unwrap_or_else(|p| p.into_inner());
            match rx.recv() {
                Ok(job) => job,
                Err(_) => return,
            }
        };
        stats.waiting.fetch_sub(1, Ordering::SeqCst);
        stats.running.fetch_add(1, Ordering::SeqCst);
        if !delay.is_zero() {
            std::thread::sleep(delay);
        }
        // A panic in a job is a bug; it must not take the worker down with it.
        let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(job));
        stats.running.fetch_sub(1, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_queue_refuses() -> Result<(), String> {
        // One worker held by a job, one job waiting: the third is refused, not queued.
        let q = WorkQueue::new(1, 1, Duration::ZERO).map_err(|e| e.to_string())?;
        let (release_tx, release_rx) = std::sync::mpsc::channel::<()>();
        let first = q
            .submit(move || release_rx.recv().is_ok())
            .map_err(|e| format!("first job refused: {e:?}"))?;
        // Wait for the worker to take it.
        while q.stats.running.load(Ordering::SeqCst) == 0 {
            std::thread::sleep(Duration::from_millis(1));
        }
        let second = q
            .submit(|| 2)
            .map_err(|e| format!("second job refused: {e:?}"))?;
        match q.submit(|| 3) {
            Err(Refused::Full) => {}
            other => return Err(format!("third job: {:?}, expected Full", other.err())),
        }
        release_tx.send(()).map_err(|e| e.to_string())?;
        let rt = tokio::runtime::Builder::new_current_thread()
            .build()
            .map_err(|e| e.to_string())?;
        let (a, b) = rt.block_on(async { (first.await, second.await) });
        if a != Ok(true) || b != Ok(2) {
            return Err(format!("results {a:?} {b:?}"));
        }
        q.shutdown();
        if q.submit(|| 4).err() != Some(Refused::Closed) {
            return Err("a job after shutdown should be refused as Closed".into());
        }
        Ok(())
    }
}
