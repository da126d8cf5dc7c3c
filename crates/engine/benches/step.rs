//! `cargo bench -p cg-engine`: the shear step on the paper's system (N = 4096,
//! phi = 0.62, shear rate 0.1), the same kernel `cg bench` times.

use cg_engine::bench::Bench;
use cg_model::Params;
use criterion::{Criterion, criterion_group, criterion_main};

fn step(c: &mut Criterion) {
    let p = Params::default();
    let mut bench = Bench::new(&p, 500).expect("the paper's packing prepares");
    let mut group = c.benchmark_group("shear step, N = 4096, phi = 0.62, rate 0.1");
    group.sample_size(10);
    for threads in [1, 2] {
        group.bench_function(format!("100 steps, {threads} thread(s)"), |b| {
            b.iter(|| bench.time(100, threads).expect("stable"))
        });
    }
    group.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
