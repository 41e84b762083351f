//! One action selection (Eq. 3 over every known action) for 8, 32 and 256 actions, each also
//! reported as a fraction of the 120 Hz frame budget (8.33 ms, DESIGN.md). Target: 32 actions
//! under 5 µs.
//!
//! The databases look like the lift experiment grown wide: 9-D box states, 5 cm condition
//! cells and 1 cm outcome cells, every action demonstrated 25 times from the table with end
//! states scattered over ~20 outcome cells (some reaching chest height), a third of the actions
//! also tried 30 times by the robot (so P_r is in use for them), prior and state sequence fed by
//! the same demonstrations.

use std::hint::black_box;
use std::time::Duration;

use bayes_selector::sparse_histogram::{Discretizer, DiscretizerBuilder, Kernel};
use bayes_selector::{BayesSelector, Goal, GoalKey, SelectorConfig};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const FRAME_BUDGET_NS: f64 = 1e9 / 120.0;
const START: [f64; 9] = [0.30, 0.0, 0.06, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
const LIFT: GoalKey = GoalKey::Id(0);

fn grids() -> (Discretizer, Discretizer) {
    let condition = DiscretizerBuilder::object_state(0.05, 12, 0.5)
        .build()
        .expect("valid grid");
    let outcome = DiscretizerBuilder::object_state(0.01, 36, 0.1)
        .build()
        .expect("valid grid");
    (condition, outcome)
}

fn end_state(rng: &mut ChaCha8Rng, success: bool) -> [f64; 9] {
    let z = if success { 0.35 } else { 0.06 };
    [
        0.30 + rng.random_range(-0.02..0.02),
        rng.random_range(-0.02..0.02),
        z + rng.random_range(-0.01..0.01),
        0.0,
        rng.random_range(-0.1..0.1),
        0.0,
        1.0,
        1.0,
        1.0,
    ]
}

fn selector(actions: u32) -> (BayesSelector, Goal) {
    let (condition, outcome) = grids();
    let mut sel = BayesSelector::new(SelectorConfig::default(), condition, outcome.clone())
        .expect("same dims");
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for a in 0..actions {
        let skill = f64::from(a % 10) / 10.0;
        for _ in 0..25 {
            let success = rng.random_bool(0.3 + 0.6 * skill);
            let end = end_state(&mut rng, success);
            sel.observe_demonstration(vocabulary::ActionId(a), &START, &end, LIFT)
                .expect("valid states");
        }
        if a % 3 == 0 {
            for _ in 0..30 {
                let success = rng.random_bool(0.5 * skill);
                let end = end_state(&mut rng, success);
                sel.observe_robot(vocabulary::ActionId(a), &START, &end)
                    .expect("valid states");
            }
        }
    }
    let mut bounds = vec![None; 9];
    bounds[0] = Some((0.20, 0.40));
    bounds[1] = Some((-0.10, 0.10));
    bounds[2] = Some((0.30, 0.40));
    let goal = Goal::new(LIFT, outcome.region_within(&bounds).expect("valid goal"));
    (sel, goal)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("select (MAP, Eq. 3)");
    for n in [8u32, 32, 256] {
        let (sel, goal) = selector(n);
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| black_box(sel.select(black_box(&START), &goal).expect("a decision")));
        });
    }
    group.finish();

    let (sel, goal) = selector(32);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    c.bench_function("select/posterior sample, 32 actions", |b| {
        b.iter(|| black_box(sel.sample(&START, &goal, &mut rng).expect("a decision")));
    });
    let mut r = [0u32; 9];
    r[2] = 1;
    let tolerant = goal
        .clone()
        .with_tolerance(Kernel::uniform_box(&r).expect("small kernel"))
        .expect("same dims");
    c.bench_function(
        "select/MAP with ±1 cm Z tolerance kernel, 32 actions",
        |b| {
            b.iter(|| black_box(sel.select(&START, &tolerant).expect("a decision")));
        },
    );
}

/// Time per call of `f`, printed against the frame budget: the median and the best of
/// ~300 ms of batches (the best is what the code costs on an idle core; the machine is shared).
#[allow(clippy::disallowed_methods)] // Benchmarks may read the wall clock (clippy.toml).
fn budget(name: &str, mut f: impl FnMut()) {
    let start = std::time::Instant::now();
    let mut per_call = Vec::new();
    while start.elapsed() < Duration::from_millis(300) {
        let t = std::time::Instant::now();
        for _ in 0..16 {
            f();
        }
        per_call.push(t.elapsed().as_nanos() as f64 / 16.0);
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
    let (sel, goal) = selector(32);
    let s = sel.condition_grid().cell(&START).expect("cell");
    let e = sel.forward().human().get(s, 1).expect("entry");
    budget("  part: discretise s_t (9-D)", || {
        black_box(sel.condition_grid().cell(black_box(&START)).expect("cell"));
    });
    budget("  part: subgoal proposal", || {
        black_box(
            sel.sequence()
                .propose(s, &goal, 8, 4096)
                .expect("same grid"),
        );
    });
    budget("  part: P(next in goal), one 23-cell entry", || {
        black_box(e.histogram().mass_in(goal.region()).expect("same grid"));
    });
    for n in [8u32, 32, 256] {
        let (sel, goal) = selector(n);
        budget(&format!("one selection over {n} actions"), || {
            black_box(sel.select(black_box(&START), &goal).expect("a decision"));
        });
    }
}

criterion_group!(benches, bench, report_budget);
criterion_main!(benches);
