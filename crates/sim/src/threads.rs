//! Threads: the rayon pool a run steps on, with its idle workers kept
//! awake; the granule, the unit in which the parallel loops of a step cut
//! their work and keep their partial sums; and the balance that gives each
//! thread one run of granules, in the same place step after step.
//!
//! Why awake: a step has four parallel regions of 10 to 150 microseconds
//! (drift, dashpot predictor, pair loop, gather with the closing kick).
//! Rayon's idle workers go to sleep after a few rounds of looking for work,
//! and waking a sleeping virtual CPU costs a good part of a region; a worker that polls instead
//! takes its share at once. [`keep_busy`] keeps the other workers polling
//! (and yielding to the operating system now and then, so that an
//! oversubscribed machine still makes progress) while a run steps: 6 % of a
//! two-thread step at N = 4096 (docs/benchmarks.md).
//!
//! Partial sums are kept per [`GRANULE`] and combined in granule order, so
//! nothing a step computes depends on the number of threads.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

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

/// A loop's data over a run of granules, that can be cut at a granule
/// boundary into two independent parts.
pub trait Cut: Send + Sized {
    /// The granules before `granule` (counted from the run's first) and the
    /// rest.
    fn cut(self, granule: usize) -> (Self, Self);
}

/// A slice cuts at a granule's first element (a run's last granule may be
/// short).
impl<T: Send> Cut for &mut [T] {
    fn cut(self, granule: usize) -> (Self, Self) {
        let k = (granule * GRANULE).min(self.len());
        self.split_at_mut(k)
    }
}

impl<T: Sync> Cut for &[T] {
    fn cut(self, granule: usize) -> (Self, Self) {
        self.split_at((granule * GRANULE).min(self.len()))
    }
}

/// Arrays over the same particles cut together.
impl<A: Cut, B: Cut> Cut for (A, B) {
    fn cut(self, granule: usize) -> (Self, Self) {
        let (a0, a1) = self.0.cut(granule);
        let (b0, b1) = self.1.cut(granule);
        ((a0, b0), (a1, b1))
    }
}

impl<A: Cut, B: Cut, C: Cut> Cut for (A, B, C) {
    fn cut(self, granule: usize) -> (Self, Self) {
        let (a0, a1) = self.0.cut(granule);
        let ((b0, c0), (b1, c1)) = (self.1, self.2).cut(granule);
        ((a0, b0, c0), (a1, b1, c1))
    }
}

/// How a parallel loop over granules divides among the threads: one
/// contiguous piece each, sized by how long the pieces took before.
///
/// Why not rayon's stealing: a step's loops over the same particles run one
/// after the other, and a particle whose data the last loop wrote on the
/// other core brings its cache lines over (about 225 ns a line on the
/// 2-core machines of docs/benchmarks.md). Stealing hands the tail of each
/// loop to whichever thread is free, so every loop moved another set of
/// particles. With one piece per thread, each in the same place step after
/// step, the particles stay where they were. The pieces are sized by
/// measured speed, not by counted work alone, because the same number of
/// pairs costs more next to a cut (the other thread's data comes over) and
/// on a core the machine shares with other work.
///
/// Only where the cuts fall depends on the timing, and always at granule
/// boundaries: what a loop computes for each granule, and so the
/// trajectory, does not.
#[derive(Debug, Clone, Default)]
pub struct Balance {
    /// Each piece's share of the loop's weight, summing to 1.
    share: Vec<f64>,
    /// The pieces' first granules and the end, `share.len() + 1` of them.
    cuts: Vec<usize>,
    /// When each piece ended, seconds after the loop started.
    end: Vec<f64>,
    /// Each piece's fraction of the loop's weight, as cut.
    work: Vec<f64>,
}

/// How far a loop's shares move toward the balance of its last run: a
/// fifth, so that one run's noise moves a cut by well under a granule.
const LEARN: f64 = 0.2;

/// Move `share` toward the shares with which pieces that took `end`
/// seconds for `work` (fractions of the loop's weight) would have ended
/// together: in proportion to their speeds, `work / end`. A piece with no
/// work or no time keeps its share (its speed is unknown), and none
/// shrinks below a twentieth of an equal share, from where it could not
/// grow back.
fn learn(share: &mut [f64], work: &[f64], end: &[f64]) {
    let mean = end.iter().sum::<f64>() / end.len() as f64;
    let speed = |s: f64, w: f64, e: f64| {
        if w > 0.0 && e > 0.0 {
            w / e
        } else {
            s / mean.max(f64::MIN_POSITIVE)
        }
    };
    let total: f64 = (0..share.len())
        .map(|k| speed(share[k], work[k], end[k]))
        .sum();
    let floor = 0.05 / share.len() as f64;
    // each new share from its own old one only: updated in place
    for k in 0..share.len() {
        let v = speed(share[k], work[k], end[k]) / total;
        share[k] = ((1.0 - LEARN) * share[k] + LEARN * v).max(floor);
    }
    let norm: f64 = share.iter().sum();
    share.iter_mut().for_each(|s| *s /= norm);
}

impl Balance {
    /// Run `f(first granule, piece)` on one piece of `work` (granules
    /// `0..count`) per thread, cut so that each holds its share of
    /// `weight(g)`, the loop's work before granule `g` (nondecreasing, any
    /// unit), then learn the shares from how long the pieces took. On one
    /// thread, `f(0, work)`, untimed.
    pub fn run<W: Cut, F: Fn(usize, W) + Sync>(
        &mut self,
        count: usize,
        weight: impl Fn(usize) -> usize,
        work: W,
        f: &F,
    ) {
        let threads = rayon::current_num_threads().min(count);
        if threads <= 1 {
            return f(0, work);
        }
        if self.share.len() != threads {
            self.share = vec![1.0 / threads as f64; threads];
        }
        let total = weight(count).max(1) as f64;
        self.cuts.clear();
        self.cuts.push(0);
        let mut before = 0.0;
        for s in &self.share[..threads - 1] {
            before += s;
            let target = (before * total) as usize;
            // the first granule at or past the target, by bisection
            let (mut lo, mut hi) = (self.cuts[self.cuts.len() - 1], count);
            while lo < hi {
                let g = (lo + hi) / 2;
                if weight(g) < target {
                    lo = g + 1;
                } else {
                    hi = g;
                }
            }
            self.cuts.push(lo);
        }
        self.cuts.push(count);
        self.end.resize(threads, 0.0);
        pieces(
            &self.cuts,
            work,
            &mut self.end,
            Instant::now(),
            f,
            &|(), ()| (),
        );
        self.work.clear();
        self.work.extend(
            self.cuts
                .windows(2)
                .map(|c| (weight(c[1]) - weight(c[0])) as f64 / total),
        );
        learn(&mut self.share, &self.work, &self.end);
    }

    /// Run `f(first granule, piece)` on the pieces of `work` (granules
    /// `0..count`) that `leader` had in its last run, one per thread as in
    /// [`Self::run`], and combine what they return with `reduce`: a loop
    /// over data another loop wrote then runs each piece on the thread that
    /// wrote it. Equal pieces where the leader's do not fit (another thread
    /// count or size, or a leader not yet run).
    pub fn run_as<W, R, F, G>(
        &mut self,
        leader: &Balance,
        count: usize,
        work: W,
        f: &F,
        reduce: &G,
    ) -> R
    where
        W: Cut,
        R: Send,
        F: Fn(usize, W) -> R + Sync,
        G: Fn(R, R) -> R + Sync,
    {
        let threads = rayon::current_num_threads().min(count);
        if threads <= 1 {
            return f(0, work);
        }
        self.cuts.clear();
        if leader.cuts.len() == threads + 1 && leader.cuts.last() == Some(&count) {
            self.cuts.extend_from_slice(&leader.cuts);
        } else {
            self.cuts.extend((0..=threads).map(|k| k * count / threads));
        }
        self.end.resize(threads, 0.0);
        pieces(&self.cuts, work, &mut self.end, Instant::now(), f, reduce)
    }
}

/// The pieces of `work` between `cuts`, halved on rayon's join, each piece's
/// end time in `end`: the first piece runs on the calling thread, and on two
/// threads the second on the other one, loop after loop.
fn pieces<W, R, F, G>(
    cuts: &[usize],
    work: W,
    end: &mut [f64],
    start: Instant,
    f: &F,
    reduce: &G,
) -> R
where
    W: Cut,
    R: Send,
    F: Fn(usize, W) -> R + Sync,
    G: Fn(R, R) -> R + Sync,
{
    if let [e] = end {
        let r = f(cuts[0], work);
        *e = start.elapsed().as_secs_f64();
        return r;
    }
    let m = end.len() / 2;
    let (a, b) = work.cut(cuts[m] - cuts[0]);
    let (ea, eb) = end.split_at_mut(m);
    let (ra, rb) = rayon::join(
        || pieces(&cuts[..=m], a, ea, start, f, reduce),
        || pieces(&cuts[m..], b, eb, start, f, reduce),
    );
    reduce(ra, rb)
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
    fn every_element_is_visited_once_with_its_granule_on_any_pool() {
        // 1 to 5 granules, full and short last ones; and a follower whose
        // leader ran on another size
        for threads in [1, 2, 3] {
            for n in [1usize, 2, 3, 63, 64, 65, 255, 256, 257] {
                let count = n.div_ceil(GRANULE);
                let (mut seen, mut again) = (vec![0usize; n], vec![0usize; n]);
                let (mut lead, mut follow, mut stray) = Default::default();
                on_threads(threads, || {
                    let mark = |g: usize, piece: &mut [usize]| {
                        for (k, x) in piece.iter_mut().enumerate() {
                            *x += g * GRANULE + k + 1;
                        }
                    };
                    // uneven work: granule g weighs g + 1
                    let weight = |g: usize| g * (g + 1) / 2;
                    Balance::run(&mut lead, count, weight, &mut seen[..], &mark);
                    let visited = Balance::run_as(
                        &mut follow,
                        &lead,
                        count,
                        &mut again[..],
                        &|g, piece: &mut [usize]| {
                            mark(g, piece);
                            piece.len()
                        },
                        &|a, b| a + b,
                    );
                    assert_eq!(visited, n);
                    let mut other = vec![0usize; n + GRANULE];
                    Balance::run_as(
                        &mut stray,
                        &lead,
                        count + 1,
                        &mut other[..],
                        &mark,
                        &|(), ()| (),
                    );
                    assert!(other.iter().enumerate().all(|(i, &x)| x == i + 1));
                    Ok(())
                })
                .expect("a small pool");
                let expect: Vec<usize> = (1..=n).collect();
                assert_eq!(seen, expect, "{threads} threads, n {n}");
                assert_eq!(again, expect, "{threads} threads, n {n}");
                if threads.min(count) > 1 {
                    assert_eq!(lead.cuts.len(), threads.min(count) + 1);
                    assert_eq!(
                        follow.cuts, lead.cuts,
                        "the follower cuts where the leader did"
                    );
                    assert!(lead.cuts.windows(2).all(|c| c[0] <= c[1]));
                }
            }
        }
    }

    #[test]
    fn shares_converge_to_equal_end_times() {
        // pieces whose work costs 1, 3 and 2 seconds per unit: the shares
        // that end together are in proportion to 1, 1/3 and 1/2, i.e.
        // 6/11, 2/11 and 3/11
        let cost = [1.0, 3.0, 2.0];
        let mut share = vec![1.0 / 3.0; 3];
        for _ in 0..200 {
            let end: Vec<f64> = share.iter().zip(&cost).map(|(s, c)| s * c).collect();
            let work = share.clone();
            learn(&mut share, &work, &end);
            assert!((share.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        for (s, want) in share.iter().zip([6.0 / 11.0, 2.0 / 11.0, 3.0 / 11.0]) {
            // (1 - LEARN)^200 of the start's error is far below 1e-9
            assert!((s - want).abs() < 1e-9, "{share:?}");
        }
    }

    #[test]
    fn a_piece_that_got_no_work_keeps_a_share_to_grow_back_from() {
        let mut share = vec![0.5, 0.5];
        for _ in 0..500 {
            // the second piece is empty: it took no time for no work
            learn(&mut share, &[1.0, 0.0], &[1e-4, 0.0]);
        }
        assert!(share[1] >= 0.05 / 2.0 / 1.1, "{share:?}");
        assert!((share.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // and with work again, at an equal speed, it is back to half
        for _ in 0..200 {
            let end = share.clone();
            let work = share.clone();
            learn(&mut share, &work, &end);
        }
        assert!((share[1] - 0.5).abs() < 1e-9, "{share:?}");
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
