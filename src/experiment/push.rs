//! `hoapimit experiment push` (§IV-A, Fig. 3a): 30 pushes forward, 30 left, 30 right, in a
//! seeded order, every one from the same start; the gesture database clusters them online
//! and each action's human forward model P_h is marginalised onto X-Y (Eq. 4).

use std::collections::BTreeMap;
use vocabulary::ActionId;

use anyhow::{Context, Result};
use serde::Serialize;
use sim::ActionKind;

use super::plot::{self, ForwardMapFigure, XyMap};
use super::{Common, Spread, demonstrated, run_pipeline, shuffle, spread};
use crate::eval;
use imitation::bayes_selector::sparse_histogram;
use runtime::Step;

/// Pushes of each kind.
pub(crate) const PER_KIND: usize = 30;
const KINDS: [ActionKind; 3] = [
    ActionKind::PushForward,
    ActionKind::PushLeft,
    ActionKind::PushRight,
];

/// The teacher's script: watch mode, 90 pushes by one instructor in a seeded order with a
/// rest (box put back at its start) before each, then the idle key.
pub(crate) fn script(seed: u64) -> Vec<Step> {
    let mut kinds: Vec<ActionKind> = KINDS
        .iter()
        .flat_map(|&k| std::iter::repeat_n(k, PER_KIND))
        .collect();
    shuffle(&mut kinds, seed ^ 0x5055_5348);
    super::one_instructor_script(kinds, seed)
}

/// One action the database found.
#[derive(Debug, Serialize)]
pub(crate) struct PushAction {
    pub(crate) action: u32,
    /// Scripted kinds of the demonstrations assigned to it.
    pub(crate) demonstrated: BTreeMap<String, usize>,
    /// The kind it was matched to (best one-to-one matching).
    pub(crate) matched: Option<String>,
    /// n_h at the start state.
    pub(crate) samples: u64,
    /// Mean end position of the box, cm (O_h scaled to the robot, relative to its start).
    pub(crate) mean_end_cm: [f64; 2],
    /// P_h marginalised onto X-Y: (x cm, y cm, probability), 1 cm cells.
    pub(crate) forward_xy: Vec<(f64, f64, f64)>,
}

/// The result of one seed.
#[derive(Debug, Serialize)]
pub(crate) struct PushResult {
    pub(crate) experiment: &'static str,
    pub(crate) seed: u64,
    pub(crate) demonstrations: usize,
    pub(crate) actions_found: usize,
    pub(crate) labelled_correctly: usize,
    /// Scripted kind of each demonstration, in order.
    pub(crate) script: Vec<String>,
    /// The action each demonstration was assigned to, in order.
    pub(crate) labels: Vec<u32>,
    pub(crate) actions: Vec<PushAction>,
    pub(crate) cell_cm: f64,
    pub(crate) figures: Vec<std::path::PathBuf>,
    pub(crate) log: Option<std::path::PathBuf>,
    pub(crate) wall_s: f64,
    /// Lab time simulated (seconds): `sim_s / wall_s` is the speed against real time.
    pub(crate) sim_s: f64,
}

/// Runs one seed.
fn run(c: &Common, seed: u64) -> Result<PushResult> {
    let o = run_pipeline(c, "push", seed, script(seed), None)?;
    super::check_segments(&o)?;
    let labels: Vec<u32> = o.report.segments.iter().map(|s| s.action).collect();
    let found: BTreeMap<usize, u32> = labels.iter().copied().enumerate().collect();
    let truth: BTreeMap<usize, i64> = o
        .script
        .iter()
        .enumerate()
        .map(|(i, k)| (i, *k as i64))
        .collect();
    let agreement = eval::agreement(&found, &truth);
    let by_action = demonstrated(&o.report, &o.script);

    let forward = o.model.selector().forward();
    let table = forward.human();
    let xy_grid = forward
        .outcome_grid()
        .project(&[0, 1])
        .context("projecting the outcome grid onto X-Y")?;
    let cell_cm = match xy_grid.specs().first().map(|d| &d.kind) {
        Some(sparse_histogram::DimKind::Linear { width, .. }) => 100.0 * width,
        other => anyhow::bail!("the outcome grid's X is not a linear dimension: {other:?}"),
    };
    let start = o
        .report
        .segments
        .first()
        .and_then(|s| s.s_start)
        .context("the first push has no start state")?;
    let condition = table
        .condition_cell(&start)
        .context("the start state's condition cell")?;
    let mut actions = Vec::new();
    for (&action, kinds) in &by_action {
        let mut cells = Vec::new();
        if let Ok(h) = table.marginal(condition, action, &[0, 1]) {
            for (key, p) in h.iter_normalized()? {
                let centre = xy_grid.centre(key);
                cells.push((100.0 * centre[0], 100.0 * centre[1], p));
            }
        }
        let ends: Vec<[f64; 9]> = o
            .report
            .segments
            .iter()
            .filter(|s| s.action == action)
            .filter_map(|s| s.s_end)
            .collect();
        let n = ends.len().max(1) as f64;
        let mean_end_cm = [
            100.0 * ends.iter().map(|e| e[0]).sum::<f64>() / n,
            100.0 * ends.iter().map(|e| e[1]).sum::<f64>() / n,
        ];
        let matched = agreement
            .matching
            .get(&action)
            .and_then(|&k| KINDS.iter().find(|&&x| x as i64 == k))
            .map(|k| k.name().to_string());
        actions.push(PushAction {
            action,
            demonstrated: kinds.iter().map(|(k, n)| (k.name().into(), *n)).collect(),
            matched,
            samples: forward.samples(condition, ActionId(action)).0,
            mean_end_cm,
            forward_xy: cells,
        });
    }
    let mut figures = Vec::new();
    if let Some(dir) = &c.out {
        let fig = ForwardMapFigure {
            title: format!(
                "Fig. 3a: P_h(X, Y | a, s_0) of the {} push actions (seed {seed})",
                actions.len()
            ),
            x_label: "Y (cm, left ←→ right)".into(),
            y_label: "X (cm, forward)".into(),
            cell_cm,
            // Top-down, X (forward) up the page and Y (left) to the left, as seen from
            // above behind the teacher: the horizontal axis is −Y.
            negate_horizontal: true,
            maps: actions
                .iter()
                .map(|a| XyMap {
                    label: format!(
                        "action {} ({})",
                        a.action,
                        a.matched.as_deref().unwrap_or("unmatched")
                    ),
                    cells: a.forward_xy.iter().map(|&(x, y, p)| (-y, x, p)).collect(),
                })
                .collect(),
        };
        figures.extend(plot::save(&fig, dir, &format!("push-seed{seed}-fig3a"))?);
    }
    let result = PushResult {
        experiment: <Push as super::Experiment>::NAME,
        seed,
        demonstrations: o.script.len(),
        actions_found: by_action.len(),
        labelled_correctly: agreement.labelled_correctly,
        script: o.script.iter().map(|k| k.name().to_string()).collect(),
        labels,
        actions,
        cell_cm,
        figures,
        log: o.log,
        wall_s: o.wall_s,
        sim_s: o.sim_s,
    };
    if let Some(dir) = &c.out {
        super::write_json(dir, &format!("push-seed{seed}"), &result)?;
    }
    Ok(result)
}

/// The one-screen summary of a seed.
fn show(r: &PushResult) {
    println!(
        "experiment push (seed {}): {} demonstrations, {} actions found, {}/{} labelled \
         correctly, {:.1} s for {:.0} s of lab time ({:.0}× real time)",
        r.seed,
        r.demonstrations,
        r.actions_found,
        r.labelled_correctly,
        r.demonstrations,
        r.wall_s,
        r.sim_s,
        super::real_time_factor(r.sim_s, r.wall_s)
    );
    println!("  action  demonstrated                        matched        n_h  mean end (cm)");
    for a in &r.actions {
        let demo = super::demo_list(&a.demonstrated);
        println!(
            "  {:>6}  {:<34}  {:<13}  {:>3}  X {:+6.2}  Y {:+6.2}",
            a.action,
            demo,
            a.matched.as_deref().unwrap_or("—"),
            a.samples,
            a.mean_end_cm[0],
            a.mean_end_cm[1]
        );
    }
    super::print_outputs(&r.figures, r.log.as_deref());
}

/// The distribution over seeds.
#[derive(Debug, Serialize)]
pub(crate) struct PushSweep {
    pub(crate) seeds: usize,
    /// Seeds with 3 actions and all 90 labelled correctly (the paper's result).
    pub(crate) all_correct: usize,
    pub(crate) actions_found: Option<Spread>,
    pub(crate) labelled_correctly: Option<Spread>,
    pub(crate) wall_s: Option<Spread>,
    /// Simulated over wall time per seed.
    pub(crate) real_time_factor: Option<Spread>,
}

impl std::fmt::Display for PushSweep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "  3 actions and all 90 labelled correctly: {}/{} seeds",
            self.all_correct, self.seeds
        )?;
        if let Some(s) = &self.actions_found {
            writeln!(f, "  actions found: {s}")?;
        }
        if let Some(s) = &self.labelled_correctly {
            writeln!(f, "  labelled correctly: {s}")?;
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
fn sweep(rs: &[PushResult]) -> PushSweep {
    let col = |f: &dyn Fn(&PushResult) -> f64| spread(&rs.iter().map(f).collect::<Vec<_>>());
    PushSweep {
        seeds: rs.len(),
        all_correct: rs
            .iter()
            .filter(|r| r.actions_found == 3 && r.labelled_correctly == r.demonstrations)
            .count(),
        actions_found: col(&|r| r.actions_found as f64),
        labelled_correctly: col(&|r| r.labelled_correctly as f64),
        wall_s: col(&|r| r.wall_s),
        real_time_factor: col(&|r| super::real_time_factor(r.sim_s, r.wall_s)),
    }
}

/// The experiment, for [`super::run_seeds`].
pub(crate) struct Push;

impl super::Experiment for Push {
    const NAME: &'static str = "push";
    type Result = PushResult;
    type Sweep = PushSweep;
    fn run(c: &Common, seed: u64) -> Result<PushResult> {
        run(c, seed)
    }
    fn show(r: &PushResult) {
        show(r);
    }
    fn sweep(rs: &[PushResult]) -> PushSweep {
        sweep(rs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_script_has_thirty_of_each_push_in_a_seeded_order() {
        let a = crate::session::kinds(&script(3));
        assert_eq!(a.len(), 90);
        for k in KINDS {
            assert_eq!(a.iter().filter(|&&x| x == k).count(), PER_KIND, "{k:?}");
        }
        assert_eq!(a, crate::session::kinds(&script(3)));
        assert_ne!(a, crate::session::kinds(&script(4)));
        let s = script(3);
        assert_eq!(s.first(), Some(&Step::SetMode(imitation::Mode::Watch)));
        assert_eq!(s.last(), Some(&Step::SetMode(imitation::Mode::Idle)));
    }
}
