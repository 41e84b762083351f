//! `hoapimit cluster`: the gesture database (§II-A) run offline over recorded sequences.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use hmm::{
    CovarianceFloor, GestureDatabase, GestureDbConfig, HmmConfig, ScoreCriterion,
    dataset::parse_sequences_csv,
};
use serde::Serialize;

use crate::eval::{Agreement, agreement};

/// Arguments of `hoapimit cluster`.
#[derive(Debug, clap::Args)]
pub(crate) struct ClusterArgs {
    /// CSV of joint-angle sequences, header `seq,t,q0,...` (one row per frame; rows of a
    /// sequence contiguous, t = 0, 1, ...). Sequences are processed in ascending `seq`.
    pub(crate) file: PathBuf,
    /// HMM states per action.
    #[arg(long, default_value_t = 10)]
    pub(crate) states: usize,
    /// Novelty threshold ε in nats per frame: a sequence whose best per-frame score is
    /// below it starts a new action.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(crate) epsilon: f64,
    /// Score with the forward log-likelihood or with Viterbi (the paper's choice).
    #[arg(long, value_enum, default_value_t = Criterion::Forward)]
    pub(crate) criterion: Criterion,
    /// Covariance floor: `eig:L` (eigenvalues ≥ L, monotone EM; default eig:1e-3),
    /// `ridge:L` (add L·I after each M-step, as hmmlearn_baseline.py), or `none`.
    #[arg(long, default_value = "eig:1e-3")]
    pub(crate) floor: String,
    /// Baum-Welch iterations per (re)training.
    #[arg(long, default_value_t = 20)]
    pub(crate) iterations: usize,
    /// Use exactly the settings of `hmmlearn_baseline.py cluster` (ridge 1e-3, 20
    /// iterations), for side-by-side comparison with the Python reference.
    #[arg(long)]
    pub(crate) hmmlearn: bool,
    /// E-step worker threads (the result is bit-identical for any value).
    #[arg(long, default_value_t = 1)]
    pub(crate) threads: usize,
    /// CSV `seq,action` of true labels: report how many sequences were labelled correctly.
    #[arg(long)]
    pub(crate) labels: Option<PathBuf>,
    /// Print one JSON object on stdout instead of the table.
    #[arg(long)]
    pub(crate) json: bool,
}

/// Scoring criterion (CLI spelling).
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub(crate) enum Criterion {
    /// Per-frame forward log-likelihood.
    Forward,
    /// Per-frame Viterbi log-probability.
    Viterbi,
}

#[derive(Serialize)]
struct Step {
    seq: i64,
    frames: usize,
    action: u32,
    created: bool,
    /// Best per-frame score over the models that existed before (null for the first).
    best_per_frame_ll: Option<f64>,
    /// Per-frame score under the model it was assigned to, after retraining.
    own_per_frame_ll: f64,
}

#[derive(Serialize)]
struct Report {
    file: String,
    sequences: usize,
    frames: usize,
    actions: usize,
    labels: BTreeMap<String, u32>,
    sequences_per_action: BTreeMap<vocabulary::ActionId, usize>,
    steps: Vec<Step>,
    config: GestureDbConfig,
    #[serde(skip_serializing_if = "Option::is_none")]
    agreement: Option<Agreement>,
    wall_s: f64,
}

fn parse_floor(s: &str) -> Result<CovarianceFloor> {
    let value = |v: &str| -> Result<f64> {
        v.parse::<f64>()
            .with_context(|| format!("--floor: `{v}` is not a number"))
    };
    Ok(match s.split_once(':') {
        None if s == "none" => CovarianceFloor::None,
        Some(("eig", v)) => CovarianceFloor::MinEigenvalue(value(v)?),
        Some(("ridge", v)) => CovarianceFloor::Ridge(value(v)?),
        _ => bail!("--floor: expected eig:L, ridge:L or none, got `{s}`"),
    })
}

/// Reads a `seq,action` CSV.
pub(crate) fn read_labels(path: &std::path::Path) -> Result<BTreeMap<i64, i64>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out = BTreeMap::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let (s, a) = line
            .split_once(',')
            .with_context(|| format!("{}:{}: expected `seq,action`", path.display(), i + 1))?;
        let s: i64 = s
            .trim()
            .parse()
            .with_context(|| format!("{}:{}: bad seq `{s}`", path.display(), i + 1))?;
        let a: i64 = a
            .trim()
            .parse()
            .with_context(|| format!("{}:{}: bad action `{a}`", path.display(), i + 1))?;
        out.insert(s, a);
    }
    Ok(out)
}

/// Runs the command.
pub(crate) fn run(args: &ClusterArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.file)
        .with_context(|| format!("reading {}", args.file.display()))?;
    let seqs = parse_sequences_csv(&text).with_context(|| format!("{}", args.file.display()))?;
    let truth = args.labels.as_deref().map(read_labels).transpose()?;
    let hmm_cfg = if args.hmmlearn {
        HmmConfig::hmmlearn_cluster()
    } else {
        HmmConfig::builder()
            .n_states(args.states)
            .floor(parse_floor(&args.floor)?)
            .max_iterations(args.iterations)
            .build()?
    };
    let hmm_cfg = HmmConfig::builder()
        .n_states(hmm_cfg.n_states())
        .floor(hmm_cfg.floor())
        .max_iterations(hmm_cfg.max_iterations())
        .threads(args.threads)
        .build()?;
    let cfg = GestureDbConfig::builder()
        .hmm(hmm_cfg)
        .epsilon(args.epsilon)
        .criterion(match args.criterion {
            Criterion::Forward => ScoreCriterion::Forward,
            Criterion::Viterbi => ScoreCriterion::Viterbi,
        })
        .build()?;
    let mut db = GestureDatabase::new(cfg)?;
    let bar = indicatif::ProgressBar::new(seqs.len() as u64).with_message("clustering");
    #[allow(clippy::disallowed_methods)] // the binary owns the wall clock
    let start = std::time::Instant::now();
    let mut steps = Vec::with_capacity(seqs.len());
    let frames: usize = seqs.iter().map(|(_, s)| s.len()).sum();
    for (id, seq) in &seqs {
        let a = db
            .observe(seq.clone())
            .with_context(|| format!("sequence {id}"))?;
        let own = db.action(a.action)?.hmm.log_likelihood_per_frame(seq)?;
        steps.push(Step {
            seq: *id,
            frames: seq.len(),
            action: a.action.0,
            created: a.created,
            best_per_frame_ll: a.best.map(|b| b.1),
            own_per_frame_ll: own,
        });
        bar.inc(1);
    }
    let wall_s = start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let found: BTreeMap<i64, u32> = steps.iter().map(|s| (s.seq, s.action)).collect();
    let report = Report {
        file: args.file.display().to_string(),
        sequences: seqs.len(),
        frames,
        actions: db.len(),
        labels: steps
            .iter()
            .map(|s| (s.seq.to_string(), s.action))
            .collect(),
        sequences_per_action: db.actions().iter().map(|a| (a.id, a.assigned)).collect(),
        agreement: truth.as_ref().map(|t| agreement(&found, t)),
        steps,
        config: cfg,
        wall_s,
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    println!(
        "{} sequences ({} frames) from {}",
        report.sequences, report.frames, report.file
    );
    println!(
        "{:>6} {:>6} {:>7} {:>8} {:>14} {:>14}",
        "seq", "frames", "action", "decision", "best ll/frame", "own ll/frame"
    );
    for s in &report.steps {
        let best = s
            .best_per_frame_ll
            .map_or("-".to_string(), |v| format!("{v:.3}"));
        let decision = if s.created { "new" } else { "assigned" };
        println!(
            "{:>6} {:>6} {:>7} {:>8} {:>14} {:>14.3}",
            s.seq, s.frames, s.action, decision, best, s.own_per_frame_ll
        );
    }
    println!();
    println!("actions found: {}", report.actions);
    for (a, n) in &report.sequences_per_action {
        println!("  action {a}: {n} sequences");
    }
    if let Some(ag) = &report.agreement {
        println!(
            "labelled correctly: {}/{} (best one-to-one matching), purity {:.3}",
            ag.labelled_correctly, ag.total, ag.purity
        );
    }
    println!("wall time: {:.3} s", report.wall_s);
    Ok(())
}
