//! Helper threads that split each job's items (a gather's strata) with the calling thread.
//!
//! In scanline order records are made one at a time, and one gather (≈500 rays) is only about
//! 100 µs of work: a thread pool's sleep/wake-up per record costs as much as it saves (measured:
//! rayon fork-join gave no speed-up at 2 threads). The crew's helpers instead wait for work by
//! spinning on an atomic job counter (yielding after a short spin, napping when idle), so a gather starts on every
//! thread within a microsecond. Threads take chunks of strata from a shared counter (dynamic
//! load balance); chunks are put back in stratum order, so results equal a serial gather bit
//! for bit.
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard};

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Work a crew splits: `count()` items, traced by ranges on any thread; a range's results
/// must not depend on which thread traces it.
pub trait CrewJob: Clone + Send + Sync {
    type Item: Send;
    /// Number of items.
    fn count(&self) -> usize;
    /// Traces items `range` in order, appending their results to `out`.
    fn trace_range(&self, range: Range<usize>, out: &mut Vec<Self::Item>);
}

struct Shared<J: CrewJob> {
    job: Mutex<Option<J>>,
    /// Incremented once per job.
    epoch: AtomicU64,
    /// Per helper: the last epoch it finished.
    done: Vec<AtomicU64>,
    /// Next chunk of the current job to take.
    next: AtomicUsize,
    /// Per helper: the chunks it traced for the current epoch.
    results: Vec<Mutex<Vec<Chunk<J::Item>>>>,
    /// Per helper: it has stopped (finished or panicked); its blocks are traced by the caller.
    gone: Vec<AtomicBool>,
    stop: AtomicBool,
}

/// Spins, then yields, then naps (after ~1 ms idle, so an idle crew leaves the cores to others),
/// until `ready()`; returns false if `abandon()` first.
fn wait(ready: impl Fn() -> bool, abandon: impl Fn() -> bool) -> bool {
    let mut spins = 0u32;
    while !ready() {
        if abandon() {
            return false;
        }
        if spins < 4096 {
            std::hint::spin_loop();
        } else if spins < 4096 + 2048 {
            std::thread::yield_now();
        } else {
            std::thread::sleep(std::time::Duration::from_micros(50));
        }
        spins = spins.saturating_add(1);
    }
    true
}

/// Marks a helper gone when its loop ends, also by a panic.
struct GoneOnDrop<'a>(&'a AtomicBool);

impl Drop for GoneOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

/// Stops the helpers when the crew's scope ends, also by a panic.
struct StopOnDrop<'a>(&'a AtomicBool);

impl Drop for StopOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

/// Strata per chunk (whole gather packets: `integrator::irradiance_cache::gather`).
pub const CHUNK: usize = 32;

/// A traced chunk: its index and results.
type Chunk<T> = (usize, Vec<T>);

/// Takes chunks from `next` until none are left.
fn take_chunks<J: CrewJob>(job: &J, next: &AtomicUsize, out: &mut Vec<Chunk<J::Item>>) {
    let count = job.count();
    loop {
        let c = next.fetch_add(1, Ordering::AcqRel);
        let start = c * CHUNK;
        if start >= count {
            return;
        }
        let mut part = Vec::with_capacity(CHUNK);
        job.trace_range(start..(start + CHUNK).min(count), &mut part);
        out.push((c, part));
    }
}

fn helper<J: CrewJob>(shared: &Shared<J>, h: usize) {
    crate::embree::enable_flush_to_zero();
    let _gone = GoneOnDrop(&shared.gone[h]);
    let mut seen = 0u64;
    loop {
        if !wait(|| shared.epoch.load(Ordering::Acquire) != seen, || shared.stop.load(Ordering::Acquire)) {
            return;
        }
        seen = shared.epoch.load(Ordering::Acquire);
        let Some(job) = lock(&shared.job).clone() else { continue };
        let mut out = lock(&shared.results[h]);
        out.clear();
        take_chunks(&job, &shared.next, &mut out);
        drop(out);
        shared.done[h].store(seen, Ordering::Release);
    }
}

/// A caller thread plus `threads − 1` helpers, alive for one [`with_crew`] scope.
pub struct Crew<'a, J: CrewJob> {
    shared: &'a Shared<J>,
}

impl<J: CrewJob> Crew<'_, J> {
    /// Number of threads tracing each gather (caller included).
    pub fn threads(&self) -> usize {
        self.shared.done.len() + 1
    }

    /// Traces `job` on every thread; the results, in item order, equal a serial trace.
    pub fn run(&self, job: &J) -> Vec<J::Item> {
        let helpers = self.shared.done.len();
        *lock(&self.shared.job) = Some(job.clone());
        self.shared.next.store(0, Ordering::Release);
        let epoch = self.shared.epoch.fetch_add(1, Ordering::AcqRel) + 1;
        let mut chunks = Vec::new();
        take_chunks(job, &self.shared.next, &mut chunks);
        for h in 0..helpers {
            let finished = wait(
                || self.shared.done[h].load(Ordering::Acquire) == epoch,
                || self.shared.gone[h].load(Ordering::Acquire),
            );
            if finished {
                chunks.append(&mut lock(&self.shared.results[h]));
            }
        }
        // Chunks a helper took but never delivered (it panicked): trace them here.
        chunks.sort_unstable_by_key(|c| c.0);
        let total = job.count().div_ceil(CHUNK);
        if chunks.len() != total {
            let have: Vec<usize> = chunks.iter().map(|c| c.0).collect();
            for c in (0..total).filter(|c| have.binary_search(c).is_err()) {
                let mut part = Vec::new();
                job.trace_range(c * CHUNK..((c + 1) * CHUNK).min(job.count()), &mut part);
                chunks.push((c, part));
            }
            chunks.sort_unstable_by_key(|c| c.0);
        }
        chunks.into_iter().flat_map(|c| c.1).collect()
    }
}

/// Runs `f` with a crew of `threads` threads in total (the caller and `threads − 1` helpers).
pub fn with_crew<J: CrewJob, R>(threads: usize, f: impl FnOnce(&Crew<J>) -> R) -> R {
    let helpers = threads.max(1) - 1;
    let shared = Shared {
        job: Mutex::new(None),
        epoch: AtomicU64::new(0),
        done: (0..helpers).map(|_| AtomicU64::new(0)).collect(),
        next: AtomicUsize::new(0),
        results: (0..helpers).map(|_| Mutex::new(Vec::new())).collect(),
        gone: (0..helpers).map(|_| AtomicBool::new(false)).collect(),
        stop: AtomicBool::new(false),
    };
    std::thread::scope(|scope| {
        let _stop = StopOnDrop(&shared.stop);
        for h in 0..helpers {
            let shared = &shared;
            let spawned =
                std::thread::Builder::new().name(format!("gather-{h}")).spawn_scoped(scope, move || helper(shared, h));
            if spawned.is_err() {
                shared.gone[h].store(true, Ordering::Release);
            }
        }
        f(&Crew { shared: &shared })
    })
}
