//! `hoapimit experiment multistep`: a task that needs the state-sequence model P(s_{t+1} | s_t)
//! (Fig. 1, §III-A), which the paper describes but does not show. The goal is the box pushed
//! forward on the left of the table ([`GOAL`]), where no single demonstrated push gets it: the
//! teacher pushes the box left from its start, then, the box left where that push put it,
//! forward from there; a few such pairs, and a couple of single pushes to the right from the
//! start, which lead away from the goal. Given only the goal, the robot's first decision from
//! the start aims at a subgoal — the first step of the most probable demonstrated path
//! start → pushed left → goal — and the next decision is made from the state its push left,
//! without a reset, aiming at the goal itself.
//!
//! Why not the example, push to the edge and then lift: measured, the teacher's
//! two-handed lift cannot reach its box a full push aside (`sim::teacher` tests), and two
//! pushes to the left do not work either — the teacher's second push moves its box only
//! 1–1.6 cm more (its reach), into the same condition cell, and the robot's single push
//! already lands beyond both (4.8–9.1 cm against the teacher's 3.7–4.7 cm).

use std::collections::BTreeMap;

use anyhow::Result;
use imitation::bayes_selector::sparse_histogram::Discretizer;
use imitation::bayes_selector::{Collapse, Target};
use serde::Serialize;
use sim::ActionKind;

mod figure;
mod sweep;

use super::{Common, Outcome, demo_seed, run_pipeline_with};
use figure::draw;
use runtime::Step;
use runtime::{ForwardModelSource, IterationRow};
pub(crate) use sweep::MultistepSweep;
use sweep::sweep;

/// Pairs the teacher shows: a push to the left from the start, then a push forward from
/// where it left the box (start → pushed aside → goal).
pub(crate) const PAIRS: usize = 4;
/// Single pushes to the right from the start, shown after the pairs (so that no goal's prior
/// counts them: they precede no demonstration that ends in the goal).
pub(crate) const SINGLES: usize = 2;
/// Robot attempts.
pub(crate) const ATTEMPTS: u32 = 12;
/// The goal, m from the box's start (O_h normalised = O_r): forward and to the left, where
/// the teacher's pairs end (measured: X 5.6–14.2 cm, Y 2.3–6.5 cm over seeds 1–8). The
/// teacher puts its box there and presses the goal key.
pub(crate) const GOAL: [f64; 3] = [0.095, 0.045, 0.0];
/// Half-widths of the goal region, m: X ± 5 cm, Y ± 3 cm (Z ± 5 cm as in the lift). It holds
/// every measured end of a pair, and neither the start (X within ± 2.25 cm: the reset noise)
/// nor where the push to the left leaves the box (X about −1 cm).
pub(crate) const GOAL_HALF_WIDTH: [f64; 2] = [0.05, 0.03];
/// The Y bins of this task's condition grid (s_t of P_h, P_r, the prior and the state
/// sequence), m: [−3.25, 3.25) cm holds the start with its reset noise (σ 9 mm, cut at 2.5σ:
/// ± 2.25 cm), [3.25, 9.75) cm where the teacher's push to the left ends (3.7–4.7 cm) and
/// where the robot's does (4.8–9.1 cm: its box is the same physical box, so relative to its
/// body it is 3.5× larger and its hand meets it earlier). On the default 5 cm grid the two
/// pushes land in different cells, and the robot would never reach the teacher's subgoal.
pub(crate) const GRID_Y: (f64, f64) = (-0.0325, 0.065);

/// The learner's settings for this task: the defaults of every experiment (seeded), with
/// [`GRID_Y`] for the condition grid's Y and the goal region of [`GOAL_HALF_WIDTH`].
pub(crate) fn config(seed: u64) -> Result<imitation::Config> {
    let base = imitation::Config::default();
    let mut grid = Discretizer::builder();
    for (d, spec) in base.condition_grid().specs().iter().enumerate() {
        grid = if d == 1 {
            grid.linear(spec.name.clone(), GRID_Y.0, GRID_Y.1)
        } else {
            grid.dim(spec.clone())
        };
    }
    Ok(imitation::Config::builder()
        .seed(seed)
        .condition_grid(grid.build()?)
        .goal_tolerance(
            imitation::GoalTolerance::default()
                .with(0, GOAL_HALF_WIDTH[0])
                .with(1, GOAL_HALF_WIDTH[1]),
        )
        .build()?)
}

/// The teacher's script: watch mode; [`PAIRS`] times a push to the left from the box's start
/// and (the box left where it went) a push forward from there; [`SINGLES`] pushes to the
/// right from the start; the three instructors in turn; the goal key with the box at
/// [`GOAL`]; then imitate mode.
pub(crate) fn script(seed: u64) -> Vec<Step> {
    let mut steps = vec![Step::SetMode(imitation::Mode::Watch)];
    let demo = |kind, i: usize| Step::Demo {
        kind,
        variant: 0,
        instructor: i % 3,
        seed: demo_seed(seed, i),
        speed: 1.0,
    };
    for p in 0..PAIRS {
        steps.push(Step::Rest(30));
        steps.push(demo(ActionKind::PushLeft, 2 * p));
        steps.push(Step::KeepBox(30));
        steps.push(demo(ActionKind::PushForward, 2 * p + 1));
    }
    for s in 0..SINGLES {
        steps.push(Step::Rest(30));
        steps.push(demo(ActionKind::PushRight, 2 * PAIRS + s));
    }
    steps.push(Step::CaptureGoalAt(GOAL));
    steps.push(Step::SetMode(imitation::Mode::Imitate));
    steps
}

/// What one decision aimed at (§III-A): the goal, or a subgoal of the state sequence.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct TargetRow {
    /// "subgoal" or "goal".
    pub(crate) kind: &'static str,
    /// Steps of the most probable known path to the goal (subgoal only).
    pub(crate) steps: Option<u32>,
    /// ln Π P(s_{k+1} | s_k) along that path (subgoal only).
    pub(crate) log_prob: Option<f64>,
    /// Why s_{t+1} was collapsed onto the goal (goal only).
    pub(crate) reason: Option<&'static str>,
    /// The subgoal's condition cell, cm: (lo, hi) in X, Y, Z (O_r; subgoal only).
    pub(crate) cell_cm: Option<[(f64, f64); 3]>,
}

/// One robot attempt.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Attempt {
    pub(crate) i: u32,
    /// The episode it belongs to (from 1; a world reset starts the next one).
    pub(crate) episode: u32,
    /// Its place in the episode (from 1): 2 and up continue from where the previous attempt
    /// left the box, with no reset in between.
    pub(crate) step: u32,
    pub(crate) action: u32,
    /// The scripted action most of the chosen HMM's demonstrations were, and whether those
    /// started from the box's start or from where a first push had left it.
    pub(crate) demonstrated: Option<String>,
    pub(crate) target: TargetRow,
    /// The end state lies in the target (the subgoal's cell, or the goal).
    pub(crate) reached_target: bool,
    /// The end state lies in the final goal.
    pub(crate) success: bool,
    pub(crate) forward_model: ForwardModelSource,
    pub(crate) log_prior: f64,
    pub(crate) log_forward: f64,
    /// Box position at the start and the end, cm [X, Y, Z] (O_r).
    pub(crate) start_cm: [f64; 3],
    pub(crate) end_cm: [f64; 3],
    /// How the plan was adapted to the box (absent with `--adapt off`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) adaptation: Option<runtime::AttemptAdaptation>,
}

/// One action the database found.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct FoundAction {
    pub(crate) action: u32,
    /// Scripted kind → demonstrations, "first"/"second" for the push of a pair.
    pub(crate) demonstrated: BTreeMap<String, usize>,
}

/// A demonstration's effect on the teacher's box, cm [X, Y, Z] (O_h scaled to the robot).
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Shown {
    /// "push_left (first)", "push_forward (second)" or "push_right".
    pub(crate) kind: String,
    pub(crate) action: u32,
    pub(crate) start_cm: [f64; 3],
    pub(crate) end_cm: [f64; 3],
}

/// The result of one seed.
#[derive(Debug, Serialize)]
pub(crate) struct MultistepResult {
    pub(crate) experiment: &'static str,
    pub(crate) seed: u64,
    pub(crate) demonstrations: usize,
    pub(crate) actions_found: usize,
    pub(crate) actions: Vec<FoundAction>,
    pub(crate) shown: Vec<Shown>,
    /// The captured goal, cm [X, Y, Z], and the region's half-widths, cm (`None` = any).
    pub(crate) goal_cm: Option<[f64; 3]>,
    pub(crate) goal_half_width_cm: [Option<f64>; 3],
    pub(crate) attempts: Vec<Attempt>,
    /// Episodes, and those that ended with the box in the goal.
    pub(crate) episodes: usize,
    pub(crate) episodes_succeeded: usize,
    /// Of those, the ones that got there in two or more steps (subgoal reached, then the
    /// goal from there without a reset), and in one step.
    pub(crate) two_step_successes: usize,
    pub(crate) one_step_successes: usize,
    /// Episodes that reached the goal / episodes.
    pub(crate) success_rate: f64,
    /// Episodes whose first decision aimed at a subgoal.
    pub(crate) first_decisions_subgoal: usize,
    /// Attempts aimed at a subgoal, and those that ended in its cell.
    pub(crate) subgoal_attempts: usize,
    pub(crate) subgoals_reached: usize,
    pub(crate) figures: Vec<std::path::PathBuf>,
    pub(crate) log: Option<std::path::PathBuf>,
    pub(crate) wall_s: f64,
    /// Lab time simulated (seconds): `sim_s / wall_s` is the speed against real time.
    pub(crate) sim_s: f64,
}

fn cm(s: &[f64; 9]) -> [f64; 3] {
    [100.0 * s[0], 100.0 * s[1], 100.0 * s[2]]
}

fn collapse_name(c: Collapse) -> &'static str {
    match c {
        Collapse::OneStepTask => "one_step_task",
        Collapse::AlreadyInGoal => "already_in_goal",
        Collapse::NextStepReachesGoal => "next_step_reaches_goal",
        Collapse::NoKnownPath => "no_known_path",
    }
}

/// The (lo, hi) cm bounds of condition cell `cell` in X, Y and Z.
fn cell_cm(
    grid: &Discretizer,
    cell: imitation::bayes_selector::sparse_histogram::CellKey,
) -> Option<[(f64, f64); 3]> {
    let mut out = [(0.0, 0.0); 3];
    for (d, slot) in out.iter_mut().enumerate() {
        let (lo, hi) = grid.bin_edges(cell, d)?;
        *slot = (100.0 * lo, 100.0 * hi);
    }
    Some(out)
}

fn target_row(t: Option<&Target>, grid: &Discretizer) -> TargetRow {
    match t {
        Some(Target::Subgoal {
            cell,
            steps,
            log_prob,
        }) => TargetRow {
            kind: "subgoal",
            steps: Some(*steps),
            log_prob: Some(*log_prob),
            reason: None,
            cell_cm: cell_cm(grid, *cell),
        },
        Some(Target::Goal { reason }) => TargetRow {
            kind: "goal",
            steps: None,
            log_prob: None,
            reason: Some(collapse_name(*reason)),
            cell_cm: None,
        },
        None => TargetRow {
            kind: "unknown",
            steps: None,
            log_prob: None,
            reason: None,
            cell_cm: None,
        },
    }
}

/// The scripted role of every demonstration: "push_left (first)" / "push_forward (second)"
/// for the two pushes of a pair, the kind's name for a single push.
fn roles(steps: &[Step]) -> Vec<String> {
    let mut out = Vec::new();
    for (k, s) in steps.iter().enumerate() {
        let Step::Demo { kind, .. } = s else { continue };
        let second = k > 0 && matches!(steps[k - 1], Step::KeepBox(_));
        let first = matches!(steps.get(k + 1), Some(Step::KeepBox(_)));
        out.push(match (first, second) {
            (true, _) => format!("{} (first)", kind.name()),
            (_, true) => format!("{} (second)", kind.name()),
            _ => kind.name().to_owned(),
        });
    }
    out
}

fn attempt_row(
    r: &IterationRow,
    episode: u32,
    step: u32,
    names: &BTreeMap<u32, String>,
    grid: &Discretizer,
) -> Attempt {
    Attempt {
        i: r.iteration,
        episode,
        step,
        action: r.action,
        demonstrated: names.get(&r.action).cloned(),
        target: target_row(r.target.as_ref(), grid),
        reached_target: r.reached_target,
        success: r.success,
        forward_model: r.forward_model,
        log_prior: r.log_prior,
        log_forward: r.log_forward,
        start_cm: cm(&r.s_start),
        end_cm: cm(&r.s_end),
        adaptation: r.adaptation.clone(),
    }
}

/// The per-attempt rows, numbered into episodes the way the learner node resets the world:
/// an attempt that reached a subgoal short of the goal is followed by the next step from
/// there; anything else ends the episode.
fn attempts(o: &Outcome, names: &BTreeMap<u32, String>) -> Vec<Attempt> {
    let grid = o.model.config().condition_grid();
    let (mut episode, mut step) = (1, 1);
    let mut out = Vec::new();
    for r in &o.report.iterations {
        out.push(attempt_row(r, episode, step, names, grid));
        if r.reached_target && !r.success {
            step += 1;
        } else {
            episode += 1;
            step = 1;
        }
    }
    out
}

/// Runs one seed.
fn run(c: &Common, seed: u64) -> Result<MultistepResult> {
    let steps = script(seed);
    let roles = roles(&steps);
    let config = config(seed)?;
    let o = run_pipeline_with(c, "multistep", seed, steps, Some(ATTEMPTS), Some(&config))?;
    super::check_segments(&o)?;
    // Which scripted role most of each action's demonstrations played.
    let mut by_role: BTreeMap<u32, BTreeMap<String, usize>> = BTreeMap::new();
    for (seg, role) in o.report.segments.iter().zip(&roles) {
        *by_role
            .entry(seg.action)
            .or_default()
            .entry(role.clone())
            .or_default() += 1;
    }
    let names: BTreeMap<u32, String> = by_role
        .iter()
        .filter_map(|(a, k)| {
            k.iter()
                .max_by(|x, y| x.1.cmp(y.1).then(y.0.cmp(x.0)))
                .map(|(r, _)| (*a, r.clone()))
        })
        .collect();
    let attempts = attempts(&o, &names);
    let episodes = attempts.last().map_or(0, |a| a.episode as usize);
    // The last episode may have been cut short by the attempt budget: count it only if it
    // ended (its last attempt did not leave the robot mid-plan).
    let ended = |e: u32| {
        attempts
            .iter()
            .rev()
            .find(|a| a.episode == e)
            .is_some_and(|a| !a.reached_target || a.success)
    };
    let complete: Vec<u32> = (1..=episodes as u32).filter(|e| ended(*e)).collect();
    let succeeded = |e: u32| attempts.iter().any(|a| a.episode == e && a.success);
    let steps_of = |e: u32| attempts.iter().filter(|a| a.episode == e).count();
    let episodes_succeeded = complete.iter().filter(|e| succeeded(**e)).count();
    let two_step_successes = complete
        .iter()
        .filter(|e| succeeded(**e) && steps_of(**e) >= 2)
        .count();
    let subgoal: Vec<&Attempt> = attempts
        .iter()
        .filter(|a| a.target.kind == "subgoal")
        .collect();
    let shown = o
        .report
        .segments
        .iter()
        .zip(&roles)
        .filter_map(|(s, role)| {
            Some(Shown {
                kind: role.clone(),
                action: s.action,
                start_cm: cm(&s.s_start?),
                end_cm: cm(&s.s_end?),
            })
        })
        .collect();
    let t = config.goal_tolerance().0;
    let half = |d: usize| t[d].map(|v| 100.0 * v);
    let mut result = MultistepResult {
        experiment: <Multistep as super::Experiment>::NAME,
        seed,
        demonstrations: o.script.len(),
        actions_found: by_role.len(),
        actions: by_role
            .iter()
            .map(|(&a, k)| FoundAction {
                action: a,
                demonstrated: k.clone(),
            })
            .collect(),
        shown,
        goal_cm: o.report.goals.last().map(cm),
        goal_half_width_cm: [half(0), half(1), half(2)],
        episodes: complete.len(),
        episodes_succeeded,
        two_step_successes,
        one_step_successes: episodes_succeeded - two_step_successes,
        success_rate: if complete.is_empty() {
            0.0
        } else {
            episodes_succeeded as f64 / complete.len() as f64
        },
        first_decisions_subgoal: complete
            .iter()
            .filter(|e| {
                attempts
                    .iter()
                    .find(|a| a.episode == **e)
                    .is_some_and(|a| a.target.kind == "subgoal")
            })
            .count(),
        subgoal_attempts: subgoal.len(),
        subgoals_reached: subgoal.iter().filter(|a| a.reached_target).count(),
        attempts,
        figures: Vec::new(),
        log: o.log.clone(),
        wall_s: o.wall_s,
        sim_s: o.sim_s,
    };
    if let Some(dir) = &c.out {
        result.figures = draw(dir, &o, &result)?;
        super::write_json(dir, &format!("multistep-seed{seed}"), &result)?;
    }
    Ok(result)
}

/// The one-screen summary of a seed.
fn show(r: &MultistepResult) {
    println!(
        "experiment multistep (seed {}): {} demonstrations ({PAIRS} pairs: a push to the \
         left, then one forward from where it left the box; {SINGLES} pushes to the right), \
         {} actions found, {:.1} s for {:.0} s of lab time ({:.0}× real time)",
        r.seed,
        r.demonstrations,
        r.actions_found,
        r.wall_s,
        r.sim_s,
        super::real_time_factor(r.sim_s, r.wall_s)
    );
    for a in &r.actions {
        println!(
            "  action {}: {}",
            a.action,
            super::demo_list(&a.demonstrated)
        );
    }
    println!("  teacher's box, start → end (cm, X Y Z):");
    for s in &r.shown {
        println!(
            "    {:<20} a{:<2} {:>5.1} {:>5.1} {:>5.1} → {:>5.1} {:>5.1} {:>5.1}",
            s.kind,
            s.action,
            s.start_cm[0],
            s.start_cm[1],
            s.start_cm[2],
            s.end_cm[0],
            s.end_cm[1],
            s.end_cm[2]
        );
    }
    if let Some(g) = r.goal_cm {
        println!(
            "goal: box at X {:.1} Y {:.1} Z {:.1} cm (O_r), region X ± {:.1}, Y ± {:.1}, \
             Z ± {:.1} cm",
            g[0],
            g[1],
            g[2],
            r.goal_half_width_cm[0].unwrap_or(f64::NAN),
            r.goal_half_width_cm[1].unwrap_or(f64::NAN),
            r.goal_half_width_cm[2].unwrap_or(f64::NAN),
        );
    }
    println!(
        "{}/{} episodes reached the goal ({} in two or more steps, {} in one); first \
         decision a subgoal in {}/{}; subgoal attempts that ended in the subgoal's cell: {}/{}",
        r.episodes_succeeded,
        r.episodes,
        r.two_step_successes,
        r.one_step_successes,
        r.first_decisions_subgoal,
        r.episodes,
        r.subgoals_reached,
        r.subgoal_attempts
    );
    println!(
        "  iter  ep  step  action  demonstrated         target                     model  \
         ln prior  ln forward  box start → end (cm, X Y Z)            reached  goal"
    );
    for a in &r.attempts {
        let target = match (a.target.kind, a.target.steps, a.target.log_prob) {
            ("subgoal", Some(s), Some(lp)) => format!("subgoal ({s} steps, ln {lp:.2})"),
            (k, _, _) => format!("{k} ({})", a.target.reason.unwrap_or("?")),
        };
        println!(
            "  {:>4}  {:>2}  {:>4}  {:>6}  {:<19}  {:<25}  {:<5}  {:>8.3}  {:>10.3}  \
             {:>5.1} {:>5.1} {:>5.1} → {:>5.1} {:>5.1} {:>5.1}  {:<7}  {}",
            a.i,
            a.episode,
            a.step,
            a.action,
            a.demonstrated.as_deref().unwrap_or("?"),
            target,
            a.forward_model,
            a.log_prior,
            a.log_forward,
            a.start_cm[0],
            a.start_cm[1],
            a.start_cm[2],
            a.end_cm[0],
            a.end_cm[1],
            a.end_cm[2],
            if a.reached_target { "yes" } else { "no" },
            if a.success { "yes" } else { "no" }
        );
    }
    super::print_outputs(&r.figures, r.log.as_deref());
}

/// The experiment, for [`super::run_seeds`].
pub(crate) struct Multistep;

impl super::Experiment for Multistep {
    const NAME: &'static str = "multistep";
    type Result = MultistepResult;
    type Sweep = MultistepSweep;
    fn run(c: &Common, seed: u64) -> Result<MultistepResult> {
        run(c, seed)
    }
    fn show(r: &MultistepResult) {
        show(r);
    }
    fn sweep(rs: &[MultistepResult]) -> MultistepSweep {
        sweep(rs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_script_pairs_each_push_left_with_one_forward_from_where_it_left_the_box() {
        let s = script(3);
        let roles = roles(&s);
        assert_eq!(roles.len(), 2 * PAIRS + SINGLES);
        for pair in roles[..2 * PAIRS].chunks(2) {
            assert_eq!(pair, ["push_left (first)", "push_forward (second)"]);
        }
        assert!(roles[2 * PAIRS..].iter().all(|r| r == "push_right"));
        // The second push of a pair comes right after a KeepBox, every other after a Rest.
        let mut kept = 0;
        for (k, step) in s.iter().enumerate() {
            if let Step::Demo { kind, .. } = step {
                match s[k - 1] {
                    Step::KeepBox(_) => {
                        kept += 1;
                        assert_eq!(*kind, ActionKind::PushForward);
                    }
                    Step::Rest(_) => assert_ne!(*kind, ActionKind::PushForward),
                    ref other => panic!("{other:?} before a demonstration"),
                }
            }
        }
        assert_eq!(kept, PAIRS);
        assert_eq!(s[s.len() - 2], Step::CaptureGoalAt(GOAL));
        assert_eq!(s.last(), Some(&Step::SetMode(imitation::Mode::Imitate)));
        assert_ne!(script(3), script(4), "the seed varies the demonstrations");
    }

    #[test]
    fn the_task_grid_puts_the_start_and_its_reset_noise_in_one_cell_and_a_push_in_the_next() {
        let c = config(1).unwrap();
        let g = c.condition_grid();
        let at = |y_cm: f64| {
            let mut s = [0.0, y_cm / 100.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
            let cell = g.cell(&s).unwrap();
            s[0] = 0.02;
            assert_eq!(g.cell(&s).unwrap(), cell, "X within the start cell");
            cell
        };
        let start = at(0.0);
        // The reset noise: σ 9 mm, cut at 2.5σ.
        assert_eq!(at(-2.25), start);
        assert_eq!(at(2.25), start);
        // Where the teacher's (3.7–4.7 cm) and the robot's (4.8–9.1 cm) pushes end.
        let pushed = at(3.7);
        assert_ne!(pushed, start);
        assert_eq!(at(9.1), pushed);
        // Every other dimension as in the learner's defaults.
        let d = imitation::Config::default();
        for (k, (a, b)) in g.specs().iter().zip(d.condition_grid().specs()).enumerate() {
            if k != 1 {
                assert_eq!(a, b, "dimension {k}");
            }
        }
        assert_eq!(c.outcome_grid(), d.outcome_grid());
    }

    #[test]
    fn the_goal_region_holds_neither_the_start_nor_the_first_push() {
        let c = config(1).unwrap();
        let t = c.goal_tolerance().0;
        assert_eq!((t[0], t[1]), (Some(0.05), Some(0.03)));
        assert_eq!(t[2], imitation::GoalTolerance::default().0[2]);
        let inside = |x: f64, y: f64| {
            (x - GOAL[0]).abs() <= GOAL_HALF_WIDTH[0] && (y - GOAL[1]).abs() <= GOAL_HALF_WIDTH[1]
        };
        assert!(!inside(0.0225, 0.0225), "a reset start");
        assert!(!inside(-0.01, 0.045), "a push to the left");
        assert!(inside(0.07, 0.037), "a push forward from there");
    }
}
