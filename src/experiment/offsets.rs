//! `hoapimit experiment offsets` (issue 14): what adaptation buys when the box is not where
//! the teacher's was. The teacher demonstrates the three pushes and the two-handed lift from
//! the usual start through the pipeline (watch mode, the real nodes); the robot then acts on
//! a box placed Δx, Δy ∈ {−5, −2.5, 0, 2.5, 5} cm from that start (robot frame), every
//! action [`ATTEMPTS`] times per cell, each attempt played twice from the same placement —
//! blind (the HMM means, as the paper replays them) and adapted (hand offsets and IK, with the
//! runtime's guard and fallback, [`runtime::adaptation`]).
//!
//! The attempts run on the simulated robot directly (a fresh `sim::World` each, the same
//! physics as the robot node), not through the selector: the question is what one action
//! does to the box from a given place, so the action is fixed and the selector's choice is
//! not part of it. The box is put on each cell's mark as imprecisely as a human does
//! (the scene's reset noise: σ 9 mm and 5°, cut at 2.5 σ, seeded per attempt), so the 20
//! attempts of a cell differ.
//!
//! **Success.** What the action is for, measured on the box after the action and its settle
//! time, against the mean change of the action's own demonstrations (O_h normalised, which
//! is O_r): a push succeeds when the box moved at least half the demonstrated distance along
//! the demonstrated direction, no more sideways than along it (within 45°), and stayed on
//! the table (its height within 2 cm); the lift succeeds when the box ends at least half the
//! demonstrated rise above where it started.

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use imitation::SplitMix64;
use runtime::Step;
use runtime::adaptation::{self, Played};
use serde::Serialize;
use sim::ActionKind;
use vocabulary::ActionId;

use super::plot::{self, HeatPanel, HeatmapFigure};
use super::{Common, Spread, demonstrated, majority, run_pipeline, shuffle, spread};

/// The cell offsets on both axes, cm.
pub(crate) const CELLS_CM: [f64; 5] = [-5.0, -2.5, 0.0, 2.5, 5.0];
/// Demonstrations of each kind.
pub(crate) const DEMOS_PER_KIND: usize = 10;
/// Attempts per cell and action (each played blind and adapted).
pub(crate) const ATTEMPTS: u32 = 20;
/// The actions studied.
pub(crate) const KINDS: [ActionKind; 4] = [
    ActionKind::PushForward,
    ActionKind::PushLeft,
    ActionKind::PushRight,
    ActionKind::LiftTwoHands,
];
/// Frames the placed box is left to come to rest before the robot looks at it (0.5 s).
const SETTLE_FRAMES: usize = 60;

/// The teacher's script: watch mode, every kind [`DEMOS_PER_KIND`] times in a seeded order,
/// each from the start after a rest, then the idle key.
pub(crate) fn script(seed: u64) -> Vec<Step> {
    let mut kinds: Vec<ActionKind> = KINDS
        .iter()
        .flat_map(|&k| std::iter::repeat_n(k, DEMOS_PER_KIND))
        .collect();
    shuffle(&mut kinds, seed ^ 0x4f46_4653);
    super::one_instructor_script(kinds, seed)
}

/// One cell of one action, in the JSON shape.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Cell {
    pub(crate) action: String,
    pub(crate) dx_cm: f64,
    pub(crate) dy_cm: f64,
    pub(crate) attempts: u32,
    pub(crate) blind_successes: u32,
    pub(crate) adapted_successes: u32,
    /// Adapted attempts that replayed the demonstrated plan (unreachable or colliding).
    pub(crate) fallbacks: u32,
    /// Mean over the adapted attempts that played the adapted plan of the worst contact-state
    /// miss ([`runtime::AttemptAdaptation::contact_error_mm`]), mm.
    pub(crate) contact_error_mm: Option<f64>,
}

/// One action the database found and what its demonstrations did to the box.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct OffsetsAction {
    pub(crate) action: String,
    pub(crate) id: u32,
    pub(crate) demonstrations: usize,
    /// Mean change of the box over its demonstrations, cm (X, Y, Z; O_h normalised = O_r).
    pub(crate) demonstrated_change_cm: [f64; 3],
    /// Whether the database learned hand offsets for it.
    pub(crate) has_offsets: bool,
}

/// Per action over the cells with |Δ| ≤ 5 cm (all of them).
#[derive(Debug, Clone, Serialize)]
pub(crate) struct ActionTotals {
    pub(crate) action: String,
    pub(crate) attempts: u32,
    pub(crate) blind_successes: u32,
    pub(crate) adapted_successes: u32,
    pub(crate) fallbacks: u32,
    /// The fallbacks by reason: a target missed by more than 5 mm, a predicted collision.
    pub(crate) fallbacks_unreachable: u32,
    pub(crate) fallbacks_collision: u32,
    /// Of the unreachable fallbacks, those whose worst miss was at a contact state (a hand
    /// of weight 1) rather than in the approach or the retreat.
    pub(crate) unreachable_at_contact: u32,
    /// Adapted attempts whose adapted plan equalled the demonstrated one (no offsets, or
    /// nothing to move).
    pub(crate) unchanged: u32,
    /// The lowest adapted success rate of any cell.
    pub(crate) worst_cell_adapted_rate: f64,
    /// The contact errors of the adapted attempts that played the adapted plan, mm.
    pub(crate) contact_error_mm: Option<Spread>,
    /// The blind attempts' hands measured against the same box-relative targets, mm: how far
    /// blind replay puts them from where the box asked for them.
    pub(crate) blind_contact_error_mm: Option<Spread>,
}

/// The result of one seed.
#[derive(Debug, Serialize)]
pub(crate) struct OffsetsResult {
    pub(crate) experiment: &'static str,
    pub(crate) seed: u64,
    pub(crate) cells: Vec<Cell>,
    pub(crate) attempts_per_cell: u32,
    pub(crate) demonstrations: usize,
    pub(crate) actions: Vec<OffsetsAction>,
    pub(crate) totals: Vec<ActionTotals>,
    pub(crate) figures: Vec<std::path::PathBuf>,
    pub(crate) log: Option<std::path::PathBuf>,
    pub(crate) wall_s: f64,
    /// Lab time simulated, watching and every attempt (seconds).
    pub(crate) sim_s: f64,
}

/// What one attempt did.
#[derive(Debug, Clone, Copy)]
struct Attempt {
    success: bool,
    played: Option<Played>,
    /// The larger hand weight of the adapted plan's worst-missed state.
    worst_weight: Option<f64>,
    contact_error_mm: Option<f64>,
    frames: u64,
}

/// Everything an attempt needs, shared by the worker threads.
struct Bench<'a> {
    scene: &'a sim::Scene,
    robot: &'a sim::RobotModel,
    model: &'a imitation::Model,
    guard: sim::CollisionGuard,
    calibration: vocabulary::Calibration,
    base_inverse: sim::nalgebra::Isometry3<f64>,
    noise: Option<sim::ResetNoise>,
}

/// A seeded Gaussian cut at 2.5 σ (Box–Muller on SplitMix64).
fn gaussian(rng: &mut SplitMix64, sigma: f64) -> f64 {
    let u1 = rng.next_f64().max(f64::MIN_POSITIVE);
    let u2 = rng.next_f64();
    let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
    sigma * z.clamp(-2.5, 2.5)
}

impl Bench<'_> {
    /// Where attempt `j` of cell `(dx, dy)` of action `a` puts the box: the cell's mark plus
    /// the human's imprecision, `[dx m, dy m, dyaw rad]`.
    fn placement(&self, seed: u64, a: usize, cell: usize, j: u32, dx: f64, dy: f64) -> [f64; 3] {
        let mut rng = SplitMix64::new(
            seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
                ^ ((a as u64) << 48)
                ^ ((cell as u64) << 32)
                ^ u64::from(j),
        );
        let (p, y) = self.noise.map_or((0.0, 0.0), |n| {
            (n.position_sigma_m, n.yaw_sigma_deg.to_radians())
        });
        [
            dx + gaussian(&mut rng, p),
            dy + gaussian(&mut rng, p),
            gaussian(&mut rng, y),
        ]
    }

    /// Plays `action` once from `offset`, blind or adapted, and judges it by `kind` against
    /// the demonstrated change.
    fn attempt(
        &self,
        world: &mut sim::World,
        action: ActionId,
        kind: ActionKind,
        change: &[f64; 3],
        offset: [f64; 3],
        adapt: bool,
    ) -> Result<Attempt> {
        world.reset_with_offset(offset)?;
        for _ in 0..SETTLE_FRAMES {
            world.hold();
            world.step();
        }
        let origin = world.robot_origin();
        let s_start = self
            .calibration
            .robot_state(&world.box_observation(&origin));
        let blind = self.model.replay_plan(action)?;
        // Computed for the blind attempt too: its hands are measured against the targets
        // the box asked for.
        let adapted = self.model.adapt_plan(action, &s_start)?;
        let choice = adaptation::choose(
            adapt,
            &blind,
            adapted.as_ref(),
            self.model.action_offsets(action),
            &world.commanded(),
            world.frame_dt(),
            &self.guard,
        )?;
        let mut player = choice
            .player
            .with_context(|| format!("action {action} cannot be played"))?;
        let mut adapting = choice.adapting;
        let mut blind_meter = match (adapt, &adapted, self.model.action_offsets(action)) {
            (false, Some(a), Some(o)) => Some(adaptation::ContactMeter::new(&player, a, o)),
            _ => None,
        };
        let body = self.model.body().context("the model has no body")?;
        let mut frames = SETTLE_FRAMES as u64;
        while let Some(cmd) = player.next_command(&self.guard)? {
            if world.command(&cmd.target).is_err() {
                world.hold();
            }
            world.step();
            frames += 1;
            if adapting.is_some() || blind_meter.is_some() {
                let hands =
                    adaptation::hands_from_poses(body, &self.base_inverse, world.body_poses());
                if let Some(a) = &mut adapting {
                    a.measure(cmd.frame, &hands);
                }
                if let Some(m) = &mut blind_meter {
                    m.measure(cmd.frame, &hands);
                }
            }
        }
        let s_end = self
            .calibration
            .robot_state(&world.box_observation(&origin));
        let moved = [0, 1, 2].map(|i| s_end[i] - s_start[i]);
        let report = adapting.map(adaptation::Adapting::finish);
        Ok(Attempt {
            success: succeeded(kind, change, &moved),
            played: report.as_ref().map(|r| r.played),
            worst_weight: report.as_ref().and_then(|r| r.ik_worst_state).map(|s| s.1),
            contact_error_mm: report
                .and_then(|r| r.contact_error_mm)
                .or_else(|| blind_meter.and_then(|m| m.worst_mm())),
            frames,
        })
    }
}

/// The success rule of the module docs: `moved` and `change` are the robot's and the
/// demonstrations' box changes (X, Y, Z), m.
pub(crate) fn succeeded(kind: ActionKind, change: &[f64; 3], moved: &[f64; 3]) -> bool {
    if matches!(kind, ActionKind::LiftOneHand | ActionKind::LiftTwoHands) {
        return moved[2] >= 0.5 * change[2];
    }
    let d = (change[0] * change[0] + change[1] * change[1]).sqrt();
    if d == 0.0 {
        return false;
    }
    let (ux, uy) = (change[0] / d, change[1] / d);
    let along = moved[0] * ux + moved[1] * uy;
    let across = (-moved[0] * uy + moved[1] * ux).abs();
    along >= 0.5 * d && across <= along && moved[2].abs() <= 0.02
}

/// Runs one seed.
fn run(c: &Common, seed: u64) -> Result<OffsetsResult> {
    let attempts = c.attempts.unwrap_or(ATTEMPTS);
    let o = run_pipeline(c, "offsets", seed, script(seed), None)?;
    super::check_segments(&o)?;
    let start = super::wall();
    let scene = sim::Scene::from_file(&c.scene)?;
    let robot = sim::RobotModel::from_urdf_file(scene.urdf_path())?;
    let mut model = o.model.clone();
    model.set_body(Some(runtime::body(&scene, &robot)?));

    // Each studied kind's action: the one most of its demonstrations went to.
    let by_action = demonstrated(&o.report, &o.script);
    let mut actions = Vec::new();
    let mut studied: Vec<(ActionKind, ActionId, [f64; 3])> = Vec::new();
    for kind in KINDS {
        let Some((&id, kinds)) = by_action
            .iter()
            .filter(|(_, k)| majority(k) == Some(kind))
            .max_by_key(|(_, k)| k.get(&kind).copied().unwrap_or(0))
        else {
            bail!("no action was learned for {}", kind.name());
        };
        let demos: Vec<&imitation::Demonstration> = model
            .demonstrations()
            .iter()
            .filter(|d| d.action == ActionId(id))
            .collect();
        let mut change = [0.0; 3];
        for d in &demos {
            for (i, c) in change.iter_mut().enumerate() {
                *c += (d.change.s_end[i] - d.change.s_start[i]) / demos.len().max(1) as f64;
            }
        }
        actions.push(OffsetsAction {
            action: kind.name().into(),
            id,
            demonstrations: kinds.values().sum(),
            demonstrated_change_cm: change.map(|v| 100.0 * v),
            has_offsets: model.action_offsets(ActionId(id)).is_some(),
        });
        studied.push((kind, ActionId(id), change));
    }

    let bench = Bench {
        scene: &scene,
        robot: &robot,
        model: &model,
        guard: sim::CollisionGuard::new(&robot),
        calibration: runtime::calibration(&scene)?,
        base_inverse: scene.robot.base.isometry().inverse(),
        noise: scene.robot.reset_noise,
    };
    // Every (action, cell, attempt), played blind and adapted, spread over `--jobs` threads;
    // each attempt is a fresh world, so the results do not depend on the threads.
    let cells: Vec<(f64, f64)> = CELLS_CM
        .iter()
        .flat_map(|&dx| CELLS_CM.iter().map(move |&dy| (dx, dy)))
        .collect();
    let work: Vec<(usize, usize, u32)> = (0..studied.len())
        .flat_map(|a| (0..cells.len()).flat_map(move |k| (0..attempts).map(move |j| (a, k, j))))
        .collect();
    let slots: Vec<Mutex<Option<Result<[Attempt; 2]>>>> =
        work.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..c.jobs.max(1) {
            scope.spawn(|| {
                let mut world = match sim::World::new(bench.scene, bench.robot) {
                    Ok(w) => w,
                    Err(e) => {
                        if let Ok(mut s) = slots[0].lock() {
                            *s = Some(Err(e.into()));
                        }
                        return;
                    }
                };
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(a, k, j)) = work.get(i) else { break };
                    let (kind, id, change) = studied[a];
                    let (dx, dy) = cells[k];
                    let offset = bench.placement(seed, a, k, j, 0.01 * dx, 0.01 * dy);
                    let r = (|| {
                        Ok([
                            bench.attempt(&mut world, id, kind, &change, offset, false)?,
                            bench.attempt(&mut world, id, kind, &change, offset, true)?,
                        ])
                    })();
                    if let Ok(mut s) = slots[i].lock() {
                        *s = Some(r);
                    }
                }
            });
        }
    });
    let mut results = Vec::with_capacity(work.len());
    for (slot, &(a, k, j)) in slots.into_iter().zip(&work) {
        let r = slot
            .into_inner()
            .ok()
            .flatten()
            .with_context(|| format!("attempt {j} of cell {k}, action {a} did not run"))??;
        results.push(r);
    }

    let mut out_cells = Vec::new();
    let mut totals = Vec::new();
    let mut frames: u64 = 0;
    for (a, (kind, _, _)) in studied.iter().enumerate() {
        let mut t = ActionTotals {
            action: kind.name().into(),
            attempts: 0,
            blind_successes: 0,
            adapted_successes: 0,
            fallbacks: 0,
            fallbacks_unreachable: 0,
            fallbacks_collision: 0,
            unreachable_at_contact: 0,
            unchanged: 0,
            worst_cell_adapted_rate: 1.0,
            contact_error_mm: None,
            blind_contact_error_mm: None,
        };
        let mut blind_errors = Vec::new();
        let mut all_errors = Vec::new();
        for (k, &(dx, dy)) in cells.iter().enumerate() {
            let mut cell = Cell {
                action: kind.name().into(),
                dx_cm: dx,
                dy_cm: dy,
                attempts,
                blind_successes: 0,
                adapted_successes: 0,
                fallbacks: 0,
                contact_error_mm: None,
            };
            let mut errors = Vec::new();
            for (r, _) in results
                .iter()
                .zip(&work)
                .filter(|(_, w)| w.0 == a && w.1 == k)
            {
                let [blind, adapted] = r;
                frames += blind.frames + adapted.frames;
                cell.blind_successes += u32::from(blind.success);
                cell.adapted_successes += u32::from(adapted.success);
                cell.fallbacks += u32::from(adapted.played.is_some_and(Played::is_fallback));
                match adapted.played {
                    Some(Played::FallbackUnreachable) => {
                        t.fallbacks_unreachable += 1;
                        if adapted.worst_weight.is_some_and(|w| w >= 1.0) {
                            t.unreachable_at_contact += 1;
                        }
                    }
                    Some(Played::FallbackCollision) => t.fallbacks_collision += 1,
                    Some(Played::Unchanged) => t.unchanged += 1,
                    _ => {}
                }
                errors.extend(adapted.contact_error_mm);
                blind_errors.extend(blind.contact_error_mm);
            }
            cell.contact_error_mm =
                (!errors.is_empty()).then(|| errors.iter().sum::<f64>() / errors.len() as f64);
            t.attempts += cell.attempts;
            t.blind_successes += cell.blind_successes;
            t.adapted_successes += cell.adapted_successes;
            t.fallbacks += cell.fallbacks;
            t.worst_cell_adapted_rate = t
                .worst_cell_adapted_rate
                .min(f64::from(cell.adapted_successes) / f64::from(attempts.max(1)));
            all_errors.extend(errors);
            out_cells.push(cell);
        }
        t.contact_error_mm = spread(&all_errors);
        t.blind_contact_error_mm = spread(&blind_errors);
        totals.push(t);
    }
    let wall_s = o.wall_s + start.elapsed().as_secs_f64();
    let sim_s = o.sim_s + frames as f64 * scene.frame_dt();
    let mut result = OffsetsResult {
        experiment: "offsets",
        seed,
        cells: out_cells,
        attempts_per_cell: attempts,
        demonstrations: o.script.len(),
        actions,
        totals,
        figures: Vec::new(),
        log: o.log.clone(),
        wall_s,
        sim_s,
    };
    if let Some(dir) = &c.out {
        result.figures = plot::save(&figure(&result), dir, &format!("offsets-seed{seed}"))?;
        super::write_json(dir, &format!("offsets-seed{seed}"), &result)?;
    }
    Ok(result)
}

/// Success per cell, blind beside adapted, one row per action.
fn figure(r: &OffsetsResult) -> HeatmapFigure {
    let mut panels = Vec::new();
    for t in &r.totals {
        for adapted in [false, true] {
            let cells: BTreeMap<(i64, i64), f64> = r
                .cells
                .iter()
                .filter(|c| c.action == t.action)
                .map(|c| {
                    let k = if adapted {
                        c.adapted_successes
                    } else {
                        c.blind_successes
                    };
                    (
                        (
                            (c.dx_cm * 10.0).round() as i64,
                            (c.dy_cm * 10.0).round() as i64,
                        ),
                        f64::from(k) / f64::from(c.attempts.max(1)),
                    )
                })
                .collect();
            let rate = |k: u32| 100.0 * f64::from(k) / f64::from(t.attempts.max(1));
            panels.push(HeatPanel {
                title: format!(
                    "{} — {} {:.0} %",
                    t.action,
                    if adapted { "adapted" } else { "blind" },
                    rate(if adapted {
                        t.adapted_successes
                    } else {
                        t.blind_successes
                    })
                ),
                axis_cm: CELLS_CM.to_vec(),
                rates: cells,
            });
        }
    }
    HeatmapFigure {
        title: format!(
            "Success per box offset, blind replay vs adapted (seed {}, {} attempts per cell)",
            r.seed, r.attempts_per_cell
        ),
        columns: 2,
        panels,
    }
}

fn show(r: &OffsetsResult) {
    println!(
        "offsets, seed {}: {} demonstrations, {} attempts per cell and action, blind vs adapted",
        r.seed, r.demonstrations, r.attempts_per_cell
    );
    for t in &r.totals {
        let pct = |k: u32| 100.0 * f64::from(k) / f64::from(t.attempts.max(1));
        println!(
            "  {:<15} blind {:5.1} %  adapted {:5.1} %  (worst cell {:5.1} %)  fallbacks {} \
             ({} unreachable, {} of them at a contact state, {} colliding){}",
            t.action,
            pct(t.blind_successes),
            pct(t.adapted_successes),
            100.0 * t.worst_cell_adapted_rate,
            t.fallbacks,
            t.fallbacks_unreachable,
            t.unreachable_at_contact,
            t.fallbacks_collision,
            match (&t.contact_error_mm, &t.blind_contact_error_mm) {
                (Some(a), Some(b)) => format!(
                    "  contact error median {:.1} mm (blind {:.1} mm)",
                    a.median, b.median
                ),
                (Some(a), None) => format!("  contact error median {:.1} mm", a.median),
                _ => String::new(),
            }
        );
        println!("    adapted successes per cell (rows Δx, columns Δy, cm):");
        print!("    {:>6}", "");
        for dy in CELLS_CM {
            print!("{dy:>7.1}");
        }
        println!();
        for dx in CELLS_CM {
            print!("    {dx:>6.1}");
            for dy in CELLS_CM {
                let c = r
                    .cells
                    .iter()
                    .find(|c| c.action == t.action && c.dx_cm == dx && c.dy_cm == dy);
                match c {
                    Some(c) => print!("{:>4}/{:<2}", c.adapted_successes, c.blind_successes),
                    None => print!("{:>7}", "-"),
                }
            }
            println!();
        }
    }
    println!("  (each cell: adapted/blind successes)");
    println!(
        "  {:.0} s of lab time in {:.1} s ({:.0}× real time)",
        r.sim_s,
        r.wall_s,
        super::real_time_factor(r.sim_s, r.wall_s)
    );
    super::print_outputs(&r.figures, r.log.as_deref());
}

/// Over seeds: each action's adapted and blind success.
#[derive(Debug, Serialize)]
pub(crate) struct OffsetsSweep {
    pub(crate) actions: Vec<SweepAction>,
}

/// One action over seeds.
#[derive(Debug, Serialize)]
pub(crate) struct SweepAction {
    pub(crate) action: String,
    pub(crate) attempts: u32,
    pub(crate) blind_successes: u32,
    pub(crate) adapted_successes: u32,
    pub(crate) fallbacks: u32,
    pub(crate) worst_cell_adapted_rate: Option<Spread>,
}

fn sweep(rs: &[OffsetsResult]) -> OffsetsSweep {
    let mut by: BTreeMap<String, (SweepAction, Vec<f64>)> = BTreeMap::new();
    for r in rs {
        for t in &r.totals {
            let e = by.entry(t.action.clone()).or_insert_with(|| {
                (
                    SweepAction {
                        action: t.action.clone(),
                        attempts: 0,
                        blind_successes: 0,
                        adapted_successes: 0,
                        fallbacks: 0,
                        worst_cell_adapted_rate: None,
                    },
                    Vec::new(),
                )
            });
            e.0.attempts += t.attempts;
            e.0.blind_successes += t.blind_successes;
            e.0.adapted_successes += t.adapted_successes;
            e.0.fallbacks += t.fallbacks;
            e.1.push(t.worst_cell_adapted_rate);
        }
    }
    OffsetsSweep {
        actions: by
            .into_values()
            .map(|(mut a, w)| {
                a.worst_cell_adapted_rate = spread(&w);
                a
            })
            .collect(),
    }
}

impl std::fmt::Display for OffsetsSweep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, a) in self.actions.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            let pct = |k: u32| 100.0 * f64::from(k) / f64::from(a.attempts.max(1));
            write!(
                f,
                "  {:<15} blind {:5.1} %  adapted {:5.1} %  fallbacks {}",
                a.action,
                pct(a.blind_successes),
                pct(a.adapted_successes),
                a.fallbacks
            )?;
        }
        Ok(())
    }
}

/// The experiment, for [`super::run_seeds`].
pub(crate) struct Offsets;

impl super::Experiment for Offsets {
    const NAME: &'static str = "offsets";
    type Result = OffsetsResult;
    type Sweep = OffsetsSweep;
    fn run(c: &Common, seed: u64) -> Result<OffsetsResult> {
        run(c, seed)
    }
    fn show(r: &OffsetsResult) {
        show(r);
    }
    fn sweep(rs: &[OffsetsResult]) -> OffsetsSweep {
        sweep(rs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_success_rule_of_pushes_and_lifts() {
        let left = [0.0, 0.04, 0.0];
        assert!(succeeded(ActionKind::PushLeft, &left, &[0.005, 0.06, 0.0]));
        assert!(
            !succeeded(ActionKind::PushLeft, &left, &[0.0, 0.015, 0.0]),
            "too short"
        );
        assert!(
            !succeeded(ActionKind::PushLeft, &left, &[0.05, 0.03, 0.0]),
            "sideways"
        );
        assert!(
            !succeeded(ActionKind::PushLeft, &left, &[0.0, 0.05, -0.1]),
            "fell off"
        );
        assert!(
            !succeeded(ActionKind::PushLeft, &left, &[0.0, -0.05, 0.0]),
            "wrong way"
        );
        let lift = [0.0, 0.0, 0.12];
        assert!(succeeded(
            ActionKind::LiftTwoHands,
            &lift,
            &[0.01, 0.0, 0.09]
        ));
        assert!(!succeeded(
            ActionKind::LiftTwoHands,
            &lift,
            &[0.0, 0.0, 0.03]
        ));
    }

    #[test]
    fn placements_are_seeded_and_near_their_mark() {
        let scene = sim::Scene::from_file(crate::default_scene()).unwrap();
        let robot = sim::RobotModel::from_urdf_file(scene.urdf_path()).unwrap();
        let model = imitation::Model::new(imitation::Config::default()).unwrap();
        let bench = Bench {
            scene: &scene,
            robot: &robot,
            model: &model,
            guard: sim::CollisionGuard::new(&robot),
            calibration: runtime::calibration(&scene).unwrap(),
            base_inverse: scene.robot.base.isometry().inverse(),
            noise: scene.robot.reset_noise,
        };
        let a = bench.placement(1, 0, 3, 7, 0.05, -0.025);
        assert_eq!(a, bench.placement(1, 0, 3, 7, 0.05, -0.025));
        assert_ne!(a, bench.placement(1, 0, 3, 8, 0.05, -0.025));
        assert!((a[0] - 0.05).abs() <= 0.0225 && (a[1] + 0.025).abs() <= 0.0225);
        assert!(a[2].abs() <= 12.5f64.to_radians());
    }

    #[test]
    fn the_script_shows_every_kind_ten_times() {
        let k = crate::session::kinds(&script(2));
        for kind in KINDS {
            assert_eq!(k.iter().filter(|&&x| x == kind).count(), DEMOS_PER_KIND);
        }
    }
}
