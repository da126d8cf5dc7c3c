//! `cargo bench -p cg-engine --bench dispatch`: what handing a step's
//! element-wise loop to two threads costs, apart from the loop itself. One
//! drift-like loop over 4096 particles (12 doubles each, the size of the
//! integrator's) run serially, as two rayon pieces, and by two persistent
//! threads meeting at a spinning barrier: the gap between the last two is
//! rayon's dispatch, the floor a custom thread team could reach
//! (docs/benchmarks.md, "Where two threads lose"). And the latency under
//! all of it: one cache line handed to the other core and back.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use rayon::prelude::*;

const N: usize = 4096;

/// Loops per measured iteration: enough (about 0.1 s) that starting the two
/// threads, and the scheduler moving one of them to the other core, do not
/// count; with far fewer loops they dominate and vary from run to run.
const LOOPS: usize = 20_000;

fn drift(particles: &mut [[f64; 12]]) {
    for p in particles {
        for k in 0..6 {
            p[k] += 0.5 * p[k + 6];
        }
    }
}

fn dispatch(c: &mut Criterion) {
    let mut v = vec![[1e-3; 12]; N];
    let mut group = c.benchmark_group(format!("{LOOPS} drift loops over {N} particles"));
    group.sample_size(10);
    group.bench_function("serial", |b| {
        b.iter(|| {
            for _ in 0..LOOPS {
                drift(&mut v);
            }
        })
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("a pool of two");
    group.bench_function("rayon, two pieces", |b| {
        pool.install(|| {
            b.iter(|| {
                for _ in 0..LOOPS {
                    v.par_chunks_mut(N / 2).for_each(drift);
                }
            })
        })
    });
    group.bench_function("two threads, spinning barrier", |b| {
        b.iter(|| {
            let (lower, upper) = v.split_at_mut(N / 2);
            let arrived = AtomicUsize::new(0);
            std::thread::scope(|s| {
                for half in [lower, upper] {
                    let arrived = &arrived;
                    s.spawn(move || {
                        for k in 1..=LOOPS {
                            drift(half);
                            arrived.fetch_add(1, Ordering::AcqRel);
                            while arrived.load(Ordering::Acquire) < 2 * k {
                                std::hint::spin_loop();
                            }
                        }
                    });
                }
            });
        })
    });
    group.finish();
}

/// Round trips per measured iteration of the ping-pong.
const ROUND_TRIPS: u64 = 10_000;

fn ping_pong(c: &mut Criterion) {
    let mut group = c.benchmark_group(format!("{ROUND_TRIPS} round trips of one cache line"));
    group.sample_size(10);
    group.bench_function("two spinning threads", |b| {
        b.iter_custom(|iters| {
            let flag = AtomicU64::new(0);
            let rounds = iters * ROUND_TRIPS;
            let wait = |value: u64| {
                while flag.load(Ordering::Acquire) != value {
                    std::hint::spin_loop();
                }
            };
            std::thread::scope(|s| {
                s.spawn(|| {
                    for k in 0..rounds {
                        wait(2 * k + 1);
                        flag.store(2 * k + 2, Ordering::Release);
                    }
                });
                // the other thread's start falls in the first round trip:
                // one in ten thousand
                let t = Instant::now();
                for k in 0..rounds {
                    flag.store(2 * k + 1, Ordering::Release);
                    wait(2 * k + 2);
                }
                t.elapsed()
            })
        })
    });
    group.finish();
}

criterion_group!(benches, dispatch, ping_pong);
criterion_main!(benches);
