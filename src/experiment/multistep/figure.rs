//! The multistep figure: the box's path over the attempts, from above and from the side, with
//! the condition cells, the subgoal's cell and the goal region.

use anyhow::{Context, Result};

use super::MultistepResult;
use crate::experiment::Outcome;
use crate::experiment::plot::{self, Figure};

/// The box's path over the attempts, seen from above (Y across, X up the page) and from the
/// side (Y across, Z up), with the condition cells, the subgoal's cell and the goal region.
struct TrajectoryFigure {
    title: String,
    /// Condition-cell edges, cm, in X, Y and Z.
    edges: [Vec<f64>; 3],
    /// The goal region, cm: (lo, hi) in X, Y, Z.
    goal: [(f64, f64); 3],
    /// Subgoal cells aimed at, cm: (lo, hi) in X, Y, Z.
    subgoals: Vec<[(f64, f64); 3]>,
    /// Teacher demonstrations: start → end, cm.
    shown: Vec<([f64; 3], [f64; 3])>,
    /// Robot episodes: the box's positions, start then after each attempt, cm, and whether
    /// the episode reached the goal.
    episodes: Vec<(Vec<[f64; 3]>, bool)>,
}

const TEACHER: plotters::style::RGBColor = plotters::style::RGBColor(150, 150, 150);
const GOAL_COLOUR: plotters::style::RGBColor = plotters::style::RGBColor(0, 158, 115);
const SUBGOAL: plotters::style::RGBColor = plotters::style::RGBColor(230, 159, 0);
const ROBOT_OK: plotters::style::RGBColor = plotters::style::RGBColor(0, 114, 178);
const ROBOT_FAIL: plotters::style::RGBColor = plotters::style::RGBColor(213, 94, 0);

impl Figure for TrajectoryFigure {
    fn size(&self) -> (u32, u32) {
        (1100, 560)
    }

    fn draw<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        use plotters::prelude::*;
        root.fill(&WHITE)?;
        let (head, body) = root.split_vertically(40);
        head.draw(&Text::new(self.title.clone(), (14, 10), ("sans-serif", 20)))?;
        let panels = body.split_evenly((1, 2));
        // (vertical axis, label) of each panel; Y is across in both.
        for (panel, (v, v_label)) in panels
            .iter()
            .zip([(0, "X (cm, forward)"), (2, "Z (cm, up)")])
        {
            let range = |d: usize| -> (f64, f64) {
                let mut lo = self.goal[d].0.min(-4.0);
                let mut hi = self.goal[d].1.max(4.0);
                for (a, b) in &self.shown {
                    lo = lo.min(a[d]).min(b[d]);
                    hi = hi.max(a[d]).max(b[d]);
                }
                for (pts, _) in &self.episodes {
                    for p in pts {
                        lo = lo.min(p[d]);
                        hi = hi.max(p[d]);
                    }
                }
                (lo - 2.0, hi + 2.0)
            };
            let (y0, y1) = range(1);
            let (v0, v1) = range(v);
            // Y to the left is +Y (the robot's left): draw −Y to the right, as seen from
            // behind the robot.
            let mut chart = ChartBuilder::on(panel)
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(-y1..-y0, v0..v1)?;
            chart
                .configure_mesh()
                .x_desc("Y (cm, robot's left ←)")
                .y_desc(v_label)
                .x_label_formatter(&|x| format!("{:.0}", -x + 0.0))
                .disable_mesh()
                .label_style(("sans-serif", 14))
                .draw()?;
            // Condition cells (5 cm, the s_t of P(s' | a, s), the prior and the sequence).
            let grid = BLACK.mix(0.15);
            for &e in &self.edges[1] {
                if (y0..=y1).contains(&e) {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(-e, v0), (-e, v1)],
                        grid,
                    )))?;
                }
            }
            for &e in &self.edges[v] {
                if (v0..=v1).contains(&e) {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(-y1, e), (-y0, e)],
                        grid,
                    )))?;
                }
            }
            let rect = |r: &[(f64, f64); 3]| [(-r[1].1, r[v].0), (-r[1].0, r[v].1)];
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    rect(&self.goal),
                    GOAL_COLOUR.mix(0.18).filled(),
                )))?
                .label("goal region")
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 14, y + 6)], GOAL_COLOUR.mix(0.4).filled())
                });
            if let Some(first) = self.subgoals.first() {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        rect(first),
                        SUBGOAL.stroke_width(2),
                    )))?
                    .label("subgoal cell")
                    .legend(|(x, y)| {
                        Rectangle::new([(x, y - 6), (x + 14, y + 6)], SUBGOAL.stroke_width(2))
                    });
            }
            let pt = |p: &[f64; 3]| (-p[1], p[v]);
            let mut labelled = false;
            for (a, b) in &self.shown {
                let s = chart.draw_series(std::iter::once(PathElement::new(
                    vec![pt(a), pt(b)],
                    TEACHER.stroke_width(1),
                )))?;
                if !labelled {
                    s.label("teacher's demonstrations")
                        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], TEACHER));
                    labelled = true;
                }
            }
            let (mut ok_labelled, mut fail_labelled) = (false, false);
            for (pts, ok) in &self.episodes {
                let colour = if *ok { ROBOT_OK } else { ROBOT_FAIL };
                let s = chart
                    .draw_series(LineSeries::new(pts.iter().map(pt), colour.stroke_width(2)))?;
                let flag = if *ok {
                    &mut ok_labelled
                } else {
                    &mut fail_labelled
                };
                if !*flag {
                    *flag = true;
                    s.label(if *ok {
                        "robot episode, reached the goal"
                    } else {
                        "robot episode, did not"
                    })
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
                }
                chart.draw_series(pts.iter().map(|p| Circle::new(pt(p), 4, colour.filled())))?;
            }
            plot::start_and_legend(&mut chart, 13)?;
        }
        Ok(())
    }
}

pub(super) fn draw(
    dir: &std::path::Path,
    o: &Outcome,
    r: &MultistepResult,
) -> Result<Vec<std::path::PathBuf>> {
    let grid = o.model.config().condition_grid();
    let goal_centre = r.goal_cm.context("no goal was captured")?;
    let goal = std::array::from_fn(|d| match r.goal_half_width_cm[d] {
        Some(h) => (goal_centre[d] - h, goal_centre[d] + h),
        None => (goal_centre[d] - 50.0, goal_centre[d] + 50.0),
    });
    // Cell edges of the condition grid around the box's start, from its own bins.
    let start = grid
        .cell(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
        .context("the start state is off the condition grid")?;
    let edges = std::array::from_fn(|d| {
        let Some((lo, hi)) = grid.bin_edges(start, d) else {
            return Vec::new();
        };
        let w = hi - lo;
        (-6..=6).map(|k| 100.0 * (lo + f64::from(k) * w)).collect()
    });
    let mut subgoals = Vec::new();
    for a in &r.attempts {
        if let Some(c) = a.target.cell_cm
            && !subgoals.contains(&c)
        {
            subgoals.push(c);
        }
    }
    let mut episodes: Vec<(Vec<[f64; 3]>, bool)> = Vec::new();
    for a in &r.attempts {
        match episodes.get_mut(a.episode as usize - 1) {
            Some((pts, ok)) => {
                pts.push(a.end_cm);
                *ok |= a.success;
            }
            None => episodes.push((vec![a.start_cm, a.end_cm], a.success)),
        }
    }
    let fig = TrajectoryFigure {
        title: format!(
            "Multistep: push left (subgoal), then forward (goal) (seed {}); box centre, O_r",
            r.seed
        ),
        edges,
        goal,
        subgoals,
        shown: r.shown.iter().map(|s| (s.start_cm, s.end_cm)).collect(),
        episodes,
    };
    plot::save(&fig, dir, &format!("multistep-seed{}-path", r.seed))
}
