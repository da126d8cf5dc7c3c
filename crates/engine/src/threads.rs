//! Threads: the rayon pool a run steps on, with its idle workers kept
//! awake; the granule, the unit in which the parallel loops of a step cut
//! their work and keep their partial sums; and the balance that gives each
//! thread one run of granules, in the same place step after step.
//!
//! Why awake: a step has four short parallel regions (drift, dashpot
//! predictor, pair loop, gather with the closing kick). Rayon's idle
//! workers go to sleep after a few rounds of looking for work, and waking
//! a sleeping virtual CPU costs a good part of a region; a worker that
//! polls instead takes its share at once. [`keep_busy`] keeps the other
//! workers polling (and yielding to the operating system now and then, so
//! that an oversubscribed machine still makes progress) while a run steps
//! (docs/benchmarks.md has what it buys).
//!
//! Partial sums are kept per [`GRANULE`] and combined in granule order, so
//! nothing a step computes depends on the number of threads.

use std::marker::PhantomData;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::EngineError;
use cg_model::ModelError;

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

/// Refuse a thread count far past the cores here (more than 16 times:
/// it would only exhaust the machine), before any work; for a count past
/// the cores, the warning to give (the threads then wait for each other
/// awake and the run goes slower, not faster). 0 means every core.
pub fn check_threads(threads: usize) -> Result<Option<String>, ModelError> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if threads > 16 * cores {
        return Err(ModelError::Config(format!(
            "--threads {threads} is more than 16 times the {cores} cores here: give at most {} (0 uses every core)",
            16 * cores
        )));
    }
    Ok((threads > cores).then(|| {
        format!(
            "--threads {threads} is more than the {cores} cores here: the threads wait for each other awake and \
             the run goes slower, not faster"
        )
    }))
}

/// Run `f` on a pool of `threads` workers (0: one per core), kept busy
/// (see [`keep_busy`]) while it runs.
pub fn on_threads<T: Send>(
    threads: usize,
    f: impl FnOnce() -> Result<T, EngineError> + Send,
) -> Result<T, EngineError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| ModelError::Config(format!("cannot start {threads} threads: {e}")))?;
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

/// One element per granule (a partial sum each, say), cut with the
/// particles' arrays: summed in order afterwards, they give the same total
/// whatever the thread count.
pub struct PerGranule<'a, T>(pub &'a mut [T]);

impl<T: Send> Cut for PerGranule<'_, T> {
    fn cut(self, granule: usize) -> (Self, Self) {
        let (a, b) = self.0.split_at_mut(granule.min(self.0.len()));
        (PerGranule(a), PerGranule(b))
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
/// contiguous piece each, in the same place step after step, sized by how
/// much of each piece its own thread got through the step before.
///
/// Why not rayon's stealing alone: a step's loops over the same particles
/// run one after the other, and a particle whose data the last loop wrote
/// on the other core brings its cache lines over, which costs far more
/// than the arithmetic on them (docs/benchmarks.md, "Where two threads
/// lose"). Split evenly, the loops
/// differ in where their work lies (a slot's pairs against the pairs that
/// name it), so stealing balanced each one differently and moved another
/// set of particles each time. Cut where each thread gets through its
/// piece alone, the pieces stay with their threads; within a piece the
/// work still halves down to [`LEAF`] granules that another thread may
/// steal, so a thread the machine takes away for a while (more threads
/// than cores) holds up at most a leaf. What the others stole from a
/// piece tells how much too big it was.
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
    /// The weight of each piece its own thread did, in the last run.
    own: Vec<usize>,
    /// Each piece's weight and what its thread did, as fractions of the
    /// loop's.
    work: Vec<f64>,
    done: Vec<f64>,
}

/// Granules per leaf inside a piece of [`Balance::run`]: the most another
/// thread can be kept waiting for, and the least it can steal. The leaf
/// size made no measurable difference on two threads; leaves exist so
/// that a thread the machine takes away holds up one leaf, not its piece
/// (docs/benchmarks.md).
pub const LEAF: usize = 4;

/// Granules per leaf in [`Balance::run_as`], whose loops (drift and
/// predictor) do too little work a granule to pay for a join every four.
pub const LEAF_FOLLOWING: usize = 16;

/// How far a loop's shares move toward the balance of its last run: a
/// fifth, so that one run's noise moves a cut by well under a granule.
const LEARN: f64 = 0.2;

/// Move `share` toward what each thread did in the last run: `work[k]` is
/// piece `k`'s fraction of the loop and `done[k]` the fraction its own
/// thread did, and what the others stole from it is counted to them in
/// equal parts. No piece shrinks below a twentieth of an equal share, from
/// where it could not grow back.
fn learn(share: &mut [f64], work: &[f64], done: &[f64]) {
    let t = share.len();
    let stolen: f64 = work.iter().zip(done).map(|(w, d)| w - d).sum();
    let floor = 0.05 / t as f64;
    for k in 0..t {
        let took = if t > 1 {
            (stolen - (work[k] - done[k])) / (t - 1) as f64
        } else {
            0.0
        };
        share[k] = ((1.0 - LEARN) * share[k] + LEARN * (done[k] + took)).max(floor);
    }
    let norm: f64 = share.iter().sum();
    share.iter_mut().for_each(|s| *s /= norm);
}

impl Balance {
    /// Run `f(first granule, part)` on the parts of `work` (granules
    /// `0..count`), one piece per thread cut so that each holds its share
    /// of `weight(g)`, the loop's work before granule `g` (nondecreasing,
    /// any unit), then learn the shares from what each thread did. On one
    /// thread, `f(0, work)`.
    pub fn run<W: Cut, F: Fn(usize, W) + Sync>(
        &mut self,
        count: usize,
        weight: impl Fn(usize) -> usize + Sync,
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
        self.own.resize(threads, 0);
        Job::new(LEAF, &weight, f, &|(), ()| ()).run(&self.cuts, work, &mut self.own);
        self.work.clear();
        self.work.extend(
            self.cuts
                .windows(2)
                .map(|c| (weight(c[1]) - weight(c[0])) as f64 / total),
        );
        self.done.clear();
        self.done.extend(self.own.iter().map(|&w| w as f64 / total));
        learn(&mut self.share, &self.work, &self.done);
    }

    /// Run `f(first granule, part)` on the parts of `work` (granules
    /// `0..count`) in the pieces `leader` had in its last run, one per
    /// thread as in [`Self::run`], and combine what they return with
    /// `reduce`: a loop over data another loop wrote then runs each piece
    /// on the thread that wrote it. Equal pieces where the leader's do not
    /// fit (another thread count or size, or a leader not yet run).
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
        self.own.resize(threads, 0);
        Job::new(LEAF_FOLLOWING, &|g: usize| g, f, reduce).run(&self.cuts, work, &mut self.own)
    }
}

/// Pieces go to their threads by rayon's join up to this many threads, and
/// beyond by worker index ([`Job::pinned`]) unless there are more threads than
/// cores.
///
/// On two threads a join already keeps each piece on its thread: the
/// caller runs the first, the one other worker takes the second, loop
/// after loop. On more, which worker takes a piece from a join changes from
/// loop to loop, and the particles it holds would then bring their lines
/// over from the core that last wrote them, several times the cost of
/// streaming them from one's own caches (docs/benchmarks.md, "Where two
/// threads lose"). A broadcast, though, ends only when every worker has
/// run, and with more threads than cores that waits on the operating
/// system each loop: there the join stays.
const JOIN_UP_TO: usize = 2;

/// The cores this process may use (read once: it can read the cgroup's
/// files).
fn cores() -> usize {
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, usize::from))
}

/// Lock a mutex whatever another holder's panic left in it (the panic
/// itself reaches the caller through rayon).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// What a loop does on its leaves, shared by every thread: the granules
/// per leaf, the loop's cumulative weight, the work of a leaf and how two
/// results combine.
struct Job<'a, W, R, Wt, F, G> {
    leaf: usize,
    weight: &'a Wt,
    f: &'a F,
    reduce: &'a G,
    _types: PhantomData<fn(W) -> R>,
}

impl<'a, W, R, Wt, F, G> Job<'a, W, R, Wt, F, G>
where
    W: Cut,
    R: Send,
    Wt: Fn(usize) -> usize + Sync,
    F: Fn(usize, W) -> R + Sync,
    G: Fn(R, R) -> R + Sync,
{
    fn new(leaf: usize, weight: &'a Wt, f: &'a F, reduce: &'a G) -> Self {
        Self {
            leaf,
            weight,
            f,
            reduce,
            _types: PhantomData,
        }
    }

    /// The pieces of `work` between `cuts`, each with the weight of it that
    /// its own thread did in `own`, combined in piece order.
    fn run(&self, cuts: &[usize], work: W, own: &mut [usize]) -> R {
        if own.len() <= JOIN_UP_TO || rayon::current_num_threads() > cores() {
            self.pieces(cuts, work, own)
        } else {
            self.pinned(cuts, work, own)
        }
    }

    /// The pieces, piece `k` on the pool's worker `k` (rayon's broadcast),
    /// each halved down to leaves that idle workers may steal. A worker
    /// done with its own piece takes any piece whose worker has not started
    /// it, so a worker that starts late holds the loop up by its lateness,
    /// not by its piece's work too. A piece is handed over under an
    /// uncontended lock, two allocations of one slot per piece a loop; the
    /// pool's workers beyond the pieces only steal leaves.
    fn pinned(&self, cuts: &[usize], work: W, own: &mut [usize]) -> R {
        let t = own.len();
        let mut parts = Vec::with_capacity(t);
        let mut rest = work;
        for c in cuts.windows(2).take(t - 1) {
            let (a, b) = rest.cut(c[1] - c[0]);
            parts.push(Mutex::new(Some(a)));
            rest = b;
        }
        parts.push(Mutex::new(Some(rest)));
        let done: Vec<Mutex<Option<(R, usize)>>> = (0..t).map(|_| Mutex::new(None)).collect();
        rayon::broadcast(|ctx| {
            let me = ctx.index();
            if me >= t {
                return;
            }
            for k in (me..t).chain(0..me) {
                let part = lock(&parts[k]).take();
                if let Some(part) = part {
                    let r = self.leaves(cuts[k]..cuts[k + 1], part, Some(k));
                    *lock(&done[k]) = Some(r);
                }
            }
        });
        let mut combined = None;
        for (o, d) in own.iter_mut().zip(done) {
            let (r, mine) = d
                .into_inner()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .expect("every piece is taken by some worker");
            *o = mine;
            combined = Some(match combined {
                None => r,
                Some(a) => (self.reduce)(a, r),
            });
        }
        combined.expect("at least one piece")
    }

    /// The pieces, halved on rayon's join: the first piece runs on the
    /// calling thread, and on two threads the second on the other one,
    /// loop after loop.
    fn pieces(&self, cuts: &[usize], work: W, own: &mut [usize]) -> R {
        if let [o] = own {
            let me = rayon::current_thread_index();
            let (r, mine) = self.leaves(cuts[0]..cuts[1], work, me);
            *o = mine;
            return r;
        }
        let m = own.len() / 2;
        let (a, b) = work.cut(cuts[m] - cuts[0]);
        let (oa, ob) = own.split_at_mut(m);
        let (ra, rb) = rayon::join(
            || self.pieces(&cuts[..=m], a, oa),
            || self.pieces(&cuts[m..], b, ob),
        );
        (self.reduce)(ra, rb)
    }

    /// One piece, granules `g`, halved on rayon's join down to leaves; with
    /// the weight of the leaves that thread `me` did.
    fn leaves(&self, g: std::ops::Range<usize>, work: W, me: Option<usize>) -> (R, usize) {
        if g.len() <= self.leaf {
            let r = (self.f)(g.start, work);
            let mine = rayon::current_thread_index() == me;
            let weight = if mine {
                (self.weight)(g.end) - (self.weight)(g.start)
            } else {
                0
            };
            return (r, weight);
        }
        let mid = g.start + g.len() / 2;
        let (a, b) = work.cut(mid - g.start);
        let ((ra, wa), (rb, wb)) = rayon::join(
            || self.leaves(g.start..mid, a, me),
            || self.leaves(mid..g.end, b, me),
        );
        ((self.reduce)(ra, rb), wa + wb)
    }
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
    fn pinned_pieces_visit_every_element_once_and_reduce_in_order() {
        // the pinned dispatch runs only with more threads than two and no
        // more than cores, which a 2-core machine never has: called here
        // directly, on pools larger than the machine too
        for threads in [3, 4, 5] {
            for n in [3usize * 64, 257, 1000] {
                let count = n.div_ceil(GRANULE);
                let t = threads.min(count);
                let cuts: Vec<usize> = (0..=t).map(|k| k * count / t).collect();
                let mut seen = vec![0usize; n];
                let mut own = vec![0; t];
                let mark = |g, piece: &mut [usize]| {
                    for (k, x) in piece.iter_mut().enumerate() {
                        *x += g * GRANULE + k + 1;
                    }
                    vec![g]
                };
                let join = |mut a: Vec<usize>, b: Vec<usize>| {
                    a.extend(b);
                    a
                };
                let firsts = on_threads(threads, || {
                    Ok(Job::new(2, &|g: usize| g, &mark, &join).pinned(
                        &cuts,
                        &mut seen[..],
                        &mut own,
                    ))
                })
                .expect("a small pool");
                let expect: Vec<usize> = (1..=n).collect();
                assert_eq!(seen, expect, "{threads} threads, n {n}");
                // the leaves' results in granule order, whoever ran them
                assert!(firsts.windows(2).all(|w| w[0] < w[1]), "{firsts:?}");
                assert_eq!(firsts.first(), Some(&0));
                // what each piece's own worker did is at most the piece
                for (k, &o) in own.iter().enumerate() {
                    assert!(o <= cuts[k + 1] - cuts[k], "piece {k}: {o}");
                }
            }
        }
    }

    /// Two threads of speeds `v` (work fraction per second) on a loop cut
    /// at `share`, stealing from each other once done with their own
    /// piece: the fraction of each piece its own thread did.
    fn two_threads(share: &[f64], v: [f64; 2]) -> Vec<f64> {
        // together they end at 1 / (v0 + v1); a thread that is through its
        // own piece before then steals the rest of the other's
        let end = 1.0 / (v[0] + v[1]);
        (0..2).map(|k| share[k].min(v[k] * end)).collect()
    }

    #[test]
    fn shares_converge_to_the_threads_speeds() {
        // a thread three times as fast ends up with three quarters
        let mut share = vec![0.5, 0.5];
        for _ in 0..200 {
            let done = two_threads(&share, [1.0, 3.0]);
            let work = share.clone();
            learn(&mut share, &work, &done);
            assert!((share.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        // (1 - LEARN)^200 of the start's error is far below 1e-9
        assert!((share[1] - 0.75).abs() < 1e-9, "{share:?}");
        // and where nothing was stolen, nothing moves, on any number
        let mut three = vec![0.2, 0.5, 0.3];
        learn(&mut three, &[0.2, 0.5, 0.3], &[0.2, 0.5, 0.3]);
        for (s, want) in three.iter().zip([0.2, 0.5, 0.3]) {
            assert!((s - want).abs() < 1e-12, "{three:?}");
        }
        // what one piece lost goes to the two that took it
        learn(&mut three, &[0.2, 0.5, 0.3], &[0.2, 0.4, 0.3]);
        assert!(
            three[1] < 0.5 && three[0] > 0.2 && three[2] > 0.3,
            "{three:?}"
        );
    }

    #[test]
    fn a_piece_whose_thread_did_nothing_keeps_a_share_to_grow_back_from() {
        // the second thread was away (a machine with more threads than
        // cores): the first stole its whole piece, run after run
        let mut share = vec![0.5, 0.5];
        for _ in 0..500 {
            let work = share.clone();
            learn(&mut share, &work, &[work[0], 0.0]);
        }
        assert!(share[1] >= 0.05 / 2.0 / 1.1, "{share:?}");
        assert!((share.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // back, and as fast as the first, it steals until it has half
        for _ in 0..200 {
            let done = two_threads(&share, [1.0, 1.0]);
            let work = share.clone();
            learn(&mut share, &work, &done);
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
            let _ = on_threads(2, || -> Result<(), EngineError> { panic!("in the work") });
        });
        assert!(result.is_err());
    }

    #[test]
    fn a_panic_in_a_pinned_piece_reaches_the_caller() {
        // whichever worker runs the failing granule, the broadcast ends and
        // hands the panic on (a hang would fail the test by timeout)
        let result = std::panic::catch_unwind(|| {
            let _ = on_threads(3, || {
                let mut data = vec![0usize; 6 * GRANULE];
                let fail = |g, _: &mut [usize]| assert_ne!(g, 3, "granule 3 fails");
                Job::new(1, &|g: usize| g, &fail, &|(), ()| ()).pinned(
                    &[0, 2, 4, 6],
                    &mut data[..],
                    &mut [0; 3],
                );
                Ok(())
            });
        });
        assert!(result.is_err());
    }
}
