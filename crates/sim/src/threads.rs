//! Threads: the rayon pool a run steps on, with its idle workers kept
//! awake, and the granule, the unit in which the parallel loops of a step
//! cut their work and keep their partial sums.
//!
//! Why awake: a step has five parallel regions of 10 to 150 microseconds
//! (drift, dashpot predictor, pair loop, gather, kick). Rayon's idle workers
//! go to sleep after a few rounds of looking for work, and waking a sleeping
//! virtual CPU costs a good part of a region; a worker that polls instead
//! takes its share at once. [`keep_busy`] keeps the other workers polling
//! (and yielding to the operating system now and then, so that an
//! oversubscribed machine still makes progress) while a run steps: 6 % of a
//! two-thread step at N = 4096 (docs/benchmarks.md).
//!
//! Partial sums are kept per [`GRANULE`] and combined in granule order, so
//! nothing a step computes depends on the number of threads.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::SimError;

/// Particles per granule: the parallel work item of the force loops.
pub const GRANULE: usize = 64;

/// Sets the flag when dropped, so that the polling workers stop even when
/// the work they wait on panics.
struct Done<'a>(&'a AtomicBool);

impl Drop for Done<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

/// Rounds of looking for work between two yields to the operating system
/// while a worker waits (a round is well under a microsecond).
const ROUNDS_PER_YIELD: u32 = 64;

/// Run `f` on the calling worker while every other worker of the current
/// pool waits for work awake, polling for jobs instead of going to sleep.
/// Outside a pool, or on one thread, just `f()`.
pub fn keep_busy<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let me = rayon::current_thread_index();
    if me.is_none() || rayon::current_num_threads() == 1 {
        return f();
    }
    let done = AtomicBool::new(false);
    rayon::scope(|s| {
        // one waiter in each worker's broadcast queue; the caller's own
        // returns at once (were it to wait, it would wait on itself)
        s.spawn_broadcast(|_, ctx| {
            if Some(ctx.index()) == me {
                return;
            }
            let mut idle = 0u32;
            while !done.load(Ordering::Acquire) {
                if rayon::yield_now() == Some(rayon::Yield::Executed) {
                    idle = 0;
                } else {
                    idle += 1;
                    if idle.is_multiple_of(ROUNDS_PER_YIELD) {
                        std::thread::yield_now();
                    } else {
                        std::hint::spin_loop();
                    }
                }
            }
        });
        let _done = Done(&done);
        f()
    })
}

/// Run `f` on a pool of `threads` workers (0: one per core), kept busy
/// (see [`keep_busy`]) while it runs.
pub fn on_threads<T: Send>(
    threads: usize,
    f: impl FnOnce() -> Result<T, SimError> + Send,
) -> Result<T, SimError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SimError::Config(format!("cannot start {threads} threads: {e}")))?;
    pool.install(|| keep_busy(f))
}

#[cfg(test)]
mod tests {
    use rayon::prelude::*;

    use super::*;

    #[test]
    fn parallel_work_runs_to_the_end_on_any_pool() {
        for threads in [1, 2, 3] {
            let sums = on_threads(threads, || {
                assert_eq!(rayon::current_num_threads(), threads);
                // many short regions, as a run's steps make
                Ok((0..2000u64)
                    .map(|k| (0..257u64).into_par_iter().map(|i| i * k).sum::<u64>())
                    .sum::<u64>())
            })
            .expect("a small pool");
            assert_eq!(sums, (0..2000u64).sum::<u64>() * (0..257u64).sum::<u64>());
        }
    }

    #[test]
    fn outside_a_pool_the_work_just_runs() {
        assert_eq!(keep_busy(|| 7), 7);
    }

    #[test]
    fn a_panic_in_the_work_reaches_the_caller_and_frees_the_workers() {
        // were the waiting workers left polling, the scope would never end
        // and this test would hang instead of failing
        let result = std::panic::catch_unwind(|| {
            let _ = on_threads(2, || -> Result<(), SimError> { panic!("in the work") });
        });
        assert!(result.is_err());
    }
}
