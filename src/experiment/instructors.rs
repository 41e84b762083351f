//! `hoapimit experiment instructors` (§IV-C, Fig. 5): two instructors with different
//! styles (the roster's brisk "ana" and slow, elbows-high "ben") each show the one-hand
//! pickup at two speeds; the gesture database must put all four in one action, and the
//! Viterbi paths of the four under that action's HMM are drawn.

use std::collections::BTreeMap;
use vocabulary::ActionId;

use anyhow::{Context, Result};
use serde::Serialize;
use sim::ActionKind;

use super::plot::{self, PathsFigure, StatePath};
use super::{Common, Spread, demo_seed, run_pipeline, shuffle};
use runtime::Step;

/// Factors on each instructor's own pace: a slower and a quicker demonstration.
pub(crate) const SPEEDS: [f64; 2] = [0.85, 1.15];
/// Roster indices of the two instructors.
pub(crate) const INSTRUCTORS: [usize; 2] = [0, 1];

/// One demonstration of the script.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Shown {
    pub(crate) instructor: usize,
    pub(crate) speed: f64,
}

/// The four demonstrations in a seeded order.
pub(crate) fn shown(seed: u64) -> Vec<Shown> {
    let mut v: Vec<Shown> = INSTRUCTORS
        .iter()
        .flat_map(|&instructor| SPEEDS.iter().map(move |&speed| Shown { instructor, speed }))
        .collect();
    shuffle(&mut v, seed ^ 0x494E_5354);
    v
}

/// The teacher's script: watch mode, the four one-hand pickups with rests, the idle key.
pub(crate) fn script(seed: u64) -> Vec<Step> {
    let mut steps = vec![Step::SetMode(imitation::Mode::Watch)];
    for (i, s) in shown(seed).into_iter().enumerate() {
        steps.push(Step::Rest(30));
        steps.push(Step::Demo {
            kind: ActionKind::LiftOneHand,
            variant: 0,
            instructor: s.instructor,
            seed: demo_seed(seed, i),
            speed: s.speed,
        });
    }
    steps.push(Step::Rest(30));
    steps.push(Step::SetMode(imitation::Mode::Idle));
    steps
}

/// One demonstration's Viterbi path.
#[derive(Debug, Serialize)]
pub(crate) struct Path {
    pub(crate) instructor: String,
    pub(crate) speed_factor: f64,
    /// The action it was assigned to.
    pub(crate) action: u32,
    pub(crate) frames: usize,
    pub(crate) duration_s: f64,
    /// Viterbi log-probability per frame under the main action's HMM.
    pub(crate) log_prob_per_frame: f64,
    /// (state 1..=N, frames) runs of the Viterbi path under the main action's HMM.
    pub(crate) runs: Vec<(usize, usize)>,
    #[serde(skip)]
    pub(crate) states: Vec<usize>,
}

/// The result of one seed.
#[derive(Debug, Serialize)]
pub(crate) struct InstructorsResult {
    pub(crate) experiment: &'static str,
    pub(crate) seed: u64,
    pub(crate) demonstrations: usize,
    pub(crate) actions_found: usize,
    /// All four assigned to one action.
    pub(crate) same_action: bool,
    /// The action with the most of them, whose HMM scores the paths.
    pub(crate) main_action: u32,
    pub(crate) paths: Vec<Path>,
    pub(crate) figures: Vec<std::path::PathBuf>,
    pub(crate) log: Option<std::path::PathBuf>,
    pub(crate) wall_s: f64,
    /// Lab time simulated (seconds): `sim_s / wall_s` is the speed against real time.
    pub(crate) sim_s: f64,
}

/// Runs one seed.
fn run(c: &Common, seed: u64) -> Result<InstructorsResult> {
    let o = run_pipeline(c, "instructors", seed, script(seed), None)?;
    super::check_segments(&o)?;
    let labels: Vec<u32> = o.report.segments.iter().map(|s| s.action).collect();
    let mut counts: BTreeMap<u32, usize> = BTreeMap::new();
    for &l in &labels {
        *counts.entry(l).or_default() += 1;
    }
    let main_action = counts
        .iter()
        .max_by_key(|(a, n)| (**n, std::cmp::Reverse(**a)))
        .map(|(a, _)| *a)
        .context("no demonstration was learned")?;
    let db = o.model.actions();
    let main = db.action(ActionId(main_action))?;
    let frame_dt = pipeline::FRAME_PERIOD_NS as f64 * 1e-9;
    // Demonstration i is the k-th sequence assigned to its action (assignment order).
    let mut next: BTreeMap<u32, usize> = BTreeMap::new();
    let roster = sim::Instructor::roster();
    let mut paths = Vec::new();
    for (s, &action) in shown(seed).iter().zip(&labels) {
        let k = next.entry(action).or_default();
        let seq = db
            .action(ActionId(action))?
            .sequences
            .get(*k)
            .with_context(|| format!("action {action} keeps no sequence #{k}"))?;
        *k += 1;
        let v = main.hmm.viterbi(seq)?;
        let states: Vec<usize> = v.states.iter().map(|s| s + 1).collect();
        paths.push(Path {
            instructor: roster[s.instructor].name.clone(),
            speed_factor: s.speed,
            action,
            frames: seq.len(),
            duration_s: seq.len() as f64 * frame_dt,
            log_prob_per_frame: v.log_prob / seq.len().max(1) as f64,
            runs: v
                .run_lengths()
                .into_iter()
                .map(|(s, n)| (s + 1, n))
                .collect(),
            states,
        });
    }
    let mut figures = Vec::new();
    if let Some(dir) = &c.out {
        let fig = PathsFigure {
            title: format!(
                "Fig. 5: Viterbi paths of the one-hand pickup, 2 instructors × 2 speeds (seed {seed})"
            ),
            n_states: main.hmm.n_states(),
            paths: paths
                .iter()
                .map(|p| StatePath {
                    label: format!(
                        "{} ×{:.2} ({:.2} s, action {})",
                        p.instructor, p.speed_factor, p.duration_s, p.action
                    ),
                    frame_dt,
                    states: p.states.clone(),
                })
                .collect(),
        };
        figures.extend(plot::save(
            &fig,
            dir,
            &format!("instructors-seed{seed}-fig5"),
        )?);
    }
    let result = InstructorsResult {
        experiment: <Instructors as super::Experiment>::NAME,
        seed,
        demonstrations: labels.len(),
        actions_found: counts.len(),
        same_action: counts.len() == 1,
        main_action,
        paths,
        figures,
        log: o.log,
        wall_s: o.wall_s,
        sim_s: o.sim_s,
    };
    if let Some(dir) = &c.out {
        super::write_json(dir, &format!("instructors-seed{seed}"), &result)?;
    }
    Ok(result)
}

/// The one-screen summary of a seed.
fn show(r: &InstructorsResult) {
    println!(
        "experiment instructors (seed {}): {} one-hand pickups, {} action(s) found; all the \
         same action: {}; {:.1} s for {:.0} s of lab time ({:.0}× real time)",
        r.seed,
        r.demonstrations,
        r.actions_found,
        if r.same_action { "yes" } else { "no" },
        r.wall_s,
        r.sim_s,
        super::real_time_factor(r.sim_s, r.wall_s)
    );
    println!("  instructor  speed  action  frames  ln p / frame  Viterbi path (state×frames)");
    for p in &r.paths {
        let runs: Vec<String> = p.runs.iter().map(|(s, n)| format!("{s}×{n}")).collect();
        println!(
            "  {:<10}  ×{:.2}  {:>6}  {:>6}  {:>12.3}  {}",
            p.instructor,
            p.speed_factor,
            p.action,
            p.frames,
            p.log_prob_per_frame,
            runs.join(" ")
        );
    }
    super::print_outputs(&r.figures, r.log.as_deref());
}

/// The distribution over seeds.
#[derive(Debug, Serialize)]
pub(crate) struct InstructorsSweep {
    pub(crate) seeds: usize,
    pub(crate) same_action: usize,
    pub(crate) actions_found: Option<Spread>,
    pub(crate) wall_s: Option<Spread>,
    /// Simulated over wall time per seed.
    pub(crate) real_time_factor: Option<Spread>,
}

impl std::fmt::Display for InstructorsSweep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "  all four in one action: {}/{} seeds",
            self.same_action, self.seeds
        )?;
        if let Some(s) = &self.actions_found {
            writeln!(f, "  actions found: {s}")?;
        }
        if let Some(s) = &self.wall_s {
            writeln!(f, "  wall time per seed (s): {s}")?;
        }
        if let Some(s) = &self.real_time_factor {
            write!(f, "  times real time (sim_s / wall_s): {s}")?;
        }
        Ok(())
    }
}

/// Summarises several seeds.
fn sweep(rs: &[InstructorsResult]) -> InstructorsSweep {
    InstructorsSweep {
        seeds: rs.len(),
        same_action: rs.iter().filter(|r| r.same_action).count(),
        actions_found: super::spread(
            &rs.iter()
                .map(|r| r.actions_found as f64)
                .collect::<Vec<_>>(),
        ),
        wall_s: super::spread(&rs.iter().map(|r| r.wall_s).collect::<Vec<_>>()),
        real_time_factor: super::spread(
            &rs.iter()
                .map(|r| super::real_time_factor(r.sim_s, r.wall_s))
                .collect::<Vec<_>>(),
        ),
    }
}

/// The experiment, for [`super::run_seeds`].
pub(crate) struct Instructors;

impl super::Experiment for Instructors {
    const NAME: &'static str = "instructors";
    type Result = InstructorsResult;
    type Sweep = InstructorsSweep;
    fn run(c: &Common, seed: u64) -> Result<InstructorsResult> {
        run(c, seed)
    }
    fn show(r: &InstructorsResult) {
        show(r);
    }
    fn sweep(rs: &[InstructorsResult]) -> InstructorsSweep {
        sweep(rs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_instructors_at_two_speeds_each() {
        let s = shown(9);
        assert_eq!(s.len(), 4);
        for i in INSTRUCTORS {
            let mut speeds: Vec<f64> = s
                .iter()
                .filter(|x| x.instructor == i)
                .map(|x| x.speed)
                .collect();
            speeds.sort_by(f64::total_cmp);
            assert_eq!(speeds, SPEEDS.to_vec());
        }
        assert_eq!(
            crate::session::kinds(&script(9)),
            vec![ActionKind::LiftOneHand; 4]
        );
    }
}
