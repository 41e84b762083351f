//! `hoapimit experiment push | lift | instructors | multistep`: the paper's experiments
//! (§IV) end to end through the real pipeline — the simulated teacher's mocap frames and keys
//! go through the iceoryx2 nodes exactly as in `hoapimit session` — with their figures, the
//! per-iteration tables and, with `--seeds N`, the spread over seeds that the paper could not
//! report.

mod instructors;
mod lift;
mod multistep;
mod offsets;
pub(crate) mod plot;
mod push;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::Serialize;
use sim::ActionKind;

use crate::session;
use runtime::LearnerReport;
use runtime::{Pace, RunConfig, SourceSpec, Step};

/// Arguments of `hoapimit experiment`.
#[derive(Debug, clap::Args)]
pub(crate) struct ExperimentArgs {
    #[command(subcommand)]
    which: Which,
}

#[derive(Debug, clap::Subcommand)]
enum Which {
    /// §IV-A, Fig. 3a: the teacher pushes the box forward, left and right, 30 times each
    /// from the same start; the gesture database must find 3 actions and label all 90, and
    /// each action's forward model (where the box ends up, 1 cm cells in X-Y) is drawn.
    Push(Common),
    /// §IV-B, Figs. 3b and 4: 25 lift demonstrations (one-handed more often than two), the
    /// goal captured, then 40 robot attempts: the robot first tries the one-handed lift the
    /// prior favours, fails, switches to P_r once n_r > n_h, and settles on two hands.
    Lift(Common),
    /// §IV-C, Fig. 5: two instructors show the one-hand pickup at two speeds each; all four
    /// must be classified as one action, and their Viterbi paths are drawn.
    Instructors(Common),
    /// A task that needs the state-sequence model (§III-A), which the paper describes but
    /// does not show: the teacher pushes the box left twice, to the table's edge; given only
    /// that goal, the robot must aim at the intermediate state first, then go on from where
    /// its push left the box, with no reset in between.
    Multistep(Common),
    /// Issue 14: the robot acts on a box placed up to 5 cm from the teacher's start (a 5 × 5
    /// grid), every push and the two-handed lift 20 times per cell, blind beside adapted
    /// (hand offsets in the box's frame and inverse kinematics); success per cell and a
    /// heat map.
    Offsets(Common),
    /// push, lift, instructors and multistep one after the other (the README's figures:
    /// `experiment all --out docs/figures --no-log`).
    All(Common),
}

/// Options every experiment shares.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct Common {
    /// Seed of the teacher's variation, the demonstration order, the box resets and the
    /// learner: the same seed gives the same result.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Run this many seeds (seed, seed+1, ...) and report the distribution.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub(crate) seeds: u64,
    /// Seeds run at the same time (each its own pipeline on its own services); results do
    /// not depend on it.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=64))]
    pub(crate) jobs: u64,
    /// Write the figures (PNG and SVG), the MCAP log, the model database and the JSON result
    /// of each seed here.
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// With `--out`: write only the figures and the JSON, not the MCAP log (a lift's is
    /// about 55 MB) and the database.
    #[arg(long, requires = "out")]
    pub(crate) no_log: bool,
    /// Print the result as one JSON object (with `--seeds`: the per-seed results and the
    /// distribution).
    #[arg(long)]
    pub(crate) json: bool,
    /// Scene file (robot, table, box, teacher).
    #[arg(long, default_value_os_t = crate::default_scene())]
    pub(crate) scene: PathBuf,
    /// Run every node as a separate process instead of a thread.
    #[arg(long)]
    pub(crate) processes: bool,
    /// Pace the teacher at 120 Hz instead of as fast as the nodes go.
    #[arg(long)]
    pub(crate) realtime: bool,
    /// Adapt each chosen action to where the box is; `off` replays blindly, as the paper
    /// does (and reproduces the results of the releases before adaptation).
    #[arg(long, value_enum, default_value_t = session::OnOff::On)]
    pub(crate) adapt: session::OnOff,
    /// `offsets` only: robot attempts per cell and action (default 20).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub(crate) attempts: Option<u32>,
}

/// `sim_s / wall_s`: how many times faster than real time a run simulated the lab.
pub(crate) fn real_time_factor(sim_s: f64, wall_s: f64) -> f64 {
    if wall_s > 0.0 { sim_s / wall_s } else { 0.0 }
}

/// What one pipeline run of an experiment produced.
pub(crate) struct Outcome {
    pub(crate) report: LearnerReport,
    /// The model database at the end.
    pub(crate) model: imitation::Model,
    /// The scripted kind of every demonstration, in order (ground truth).
    pub(crate) script: Vec<ActionKind>,
    pub(crate) wall_s: f64,
    /// Lab time the run simulated (its robot ticks at 120 Hz).
    pub(crate) sim_s: f64,
    /// The MCAP log, when `--out` was given.
    pub(crate) log: Option<PathBuf>,
}

#[allow(clippy::disallowed_methods)] // the binary owns the wall clock (for the summary only)
pub(crate) fn wall() -> std::time::Instant {
    std::time::Instant::now()
}

/// Runs `steps` through the pipeline (watch, then imitate if the script says so) and loads
/// the resulting database.
pub(crate) fn run_pipeline(
    c: &Common,
    name: &str,
    seed: u64,
    steps: Vec<Step>,
    max_attempts: Option<u32>,
) -> Result<Outcome> {
    run_pipeline_with(c, name, seed, steps, max_attempts, None)
}

/// [`run_pipeline`] with the learner starting from empty databases built with `config`
/// instead of the defaults of `learner_config` (saved as the run's input database, so every
/// node, thread or process, starts from the same model file).
pub(crate) fn run_pipeline_with(
    c: &Common,
    name: &str,
    seed: u64,
    steps: Vec<Step>,
    max_attempts: Option<u32>,
    config: Option<&imitation::Config>,
) -> Result<Outcome> {
    let script = session::kinds(&steps);
    let prefix = session::unique_prefix(&None);
    let run_dir = session::run_dir(&prefix)?;
    let temp_db = || std::env::temp_dir().join(format!("hoapimit-{prefix}.db"));
    let (db, log, keep_db) = match &c.out {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            if c.no_log {
                (temp_db(), None, false)
            } else {
                (
                    dir.join(format!("{name}-seed{seed}.db")),
                    Some(dir.join(format!("{name}-seed{seed}.mcap"))),
                    true,
                )
            }
        }
        None => (temp_db(), None, false),
    };
    if db.exists() {
        std::fs::remove_file(&db).with_context(|| format!("replacing {}", db.display()))?;
    }
    let db_in = match config {
        Some(config) => {
            let path = std::env::temp_dir().join(format!("hoapimit-{prefix}-in.db"));
            imitation::Model::new(config.clone())?
                .save(&path)
                .with_context(|| format!("writing the empty database {}", path.display()))?;
            Some(path)
        }
        None => None,
    };
    let run = RunConfig {
        scene: c.scene.clone(),
        source: SourceSpec::Teacher(steps),
        pace: if c.realtime {
            Pace::Realtime
        } else {
            Pace::Fast
        },
        seed,
        db_in: db_in.clone(),
        db_out: Some(db.clone()),
        max_attempts,
        stop_on_idle: max_attempts.is_none(),
        record: log.clone(),
        run_dir,
        adapt: c.adapt.on(),
    };
    let start = wall();
    let bar = (c.seeds == 1 && !c.json)
        .then_some(max_attempts.map(u64::from))
        .flatten();
    let report = session::execute(&run, &prefix, c.processes, bar);
    if let Some(p) = &db_in {
        let _ = std::fs::remove_file(p);
    }
    let report = report?;
    let wall_s = start.elapsed().as_secs_f64();
    let model = imitation::Model::load(&db).context("loading the database the run saved")?;
    if !keep_db {
        let _ = std::fs::remove_file(&db);
    }
    let sim_s = report.ticks as f64 * pipeline::FRAME_PERIOD_NS as f64 * 1e-9;
    Ok(Outcome {
        report,
        model,
        script,
        wall_s,
        sim_s,
        log,
    })
}

/// A seeded shuffle (Fisher–Yates on SplitMix64): the teacher's order of demonstrations.
pub(crate) fn shuffle<T>(items: &mut [T], seed: u64) {
    let mut rng = imitation::SplitMix64::new(seed);
    for i in (1..items.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        items.swap(i, j);
    }
}

/// The script of one instructor showing `kinds` in order from the box's start: watch mode,
/// each demonstration after a rest (the box put back), seeded per demonstration, then the
/// idle key.
pub(crate) fn one_instructor_script(kinds: Vec<ActionKind>, seed: u64) -> Vec<Step> {
    let mut steps = vec![Step::SetMode(imitation::Mode::Watch)];
    for (i, kind) in kinds.into_iter().enumerate() {
        steps.push(Step::Rest(30));
        steps.push(Step::Demo {
            kind,
            variant: 0,
            instructor: 0,
            seed: demo_seed(seed, i),
            speed: 1.0,
        });
    }
    steps.push(Step::Rest(30));
    steps.push(Step::SetMode(imitation::Mode::Idle));
    steps
}

/// Seed of demonstration `i` of experiment run `seed` (the teacher's human variation).
pub(crate) fn demo_seed(seed: u64, i: usize) -> u64 {
    seed.wrapping_mul(1_000_003).wrapping_add(i as u64)
}

/// Scripted kinds of the demonstrations assigned to each action.
pub(crate) fn demonstrated(
    report: &LearnerReport,
    script: &[ActionKind],
) -> BTreeMap<u32, BTreeMap<ActionKind, usize>> {
    let mut out: BTreeMap<u32, BTreeMap<ActionKind, usize>> = BTreeMap::new();
    for (seg, kind) in report.segments.iter().zip(script) {
        *out.entry(seg.action).or_default().entry(*kind).or_default() += 1;
    }
    out
}

/// The scripted kind most of an action's demonstrations were (ties: the first in
/// [`ActionKind`] order).
pub(crate) fn majority(kinds: &BTreeMap<ActionKind, usize>) -> Option<ActionKind> {
    kinds
        .iter()
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
        .map(|(k, _)| *k)
}

/// Checks that every demonstration was segmented and learned, so that segment `i` is
/// demonstration `i` of the script.
pub(crate) fn check_segments(o: &Outcome) -> Result<()> {
    if o.report.segments.len() != o.script.len() {
        bail!(
            "the learner closed {} segments for {} demonstrations (notes: {:?})",
            o.report.segments.len(),
            o.script.len(),
            o.report.notes
        );
    }
    Ok(())
}

/// Min, median, max and mean of `v` (empty: `None`).
#[derive(Debug, Clone, Copy, Serialize)]
pub(crate) struct Spread {
    pub(crate) min: f64,
    pub(crate) median: f64,
    pub(crate) max: f64,
    pub(crate) mean: f64,
    pub(crate) n: usize,
}

pub(crate) fn spread(v: &[f64]) -> Option<Spread> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    let median = if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    };
    Some(Spread {
        min: s[0],
        median,
        max: s[n - 1],
        mean: s.iter().sum::<f64>() / n as f64,
        n,
    })
}

/// Writes each present `(label, spread)` row as `  label: spread`, one per line with no line
/// break after the last; whether any row was written.
pub(crate) fn write_spread_rows(
    f: &mut std::fmt::Formatter<'_>,
    rows: &[(&str, &Option<Spread>)],
) -> Result<bool, std::fmt::Error> {
    let mut any = false;
    for (name, s) in rows {
        if let Some(s) = s {
            if any {
                writeln!(f)?;
            }
            any = true;
            write!(f, "  {name}: {s}")?;
        }
    }
    Ok(any)
}

impl std::fmt::Display for Spread {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "median {:.3}, min {:.3}, max {:.3}, mean {:.3} (n = {})",
            self.median, self.min, self.max, self.mean, self.n
        )
    }
}

/// "17×lift_one_hand, 1×lift_two_hands": the scripted kinds behind an action.
pub(crate) fn demo_list(kinds: &BTreeMap<String, usize>) -> String {
    let parts: Vec<String> = kinds.iter().map(|(k, n)| format!("{n}×{k}")).collect();
    parts.join(", ")
}

/// Prints where a seed's figures and log went.
pub(crate) fn print_outputs(figures: &[PathBuf], log: Option<&Path>) {
    for f in figures {
        println!("figure: {}", f.display());
    }
    if let Some(l) = log {
        println!("log: {}", l.display());
    }
}

/// Writes `value` as pretty JSON to `dir/stem.json`.
pub(crate) fn write_json(dir: &Path, stem: &str, value: &impl Serialize) -> Result<PathBuf> {
    let path = dir.join(format!("{stem}.json"));
    let text = serde_json::to_string_pretty(value)?;
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// One experiment: what a seed's run produces, how it reads on a terminal, and the
/// distribution over seeds. A new experiment is a file that implements this and one line in
/// [`run`].
pub(crate) trait Experiment {
    /// The subcommand's name, and `experiment` in its JSON.
    const NAME: &'static str;
    /// One seed's result (its JSON is the `--json` output).
    type Result: Serialize + Send;
    /// The distribution over seeds.
    type Sweep: Serialize + std::fmt::Display;
    /// Runs seed `seed`.
    fn run(c: &Common, seed: u64) -> Result<Self::Result>;
    /// Prints a result for a terminal.
    fn show(r: &Self::Result);
    /// The distribution of several seeds' results.
    fn sweep(rs: &[Self::Result]) -> Self::Sweep;
}

/// Runs experiment `E` for every seed of `c`, printing each result (text or JSON) and, for
/// several seeds, its distribution.
fn run_seeds<E: Experiment>(c: &Common) -> Result<()> {
    let name = E::NAME;
    let one = E::run;
    let show = E::show;
    if c.seeds == 1 {
        let r = one(c, c.seed)?;
        if c.json {
            println!("{}", serde_json::to_string(&r)?);
        } else {
            show(&r);
        }
        return Ok(());
    }
    let seeds: Vec<u64> = (c.seed..c.seed + c.seeds).collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<Result<E::Result>>>> =
        seeds.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..c.jobs.min(c.seeds) {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(&seed) = seeds.get(k) else { break };
                    let r = one(c, seed).with_context(|| format!("{name}, seed {seed}"));
                    if let Ok(mut slot) = slots[k].lock() {
                        *slot = Some(r);
                    }
                }
            });
        }
    });
    let mut results = Vec::new();
    for (slot, seed) in slots.into_iter().zip(&seeds) {
        let r = slot
            .into_inner()
            .ok()
            .flatten()
            .with_context(|| format!("{name}, seed {seed}: the run did not finish"))??;
        if !c.json {
            show(&r);
            println!();
        }
        results.push(r);
    }
    let s = E::sweep(&results);
    if c.json {
        #[derive(Serialize)]
        struct Sweep<'a, R, S> {
            experiment: &'a str,
            seeds: Vec<u64>,
            results: &'a [R],
            distribution: &'a S,
        }
        let v = Sweep {
            experiment: name,
            seeds: (c.seed..c.seed + c.seeds).collect(),
            results: &results,
            distribution: &s,
        };
        println!("{}", serde_json::to_string(&v)?);
    } else {
        println!(
            "{name} over {} seeds ({}..={}):",
            c.seeds,
            c.seed,
            c.seed + c.seeds - 1
        );
        println!("{s}");
    }
    if let Some(dir) = &c.out {
        write_json(dir, &format!("{name}-sweep"), &s)?;
    }
    Ok(())
}

/// `hoapimit experiment`.
pub(crate) fn run(args: &ExperimentArgs) -> Result<()> {
    match &args.which {
        Which::Push(c) => run_seeds::<push::Push>(c),
        Which::Lift(c) => run_seeds::<lift::Lift>(c),
        Which::Instructors(c) => run_seeds::<instructors::Instructors>(c),
        Which::Multistep(c) => run_seeds::<multistep::Multistep>(c),
        Which::Offsets(c) => run_seeds::<offsets::Offsets>(c),
        Which::All(c) => {
            run_seeds::<push::Push>(c)?;
            run_seeds::<lift::Lift>(c)?;
            run_seeds::<instructors::Instructors>(c)?;
            run_seeds::<multistep::Multistep>(c)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shuffle_is_a_seeded_permutation() {
        let mut a: Vec<u32> = (0..90).collect();
        let mut b = a.clone();
        shuffle(&mut a, 4);
        shuffle(&mut b, 4);
        assert_eq!(a, b, "same seed, same order");
        let mut c: Vec<u32> = (0..90).collect();
        shuffle(&mut c, 5);
        assert_ne!(a, c, "another seed, another order");
        let mut sorted = a.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..90).collect::<Vec<_>>(), "a permutation");
        assert_ne!(a, sorted, "actually shuffled");
    }

    #[test]
    fn the_spread_of_a_sample() {
        let s = spread(&[3.0, 1.0, 2.0, 10.0]).unwrap();
        assert_eq!(
            (s.min, s.median, s.max, s.mean, s.n),
            (1.0, 2.5, 10.0, 4.0, 4)
        );
        assert!(spread(&[]).is_none());
    }

    #[test]
    fn majority_breaks_ties_by_kind_order() {
        let mut m = BTreeMap::new();
        m.insert(ActionKind::LiftTwoHands, 3);
        m.insert(ActionKind::LiftOneHand, 3);
        assert_eq!(majority(&m), Some(ActionKind::LiftOneHand));
        m.insert(ActionKind::LiftTwoHands, 4);
        assert_eq!(majority(&m), Some(ActionKind::LiftTwoHands));
        assert_eq!(majority(&BTreeMap::new()), None);
    }
}
