//! Criterion benchmarks of the HMM hot paths, each also reported as a fraction of the
//! 120 Hz frame budget (8.33 ms). Data: the push90 reference dataset in `tests/data/hmm/`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use hmm::{Hmm, HmmConfig, OnlineRecognizer, Sequence, Workspace, dataset::parse_sequences_csv};

const BUDGET_S: f64 = 1.0 / 120.0;

fn push90() -> Vec<Sequence> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/hmm/push90.csv"
    );
    let text = std::fs::read_to_string(path).expect("tests/data/hmm/push90.csv");
    parse_sequences_csv(&text)
        .expect("push90 parses")
        .into_iter()
        .map(|(_, s)| s)
        .collect()
}

/// Label-0 ("push") sequences of push90, the same 30 the hmmlearn baseline fits.
fn action0(all: &[Sequence]) -> Vec<&Sequence> {
    let labels = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/hmm/push90.labels.csv"
    ))
    .expect("labels");
    let zero: Vec<usize> = labels
        .lines()
        .skip(1)
        .filter_map(|l| l.split_once(','))
        .filter(|(_, a)| a.trim() == "0")
        .filter_map(|(s, _)| s.trim().parse().ok())
        .collect();
    zero.iter().map(|&i| &all[i]).collect()
}

/// Median wall time of `f` over `reps` runs, for the budget line.
#[allow(clippy::disallowed_methods)] // benchmarks own the wall clock
fn median_s(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let s = std::time::Instant::now();
            f();
            s.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

fn budget(name: &str, secs: f64) {
    println!(
        "budget: {name:<40} {:>10.2} µs = {:>8.3}% of the 8.33 ms frame",
        secs * 1e6,
        100.0 * secs / BUDGET_S
    );
}

fn benches(c: &mut Criterion) {
    let all = push90();
    let train = action0(&all);
    let frames: usize = train.iter().map(|s| s.len()).sum();
    let cfg = HmmConfig::default();

    let mut g = c.benchmark_group("baum_welch");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    g.bench_function(format!("fit_30_seqs_{frames}_frames_20_iter"), |b| {
        b.iter(|| Hmm::fit(cfg, black_box(&train)).expect("fit"))
    });
    g.finish();
    let fit_s = median_s(5, || {
        Hmm::fit(cfg, &train).expect("fit");
    });
    println!(
        "fit 30 seqs × 20 iterations: {:.2} ms (hmmlearn 0.3.3 on a 2-core Xeon: 930–960 ms)",
        fit_s * 1e3
    );

    let (model, _) = Hmm::fit(cfg, &train).expect("fit");
    let probe = &all[0];
    let mut ws = Workspace::new();
    c.bench_function("forward_one_sequence", |b| {
        b.iter(|| {
            model
                .log_likelihood_with(black_box(probe), &mut ws)
                .expect("score")
        })
    });
    c.bench_function("viterbi_one_sequence", |b| {
        b.iter(|| {
            model
                .viterbi_with(black_box(probe), &mut ws)
                .expect("viterbi")
        })
    });
    budget(
        &format!("forward, one {}-frame sequence", probe.len()),
        median_s(201, || {
            model.log_likelihood_with(probe, &mut ws).expect("score");
        }),
    );
    budget(
        &format!("viterbi, one {}-frame sequence", probe.len()),
        median_s(201, || {
            model.viterbi_with(probe, &mut ws).expect("viterbi");
        }),
    );

    // Online recognition: three trained push90 models, repeated to fill the database.
    let models: Vec<Hmm> = [0usize, 1, 2]
        .iter()
        .map(|&k| {
            let seqs: Vec<&Sequence> = all.iter().skip(k).step_by(3).take(10).collect();
            Hmm::fit(cfg, &seqs).expect("fit").0
        })
        .collect();
    let stream: Vec<&[f64]> = all.iter().take(10).flat_map(|s| s.frames()).collect();
    let mut g = c.benchmark_group("online_frame");
    for n in [8usize, 32, 256] {
        let mut rec =
            OnlineRecognizer::new((0..n).map(|i| (vocabulary::ActionId(i as u32), &models[i % 3])))
                .expect("recogniser");
        let mut k = 0usize;
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                if k.is_multiple_of(125) {
                    rec.reset();
                }
                rec.push(black_box(stream[k % stream.len()]))
                    .expect("frame");
                k += 1;
            })
        });
        let mut k = 0usize;
        let per_frame = median_s(9, || {
            for _ in 0..1000 {
                if k.is_multiple_of(125) {
                    rec.reset();
                }
                rec.push(stream[k % stream.len()]).expect("frame");
                k += 1;
            }
        }) / 1000.0;
        budget(&format!("online frame against {n} models"), per_frame);
    }
    g.finish();
}

criterion_group!(hmm_benches, benches);
criterion_main!(hmm_benches);
