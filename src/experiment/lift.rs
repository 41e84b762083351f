//! `hoapimit experiment lift` (§IV-B, Figs. 3b and 4): 25 lift demonstrations (a seeded
//! mix, one-handed more often than two-handed), the goal captured at the end, then 40 robot
//! attempts through the pipeline.

use std::collections::BTreeMap;

use anyhow::{Context, Result};
use serde::Serialize;
use sim::ActionKind;

use super::plot::{self, BarPanel, BarsFigure, Curve, CurvesFigure, ForwardMapFigure, XyMap};
use super::{Common, Outcome, Spread, demo_seed, demonstrated, majority, run_pipeline, shuffle};
use imitation::bayes_selector::sparse_histogram::DimKind;
use runtime::Step;
use runtime::{ForwardModelSource, IterationRow};

/// Demonstrations the teacher gives.
pub(crate) const DEMOS: usize = 25;
/// Robot attempts.
pub(crate) const ITERATIONS: u32 = 40;

/// How many of the 25 lifts are two-handed: Binomial(25, 1/3) from the seed, kept within
/// 5..=8 so that one-handed lifts (17–20) outnumber them at least two to one and the prior
/// favours one-handed lifting even when the one-handed demonstrations split over two HMMs —
/// the premise of the paper's experiment (DESIGN.md "The teacher's mix makes the prior") —
/// while the mix still varies from seed to seed.
pub(crate) fn two_handed_count(seed: u64) -> usize {
    let mut rng = imitation::SplitMix64::new(seed ^ 0x4C49_4654);
    let n = (0..DEMOS).filter(|_| rng.next_f64() < 1.0 / 3.0).count();
    n.clamp(5, 8)
}

/// The teacher's script: watch mode, the 25 lifts in a seeded order by the three instructors
/// in turn (now and then the higher-lift variant), the goal key with the box held at chest
/// height after the last, then imitate mode.
pub(crate) fn script(seed: u64) -> Vec<Step> {
    let two = two_handed_count(seed);
    let mut kinds: Vec<ActionKind> = std::iter::repeat_n(ActionKind::LiftTwoHands, two)
        .chain(std::iter::repeat_n(ActionKind::LiftOneHand, DEMOS - two))
        .collect();
    shuffle(&mut kinds, seed ^ 0x4F52_4445);
    let mut rng = imitation::SplitMix64::new(seed ^ 0x5641_5249);
    let mut steps = vec![Step::SetMode(imitation::Mode::Watch)];
    for (i, kind) in kinds.into_iter().enumerate() {
        steps.push(Step::Rest(30));
        steps.push(Step::Demo {
            kind,
            variant: u8::from(rng.next_f64() < 0.15),
            instructor: i % 3,
            seed: demo_seed(seed, i),
            speed: 1.0,
        });
    }
    steps.push(Step::CaptureGoal);
    steps.push(Step::SetMode(imitation::Mode::Imitate));
    steps
}

/// One action's terms in one iteration's decision.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Term {
    pub(crate) action: u32,
    pub(crate) log_prior: f64,
    pub(crate) log_forward: f64,
    pub(crate) forward_model: ForwardModelSource,
}

/// One robot attempt, in the JSON shape plus the breakdown of every action.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Iteration {
    pub(crate) i: u32,
    pub(crate) action: u32,
    /// Hands of the scripted action most of the chosen HMM's demonstrations were.
    pub(crate) hands: Option<u8>,
    pub(crate) forward_model: ForwardModelSource,
    pub(crate) log_prior: f64,
    pub(crate) log_forward: f64,
    pub(crate) success: bool,
    pub(crate) n_human: u64,
    pub(crate) n_robot: u64,
    /// Box height change, m (O_r).
    pub(crate) rise_m: f64,
    pub(crate) terms: Vec<Term>,
    /// How the plan was adapted to the box (absent with `--adapt off`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) adaptation: Option<runtime::AttemptAdaptation>,
}

/// One action the database found.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct LiftAction {
    pub(crate) action: u32,
    pub(crate) demonstrated: BTreeMap<String, usize>,
    pub(crate) hands: Option<u8>,
    pub(crate) attempts: usize,
    pub(crate) successes: usize,
}

/// The result of one seed.
#[derive(Debug, Serialize)]
pub(crate) struct LiftResult {
    pub(crate) experiment: &'static str,
    pub(crate) seed: u64,
    pub(crate) demonstrations: usize,
    pub(crate) two_handed_demonstrations: usize,
    pub(crate) actions_found: usize,
    pub(crate) actions: Vec<LiftAction>,
    /// The first iteration from which the chosen action is two-handed for the rest of the run.
    pub(crate) switch_iteration: Option<u32>,
    /// The first iteration at which the main one-handed action is scored with P_r (the
    /// paper: 14).
    pub(crate) robot_model_from: Option<u32>,
    /// Successes over all iterations, and over the last 10.
    pub(crate) successes: usize,
    pub(crate) last10_two_handed: usize,
    pub(crate) last10_successes: usize,
    pub(crate) iterations: Vec<Iteration>,
    pub(crate) figures: Vec<std::path::PathBuf>,
    pub(crate) log: Option<std::path::PathBuf>,
    pub(crate) wall_s: f64,
    /// Lab time simulated (seconds): `sim_s / wall_s` is the speed against real time.
    pub(crate) sim_s: f64,
}

fn iteration_row(r: &IterationRow, hands: &BTreeMap<u32, Option<u8>>) -> Iteration {
    Iteration {
        i: r.iteration,
        action: r.action,
        hands: hands.get(&r.action).copied().flatten(),
        forward_model: r.forward_model,
        log_prior: r.log_prior,
        log_forward: r.log_forward,
        success: r.success,
        n_human: r.n_human,
        n_robot: r.n_robot,
        rise_m: r.s_end[2] - r.s_start[2],
        terms: r
            .scores
            .iter()
            .map(|s| Term {
                action: s.action,
                log_prior: s.log_prior,
                log_forward: s.log_forward,
                forward_model: s.forward_model,
            })
            .collect(),
        adaptation: r.adaptation.clone(),
    }
}

/// The first iteration from which every chosen action is two-handed.
pub(crate) fn switch_iteration(its: &[Iteration]) -> Option<u32> {
    let last_not_two = its.iter().rposition(|r| r.hands != Some(2));
    match last_not_two {
        None => its.first().map(|r| r.i),
        Some(k) => its.get(k + 1).map(|r| r.i),
    }
}

/// The action with the most demonstrations of `kind` as its majority.
fn main_action(
    by_action: &BTreeMap<u32, BTreeMap<ActionKind, usize>>,
    kind: ActionKind,
) -> Option<u32> {
    by_action
        .iter()
        .filter(|(_, k)| majority(k) == Some(kind))
        .max_by_key(|(a, k)| (k.values().sum::<usize>(), std::cmp::Reverse(**a)))
        .map(|(a, _)| *a)
}

fn score_of(it: &Iteration, action: u32) -> Option<&Term> {
    it.terms.iter().find(|t| t.action == action)
}

/// Runs one seed.
fn run(c: &Common, seed: u64) -> Result<LiftResult> {
    let steps = script(seed);
    let o = run_pipeline(c, "lift", seed, steps, Some(ITERATIONS))?;
    super::check_segments(&o)?;
    let by_action = demonstrated(&o.report, &o.script);
    let hands: BTreeMap<u32, Option<u8>> = by_action
        .iter()
        .map(|(a, k)| (*a, majority(k).map(ActionKind::hands)))
        .collect();
    let iterations: Vec<Iteration> = o
        .report
        .iterations
        .iter()
        .map(|r| iteration_row(r, &hands))
        .collect();
    let one = main_action(&by_action, ActionKind::LiftOneHand);
    let two = main_action(&by_action, ActionKind::LiftTwoHands);
    let robot_model_from = one.and_then(|a| {
        iterations
            .iter()
            .find(|it| {
                score_of(it, a).is_some_and(|t| t.forward_model == ForwardModelSource::Robot)
            })
            .map(|it| it.i)
    });
    let actions: Vec<LiftAction> = by_action
        .iter()
        .map(|(&a, k)| LiftAction {
            action: a,
            demonstrated: k.iter().map(|(k, n)| (k.name().into(), *n)).collect(),
            hands: hands.get(&a).copied().flatten(),
            attempts: iterations.iter().filter(|r| r.action == a).count(),
            successes: iterations
                .iter()
                .filter(|r| r.action == a && r.success)
                .count(),
        })
        .collect();
    let last10: Vec<&Iteration> = iterations.iter().rev().take(10).collect();
    let mut figures = Vec::new();
    if let Some(dir) = &c.out {
        figures = draw(dir, seed, &o, &iterations, one, two, &hands)?;
    }
    let result = LiftResult {
        experiment: <Lift as super::Experiment>::NAME,
        seed,
        demonstrations: o.script.len(),
        two_handed_demonstrations: o
            .script
            .iter()
            .filter(|k| **k == ActionKind::LiftTwoHands)
            .count(),
        actions_found: by_action.len(),
        actions,
        switch_iteration: switch_iteration(&iterations),
        robot_model_from,
        successes: iterations.iter().filter(|r| r.success).count(),
        last10_two_handed: last10.iter().filter(|r| r.hands == Some(2)).count(),
        last10_successes: last10.iter().filter(|r| r.success).count(),
        iterations,
        figures,
        log: o.log.clone(),
        wall_s: o.wall_s,
        sim_s: o.sim_s,
    };
    if let Some(dir) = &c.out {
        super::write_json(dir, &format!("lift-seed{seed}"), &result)?;
    }
    Ok(result)
}

fn label(action: u32, hands: &BTreeMap<u32, Option<u8>>) -> String {
    match hands.get(&action).copied().flatten() {
        Some(1) => format!("a{action} one-hand"),
        Some(2) => format!("a{action} two-hand"),
        _ => format!("a{action}"),
    }
}

/// Figs. 4a, 4b and 3b of one seed.
fn draw(
    dir: &std::path::Path,
    seed: u64,
    o: &Outcome,
    its: &[Iteration],
    one: Option<u32>,
    two: Option<u32>,
    hands: &BTreeMap<u32, Option<u8>>,
) -> Result<Vec<std::path::PathBuf>> {
    let mut files = Vec::new();
    // Fig. 4a: the total log likelihood (ln prior + ln forward) of the two main actions.
    let curves: Vec<Curve> = [one, two]
        .into_iter()
        .flatten()
        .map(|a| {
            let points: Vec<(f64, f64)> = its
                .iter()
                .filter_map(|it| {
                    score_of(it, a).map(|t| (f64::from(it.i), t.log_prior + t.log_forward))
                })
                .collect();
            let marks = its
                .iter()
                .filter(|it| it.action == a)
                .filter_map(|it| {
                    score_of(it, a)
                        .map(|t| (f64::from(it.i), t.log_prior + t.log_forward, it.success))
                })
                .collect();
            Curve {
                label: label(a, hands),
                points,
                marks,
            }
        })
        .collect();
    let switch = switch_iteration(its);
    let fig = CurvesFigure {
        title: format!(
            "Fig. 4a: ln P(a | s_t, s_G) + ln P(s_G | a, s_t) over iterations (seed {seed})"
        ),
        x_label: "iteration".into(),
        y_label: "total log likelihood".into(),
        curves,
        marker: switch.map(|s| (f64::from(s), format!("two hands from {s}"))),
        note: "circles: the chosen action's attempts (filled = the box reached the goal)".into(),
    };
    files.extend(plot::save(&fig, dir, &format!("lift-seed{seed}-fig4a"))?);

    // Fig. 4b: the breakdown at the first and the last iteration.
    let panel = |it: &Iteration| BarPanel {
        title: format!("iteration {}", it.i),
        bars: it
            .terms
            .iter()
            .map(|t| (label(t.action, hands), t.log_prior, t.log_forward))
            .collect(),
    };
    if let (Some(first), Some(last)) = (its.first(), its.last()) {
        let fig = BarsFigure {
            title: format!(
                "Fig. 4b: ln prior (black) and ln forward model (grey) per action (seed {seed})"
            ),
            panels: vec![panel(first), panel(last)],
        };
        files.extend(plot::save(&fig, dir, &format!("lift-seed{seed}-fig4b"))?);
    }

    // Fig. 3b: the lift's forward models, side view (X forward, Z up), from the start cell.
    let forward = o.model.selector().forward();
    let xz = forward
        .outcome_grid()
        .project(&[0, 2])
        .context("projecting the outcome grid onto X-Z")?;
    let cell_cm = match xz.specs().first().map(|d| &d.kind) {
        Some(DimKind::Linear { width, .. }) => 100.0 * width,
        other => anyhow::bail!("the outcome grid's X is not a linear dimension: {other:?}"),
    };
    let mut maps = Vec::new();
    if let Some(start) = o.report.iterations.first().map(|r| r.s_start) {
        for (name, table) in [("P_h", forward.human()), ("P_r", forward.robot())] {
            let Ok(cond) = table.condition_cell(&start) else {
                continue;
            };
            for a in [one, two].into_iter().flatten() {
                if let Ok(h) = table.marginal(cond, a, &[0, 2]) {
                    let cells = h
                        .iter_normalized()?
                        .map(|(k, p)| {
                            let c = xz.centre(k);
                            (100.0 * c[0], 100.0 * c[1], p)
                        })
                        .collect();
                    maps.push(XyMap {
                        label: format!(
                            "{name} {} ({} samples)",
                            label(a, hands),
                            table.samples(cond, a)
                        ),
                        cells,
                    });
                }
            }
        }
    }
    let fig = ForwardMapFigure {
        title: format!("Fig. 3b: where the box ends up after a lift, X-Z (seed {seed})"),
        x_label: "X (cm, forward)".into(),
        y_label: "Z (cm, up)".into(),
        cell_cm,
        negate_horizontal: false,
        maps,
    };
    files.extend(plot::save(&fig, dir, &format!("lift-seed{seed}-fig3b"))?);
    Ok(files)
}

/// The one-screen summary of a seed.
fn show(r: &LiftResult) {
    println!(
        "experiment lift (seed {}): {} demonstrations ({} two-handed), {} actions found, \
         {:.1} s for {:.0} s of lab time ({:.0}× real time)",
        r.seed,
        r.demonstrations,
        r.two_handed_demonstrations,
        r.actions_found,
        r.wall_s,
        r.sim_s,
        super::real_time_factor(r.sim_s, r.wall_s)
    );
    println!("  action  hands  demonstrated                          tries  ok");
    for a in &r.actions {
        let demo = super::demo_list(&a.demonstrated);
        println!(
            "  {:>6}  {:>5}  {:<36}  {:>5}  {:>2}",
            a.action,
            a.hands.map_or("?".into(), |h| h.to_string()),
            demo,
            a.attempts,
            a.successes
        );
    }
    println!(
        "switch to two hands at iteration {}; the one-hand action scored with P_r from \
         iteration {}; {}/{} successes, last 10: {} two-handed, {} successes",
        r.switch_iteration
            .map_or("— (none)".into(), |i| i.to_string()),
        r.robot_model_from
            .map_or("— (never)".into(), |i| i.to_string()),
        r.successes,
        r.iterations.len(),
        r.last10_two_handed,
        r.last10_successes
    );
    println!("  iter  action  hands  model  n_h  n_r  ln prior  ln forward  rise (m)  success");
    for it in &r.iterations {
        println!(
            "  {:>4}  {:>6}  {:>5}  {:<5} {:>4} {:>4}  {:>8.3}  {:>10.3}  {:>8.3}  {}",
            it.i,
            it.action,
            it.hands.map_or("?".into(), |h| h.to_string()),
            it.forward_model,
            it.n_human,
            it.n_robot,
            it.log_prior,
            it.log_forward,
            it.rise_m,
            if it.success { "yes" } else { "no" }
        );
    }
    super::print_outputs(&r.figures, r.log.as_deref());
}

/// The distribution over seeds.
#[derive(Debug, Serialize)]
pub(crate) struct LiftSweep {
    pub(crate) seeds: usize,
    /// Seeds whose run switched to two hands within the 40 iterations and whose last 10
    /// iterations are mostly (≥ 6) two-handed: the paper's result.
    pub(crate) paper_result: usize,
    pub(crate) switch_iteration: Option<Spread>,
    pub(crate) no_switch: usize,
    pub(crate) robot_model_from: Option<Spread>,
    pub(crate) actions_found: Option<Spread>,
    pub(crate) success_rate: Option<Spread>,
    pub(crate) last10_success_rate: Option<Spread>,
    pub(crate) wall_s: Option<Spread>,
    /// Simulated over wall time per seed.
    pub(crate) real_time_factor: Option<Spread>,
}

impl std::fmt::Display for LiftSweep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "  switched to two hands and mostly two-handed in the last 10: {}/{} seeds",
            self.paper_result, self.seeds
        )?;
        let rows = [
            ("switch iteration", &self.switch_iteration),
            (
                "one-hand action on P_r from iteration",
                &self.robot_model_from,
            ),
            ("actions found", &self.actions_found),
            ("success rate (40 iterations)", &self.success_rate),
            ("success rate (last 10)", &self.last10_success_rate),
            ("wall time per seed (s)", &self.wall_s),
            ("times real time (sim_s / wall_s)", &self.real_time_factor),
        ];
        if super::write_spread_rows(f, &rows)? {
            writeln!(f)?;
        }
        write!(f, "  seeds without a switch: {}", self.no_switch)
    }
}

/// Summarises several seeds.
fn sweep(rs: &[LiftResult]) -> LiftSweep {
    let opt = |f: &dyn Fn(&LiftResult) -> Option<f64>| {
        super::spread(&rs.iter().filter_map(f).collect::<Vec<_>>())
    };
    LiftSweep {
        seeds: rs.len(),
        paper_result: rs
            .iter()
            .filter(|r| r.switch_iteration.is_some() && r.last10_two_handed >= 6)
            .count(),
        switch_iteration: opt(&|r| r.switch_iteration.map(f64::from)),
        no_switch: rs.iter().filter(|r| r.switch_iteration.is_none()).count(),
        robot_model_from: opt(&|r| r.robot_model_from.map(f64::from)),
        actions_found: opt(&|r| Some(r.actions_found as f64)),
        success_rate: opt(&|r| {
            (!r.iterations.is_empty()).then(|| r.successes as f64 / r.iterations.len() as f64)
        }),
        last10_success_rate: opt(&|r| Some(r.last10_successes as f64 / 10.0)),
        wall_s: opt(&|r| Some(r.wall_s)),
        real_time_factor: opt(&|r| Some(super::real_time_factor(r.sim_s, r.wall_s))),
    }
}

/// The experiment, for [`super::run_seeds`].
pub(crate) struct Lift;

impl super::Experiment for Lift {
    const NAME: &'static str = "lift";
    type Result = LiftResult;
    type Sweep = LiftSweep;
    fn run(c: &Common, seed: u64) -> Result<LiftResult> {
        run(c, seed)
    }
    fn show(r: &LiftResult) {
        show(r);
    }
    fn sweep(rs: &[LiftResult]) -> LiftSweep {
        sweep(rs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn it(i: u32, hands: Option<u8>) -> Iteration {
        Iteration {
            i,
            action: 0,
            hands,
            forward_model: ForwardModelSource::Human,
            log_prior: -1.0,
            log_forward: -1.0,
            success: false,
            n_human: 0,
            n_robot: 0,
            rise_m: 0.0,
            terms: Vec::new(),
            adaptation: None,
        }
    }

    #[test]
    fn the_switch_is_the_start_of_the_final_two_handed_run() {
        let h = |v: &[u8]| -> Vec<Iteration> {
            v.iter()
                .enumerate()
                .map(|(k, &x)| it(k as u32 + 1, Some(x)))
                .collect()
        };
        assert_eq!(switch_iteration(&h(&[1, 1, 2, 2])), Some(3));
        assert_eq!(switch_iteration(&h(&[1, 2, 1, 2, 2])), Some(4));
        assert_eq!(switch_iteration(&h(&[2, 2])), Some(1));
        assert_eq!(switch_iteration(&h(&[2, 1])), None);
        assert_eq!(switch_iteration(&[]), None);
        assert_eq!(switch_iteration(&[it(1, Some(2)), it(2, None)]), None);
    }

    #[test]
    fn the_lift_script_favours_one_hand_and_varies_with_the_seed() {
        let mut counts = Vec::new();
        for seed in 0..20 {
            let kinds = crate::session::kinds(&script(seed));
            assert_eq!(kinds.len(), DEMOS);
            let two = kinds
                .iter()
                .filter(|k| **k == ActionKind::LiftTwoHands)
                .count();
            assert_eq!(two, two_handed_count(seed));
            assert!((5..=8).contains(&two), "seed {seed}: {two}");
            counts.push(two);
            let s = script(seed);
            assert!(matches!(s[s.len() - 2], Step::CaptureGoal));
            assert_eq!(s.last(), Some(&Step::SetMode(imitation::Mode::Imitate)));
        }
        counts.dedup();
        assert!(counts.len() > 3, "the mix varies: {counts:?}");
    }
}
