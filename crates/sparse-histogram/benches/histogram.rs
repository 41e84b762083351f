//! Hot paths of the histogram crate (STYLE.md §11), each also reported as a fraction of the
//! 120 Hz frame budget (8.33 ms, DESIGN.md).
//!
//! - insert: one sample into a 9-D forward-model histogram that already holds a few hundred cells;
//! - cell-probability query on the same histogram;
//! - goal-region probability (what one action's forward term costs);
//! - marginalising a 10k-cell 9-D histogram to X-Y (Eq. 4).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sparse_histogram::{CellKey, Discretizer, DiscretizerBuilder, SparseHistogram};

const FRAME_BUDGET_NS: f64 = 1e9 / 120.0;

fn grid() -> Discretizer {
    DiscretizerBuilder::object_state(0.01, 36, 0.1)
        .build()
        .expect("valid bench grid")
}

/// `n` distinct-ish cells of a box scattered around a table, seeded.
fn states(n: usize, seed: u64) -> Vec<[f64; 9]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            [
                rng.random_range(0.0..1.0),
                rng.random_range(-0.5..0.5),
                rng.random_range(0.0..0.6),
                rng.random_range(-3.1..3.1),
                rng.random_range(-3.1..3.1),
                rng.random_range(-3.1..3.1),
                rng.random_range(0.5..1.5),
                rng.random_range(0.5..1.5),
                rng.random_range(0.5..1.5),
            ]
        })
        .collect()
}

fn filled(g: &Discretizer, n: usize, seed: u64) -> (SparseHistogram, Vec<CellKey>) {
    let keys: Vec<CellKey> = states(n, seed)
        .iter()
        .map(|s| g.cell(s).expect("in-grid state"))
        .collect();
    let mut h = SparseHistogram::new(g.layout());
    for k in &keys {
        h.add(*k, 1.0).expect("unit weight");
    }
    (h, keys)
}

fn bench(c: &mut Criterion) {
    let g = grid();
    let (h, keys) = filled(&g, 256, 1);

    c.bench_function("histogram/insert (9-D, 256 cells)", |b| {
        let mut h = h.clone();
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % keys.len();
            h.add(black_box(keys[i]), 1.0).expect("unit weight");
        });
    });

    c.bench_function("histogram/cell probability (9-D, 256 cells)", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % keys.len();
            black_box(h.prob(black_box(keys[i])).expect("non-empty"))
        });
    });

    let mut bounds = vec![None; 9];
    bounds[2] = Some((0.2, 0.4));
    let goal = g.region_within(&bounds).expect("valid goal");
    c.bench_function("histogram/P(next in goal box) (9-D, 256 cells)", |b| {
        b.iter(|| black_box(h.prob_in(black_box(&goal)).expect("non-empty")));
    });

    let (big, _) = filled(&g, 10_000, 2);
    assert!(
        big.len() > 9_900,
        "bench needs ~10k occupied cells, got {}",
        big.len()
    );
    // The worst case of sorted-vector storage: a sample opening a new cell in a big histogram.
    let fresh = g
        .cell(&[0.5, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
        .expect("in grid");
    c.bench_function(
        "histogram/insert new cell + remove it (9-D, 10k cells)",
        |b| {
            let mut h = big.clone();
            b.iter(|| {
                h.add(black_box(fresh), 1.0).expect("unit weight");
                h.remove(black_box(fresh), 1.0).expect("just added");
            });
        },
    );
    c.bench_function("histogram/marginalise 10k-cell 9-D to X-Y (Eq. 4)", |b| {
        b.iter(|| black_box(big.marginalize(black_box(&[0, 1])).expect("valid dims")));
    });
}

/// Time per call of `f`, printed against the frame budget: the median and the best of
/// ~300 ms of batches (the best is what the code costs on an idle core; the machine is shared).
#[allow(clippy::disallowed_methods)] // Benchmarks may read the wall clock (clippy.toml).
fn budget(name: &str, mut f: impl FnMut()) {
    let start = std::time::Instant::now();
    let mut per_call = Vec::new();
    while start.elapsed() < Duration::from_millis(300) {
        let t = std::time::Instant::now();
        for _ in 0..64 {
            f();
        }
        per_call.push(t.elapsed().as_nanos() as f64 / 64.0);
    }
    per_call.sort_by(f64::total_cmp);
    let median = per_call[per_call.len() / 2];
    let best = per_call[0];
    println!(
        "frame budget: {name:<44} median {median:>10.1} ns = {:.4} % of 8.33 ms (best {best:.1} ns)",
        100.0 * median / FRAME_BUDGET_NS
    );
}

fn report_budget(_: &mut Criterion) {
    let g = grid();
    let (h, keys) = filled(&g, 256, 1);
    let mut hm = h.clone();
    let mut i = 0;
    budget("histogram insert (256 cells)", || {
        i = (i + 1) % keys.len();
        hm.add(black_box(keys[i]), 1.0).expect("unit weight");
    });
    budget("histogram cell probability (256 cells)", || {
        i = (i + 1) % keys.len();
        black_box(h.prob(keys[i]).expect("non-empty"));
    });
    let mut bounds = vec![None; 9];
    bounds[2] = Some((0.2, 0.4));
    let goal = g.region_within(&bounds).expect("valid goal");
    budget("P(next in goal box) (256 cells)", || {
        black_box(h.prob_in(&goal).expect("non-empty"));
    });
    let (big, _) = filled(&g, 10_000, 2);
    let fresh = g
        .cell(&[0.5, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
        .expect("in grid");
    let mut bm = big.clone();
    budget("insert new cell + remove it (10k cells)", || {
        bm.add(fresh, 1.0).expect("unit weight");
        bm.remove(fresh, 1.0).expect("just added");
    });
    budget("marginalise 10k-cell 9-D histogram to X-Y", || {
        black_box(big.marginalize(&[0, 1]).expect("valid dims"));
    });
}

criterion_group!(benches, bench, report_budget);
criterion_main!(benches);
