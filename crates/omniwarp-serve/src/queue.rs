//! The bounded work queue in front of the backend: a fixed set of worker threads take jobs
//! from a channel. A request takes a slot (`admit`) before its body is read; there are
//! `workers + queue` slots, so at most that many requests hold a body or an output at once,
//! and one that finds none is refused at once (the route answers 503 with Retry-After) rather
//! than waiting without bound or reading its upload first. A job whose request went away
//! (timeout, client gone) is skipped if no worker took it yet, and stops at its next stage
//! (see [`Cancel`]) if one did.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

type Job = Box<dyn FnOnce() + Send + 'static>;

/// Gauges the metrics report.
#[derive(Debug, Default)]
pub struct QueueStats {
    /// Jobs waiting for a worker.
    pub waiting: AtomicUsize,
    /// Jobs a worker is running.
    pub running: AtomicUsize,
    /// Requests refused because every slot was taken.
    pub rejected: AtomicUsize,
    /// Requests holding a slot (reading their body, waiting or running).
    pub admitted: AtomicUsize,
    /// Jobs skipped or stopped early because their request went away.
    pub cancelled: AtomicUsize,
}

/// Why a job was not queued.
#[derive(Debug, PartialEq, Eq)]
pub enum Refused {
    /// The queue is full: try again later.
    Full,
    /// The service is shutting down.
    Closed,
}

/// A request's place in the queue, taken before its body is read; given back when dropped
/// (the request gave up, or its job ended on a worker).
#[derive(Debug)]
pub struct Slot {
    stats: Arc<QueueStats>,
}

impl Drop for Slot {
    fn drop(&mut self) {
        self.stats.admitted.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Tells a running job whether its request is still waiting for it: checked between stages
/// (LUT, decode, remap, encode) so that a job whose request timed out or whose client went
/// away gives its worker back.
pub struct Cancel<'a> {
    gone: &'a (dyn Fn() -> bool + 'a),
    stopped: AtomicBool,
}

impl Cancel<'_> {
    /// Whether the request went away (and the job should stop).
    pub fn is_cancelled(&self) -> bool {
        let gone = (self.gone)();
        if gone {
            self.stopped.store(true, Ordering::Relaxed);
        }
        gone
    }
}

/// A bounded queue and its workers.
pub struct WorkQueue {
    tx: Mutex<Option<SyncSender<Job>>>,
    workers: Mutex<Vec<JoinHandle<()>>>,
    capacity: usize,
    slots: usize,
    /// Waiting, running and rejected counts.
    pub stats: Arc<QueueStats>,
}

impl std::fmt::Debug for WorkQueue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WorkQueue")
            .field("capacity", &self.capacity)
            .field("slots", &self.slots)
            .field("stats", &self.stats)
            .finish()
    }
}

impl WorkQueue {
    /// `workers` threads (at least 1) taking jobs from a queue of `capacity` waiting jobs.
    pub fn new(workers: usize, capacity: usize) -> std::io::Result<Self> {
        let workers = workers.max(1);
        let slots = workers + capacity;
        // Room for every slot: a request holding one is never refused by the channel.
        let (tx, rx) = sync_channel::<Job>(slots);
        let rx = Arc::new(Mutex::new(rx));
        let stats = Arc::new(QueueStats::default());
        let mut handles = Vec::with_capacity(workers);
        for i in 0..workers {
            let rx = rx.clone();
            let stats = stats.clone();
            let handle = std::thread::Builder::new()
                .name(format!("omniwarp-worker-{i}"))
                .spawn(move || worker(&rx, &stats))?;
            handles.push(handle);
        }
        Ok(WorkQueue {
            tx: Mutex::new(Some(tx)),
            workers: Mutex::new(handles),
            capacity,
            slots,
            stats,
        })
    }

    /// The most jobs that can wait.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The most requests admitted at once (workers + capacity).
    pub fn slots(&self) -> usize {
        self.slots
    }

    /// Takes a slot, or refuses at once: `Full` when `workers + capacity` requests hold one,
    /// `Closed` once the service stops.
    pub fn admit(&self) -> Result<Slot, Refused> {
        if self.tx.lock().unwrap_or_else(|p| p.into_inner()).is_none() {
            return Err(Refused::Closed);
        }
        let taken = self
            .stats
            .admitted
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| {
                (n < self.slots).then_some(n + 1)
            });
        match taken {
            Ok(_) => Ok(Slot {
                stats: self.stats.clone(),
            }),
            Err(_) => {
                self.stats.rejected.fetch_add(1, Ordering::Relaxed);
                Err(Refused::Full)
            }
        }
    }

    /// Queues `f` under `slot`; its result comes on the returned channel. When the receiver is
    /// dropped before a worker takes the job, the job is skipped; while it runs, `f` sees it
    /// through its [`Cancel`]. The slot is given back when the job ends.
    pub fn submit<T: Send + 'static>(
        &self,
        slot: Slot,
        f: impl FnOnce(&Cancel<'_>) -> T + Send + 'static,
    ) -> Result<tokio::sync::oneshot::Receiver<T>, Refused> {
        let (result_tx, result_rx) = tokio::sync::oneshot::channel();
        let stats = self.stats.clone();
        let job: Job = Box::new(move || {
            let _slot = slot;
            let gone = || result_tx.is_closed();
            let cancel = Cancel {
                gone: &gone,
                stopped: AtomicBool::new(false),
            };
            let out = (!cancel.is_cancelled()).then(|| f(&cancel));
            if cancel.stopped.load(Ordering::Relaxed) {
                stats.cancelled.fetch_add(1, Ordering::Relaxed);
            }
            if let Some(out) = out {
                let _ = result_tx.send(out);
            }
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
                    TrySendError::Full(_) => Err(Refused::Full),
                    TrySendError::Disconnected(_) => Err(Refused::Closed),
                }
            }
        }
    }

    /// Stops taking jobs, lets the workers finish those queued (skipping the abandoned ones),
    /// and waits for them.
    pub fn shutdown(&self) {
        self.tx.lock().unwrap_or_else(|p| p.into_inner()).take();
        let handles = std::mem::take(&mut *self.workers.lock().unwrap_or_else(|p| p.into_inner()));
        for h in handles {
            let _ = h.join();
        }
    }
}

fn worker(rx: &Mutex<Receiver<Job>>, stats: &QueueStats) {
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
        // A panic in a job is a bug; it must not take the worker down with it.
        let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(job));
        stats.running.fetch_sub(1, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn full_queue_refuses() -> Result<(), String> {
        // One worker held by a job, one job waiting: the third is refused, not queued.
        let q = WorkQueue::new(1, 1).map_err(|e| e.to_string())?;
        let (release_tx, release_rx) = std::sync::mpsc::channel::<()>();
        let slot = q.admit().map_err(|e| format!("first slot: {e:?}"))?;
        let first = q
            .submit(slot, move |_| release_rx.recv().is_ok())
            .map_err(|e| format!("first job refused: {e:?}"))?;
        // Wait for the worker to take it.
        while q.stats.running.load(Ordering::SeqCst) == 0 {
            std::thread::sleep(Duration::from_millis(1));
        }
        let slot = q.admit().map_err(|e| format!("second slot: {e:?}"))?;
        let second = q
            .submit(slot, |_| 2)
            .map_err(|e| format!("second job refused: {e:?}"))?;
        match q.admit() {
            Err(Refused::Full) => {}
            other => return Err(format!("third slot: {:?}, expected Full", other.err())),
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
        if q.admit().err() != Some(Refused::Closed) {
            return Err("a job after shutdown should be refused as Closed".into());
        }
        Ok(())
    }

    #[test]
    fn a_running_job_sees_its_request_go() -> Result<(), String> {
        // The job polls its Cancel; dropping the receiver (a 504, a client gone) stops it and
        // frees the worker, which then runs the next job.
        let q = WorkQueue::new(1, 1).map_err(|e| e.to_string())?;
        let (seen_tx, seen_rx) = std::sync::mpsc::channel::<bool>();
        let slot = q.admit().map_err(|e| format!("{e:?}"))?;
        let rx = q
            .submit(slot, move |c| {
                let start = std::time::Instant::now();
                while !c.is_cancelled() {
                    if start.elapsed() > Duration::from_secs(20) {
                        let _ = seen_tx.send(false);
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(1));
                }
                let _ = seen_tx.send(true);
            })
            .map_err(|e| format!("{e:?}"))?;
        while q.stats.running.load(Ordering::SeqCst) == 0 {
            std::thread::sleep(Duration::from_millis(1));
        }
        drop(rx);
        let seen = seen_rx
            .recv_timeout(Duration::from_secs(5))
            .map_err(|e| e.to_string())?;
        if !seen {
            return Err("the job never saw its request go".into());
        }
        let slot = q.admit().map_err(|e| format!("{e:?}"))?;
        let next = q.submit(slot, |_| 7).map_err(|e| format!("{e:?}"))?;
        let rt = tokio::runtime::Builder::new_current_thread()
            .build()
            .map_err(|e| e.to_string())?;
        if rt.block_on(next) != Ok(7) {
            return Err("the next job did not run".into());
        }
        if q.stats.cancelled.load(Ordering::Relaxed) != 1 {
            return Err("one cancelled job should be counted".into());
        }
        q.shutdown();
        Ok(())
    }
}
