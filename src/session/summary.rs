//! The one-screen summary at the end of a pipeline run (text or JSON).

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::Result;
use runtime::LearnerReport;
use serde::Serialize;
use sim::ActionKind;

/// What the summary says about one action.
#[derive(Debug, Serialize)]
struct ActionLine {
    action: u32,
    sequences: usize,
    /// Watched demonstrations of each scripted kind assigned to it (ground truth).
    demonstrated: BTreeMap<String, usize>,
    n_human: u64,
    n_robot: u64,
    attempts: u32,
    successes: u32,
    forward_model: runtime::ForwardModelSource,
}

/// The end-of-run summary.
#[derive(Debug, Serialize)]
pub(super) struct Summary {
    command: String,
    seed: u64,
    actions_found: usize,
    actions: Vec<ActionLine>,
    demonstrations: usize,
    goal: Option<[f64; 9]>,
    attempts: usize,
    successes: usize,
    success_rate: Option<f64>,
    /// First iteration whose action differs from iteration 1's.
    switch_iteration: Option<u32>,
    iterations: Vec<runtime::IterationRow>,
    segments: Vec<runtime::SegmentRow>,
    stopped_by: String,
    rejected_inputs: u64,
    lost: BTreeMap<String, u64>,
    notes: Vec<String>,
    db: Option<PathBuf>,
    wall_s: f64,
}

pub(super) fn summarise(
    command: &str,
    seed: u64,
    report: LearnerReport,
    script: &[ActionKind],
    wall_s: f64,
) -> Summary {
    let mut demonstrated: BTreeMap<vocabulary::ActionId, BTreeMap<String, usize>> = BTreeMap::new();
    for (seg, kind) in report.segments.iter().zip(script) {
        *demonstrated
            .entry(vocabulary::ActionId(seg.action))
            .or_default()
            .entry(kind.name().to_string())
            .or_default() += 1;
    }
    let actions: Vec<ActionLine> = report
        .summary
        .actions
        .iter()
        .map(|a| ActionLine {
            action: a.action.0,
            sequences: a.sequences,
            demonstrated: demonstrated.remove(&a.action).unwrap_or_default(),
            n_human: a.n_human,
            n_robot: a.n_robot,
            attempts: a.attempts,
            successes: a.successes,
            forward_model: a.last_forward.into(),
        })
        .collect();
    let it = &report.iterations;
    let successes = it.iter().filter(|r| r.success).count();
    let switch_iteration = it
        .first()
        .and_then(|first| it.iter().find(|r| r.action != first.action))
        .map(|r| r.iteration);
    Summary {
        command: command.into(),
        seed,
        actions_found: actions.len(),
        actions,
        demonstrations: report.summary.demonstrations,
        goal: report.goals.last().copied(),
        attempts: it.len(),
        successes,
        success_rate: (!it.is_empty()).then(|| successes as f64 / it.len() as f64),
        switch_iteration,
        iterations: report.iterations,
        segments: report.segments,
        stopped_by: report.stopped_by.to_string(),
        rejected_inputs: report.rejected_inputs,
        lost: report.lost,
        notes: report.notes,
        db: report.db,
        wall_s,
    }
}

pub(super) fn print(s: &Summary, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string(s)?);
        return Ok(());
    }
    println!(
        "hoapimit {} (seed {}): {} demonstrations with a world change, {} robot attempts, {:.1} s",
        s.command, s.seed, s.demonstrations, s.attempts, s.wall_s
    );
    println!("actions found: {}", s.actions_found);
    println!(
        "  action  seqs  demonstrated                         n_h   n_r  tries  ok  forward model"
    );
    for a in &s.actions {
        let demo: Vec<String> = a
            .demonstrated
            .iter()
            .map(|(k, n)| format!("{n}×{k}"))
            .collect();
        println!(
            "  {:>6}  {:>4}  {:<35}  {:>3}  {:>4}  {:>5}  {:>2}  {}",
            a.action,
            a.sequences,
            demo.join(", "),
            a.n_human,
            a.n_robot,
            a.attempts,
            a.successes,
            a.forward_model.paper_name()
        );
    }
    if let Some(g) = s.goal {
        println!(
            "goal: box at X {:.3} Y {:.3} Z {:.3} (O_h, scaled to the robot)",
            g[0], g[1], g[2]
        );
    }
    if !s.iterations.is_empty() {
        println!(
            "success rate: {}/{} ({:.0} %); action switch at iteration {}",
            s.successes,
            s.attempts,
            100.0 * s.success_rate.unwrap_or(0.0),
            s.switch_iteration
                .map_or("— (none)".to_string(), |i| i.to_string())
        );
        println!("  iter  action  model   n_h  n_r  ln prior  ln forward  box Z   success");
        for r in &s.iterations {
            println!(
                "  {:>4}  {:>6}  {:<5} {:>4} {:>4}  {:>8.3}  {:>10.3}  {:>6.3}  {}",
                r.iteration,
                r.action,
                r.forward_model.paper_name(),
                r.n_human,
                r.n_robot,
                r.log_prior,
                r.log_forward,
                r.end_z,
                if r.success { "yes" } else { "no" }
            );
        }
    }
    let lost: u64 = s.lost.values().sum();
    if lost > 0 || s.rejected_inputs > 0 {
        println!(
            "lost messages: {:?}; refused inputs: {}",
            s.lost, s.rejected_inputs
        );
    }
    for n in s.notes.iter().take(8) {
        println!("note: {n}");
    }
    if let Some(db) = &s.db {
        println!("model database saved to {}", db.display());
    }
    println!("stopped by {}", s.stopped_by);
    Ok(())
}
