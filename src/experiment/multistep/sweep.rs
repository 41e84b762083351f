//! The multistep experiment over seeds: episodes that reach the goal, decisions that aim at
//! the subgoal first, and their spread.

use serde::Serialize;

use super::MultistepResult;
use crate::experiment::Spread;

/// The distribution over seeds.
#[derive(Debug, Serialize)]
pub(crate) struct MultistepSweep {
    pub(crate) seeds: usize,
    /// Over all seeds: episodes, those that reached the goal, in two or more steps, in one.
    pub(crate) episodes: usize,
    pub(crate) episodes_succeeded: usize,
    pub(crate) two_step_successes: usize,
    pub(crate) one_step_successes: usize,
    /// The 95 % Wilson score interval of the share of episodes that reached the goal.
    pub(crate) episodes_succeeded_wilson95: Option<[f64; 2]>,
    /// Over all seeds, with adaptation on: attempts that played the adapted plan, and
    /// those that fell back to the demonstrated one (unreachable or colliding).
    pub(crate) adapted_attempts: usize,
    pub(crate) fallback_attempts: usize,
    /// Over all seeds: episodes whose first decision aimed at a subgoal.
    pub(crate) first_decisions_subgoal: usize,
    /// Over all seeds: subgoal attempts, and those that ended in the subgoal's cell.
    pub(crate) subgoal_attempts: usize,
    pub(crate) subgoals_reached: usize,
    pub(crate) success_rate: Option<Spread>,
    /// Where the robot's first step of an episode left the box in Y, cm (O_r).
    pub(crate) robot_first_step_y_cm: Option<Spread>,
    /// Where the robot's second step left it in X, cm (O_r).
    pub(crate) robot_second_step_x_cm: Option<Spread>,
    /// Where the teacher's push to the left left its box in Y, and its push forward in X,
    /// cm (O_h scaled to the robot).
    pub(crate) teacher_first_push_y_cm: Option<Spread>,
    pub(crate) teacher_second_push_x_cm: Option<Spread>,
    pub(crate) actions_found: Option<Spread>,
    pub(crate) wall_s: Option<Spread>,
    /// Simulated over wall time per seed.
    pub(crate) real_time_factor: Option<Spread>,
}

impl std::fmt::Display for MultistepSweep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "  episodes that reached the goal: {}/{} ({} in two or more steps, {} in one)",
            self.episodes_succeeded,
            self.episodes,
            self.two_step_successes,
            self.one_step_successes
        )?;
        if let Some([lo, hi]) = self.episodes_succeeded_wilson95 {
            writeln!(
                f,
                "  95 % Wilson interval of that share: {:.1}–{:.1} %",
                100.0 * lo,
                100.0 * hi
            )?;
        }
        if self.adapted_attempts + self.fallback_attempts > 0 {
            writeln!(
                f,
                "  adapted plans played: {}, fallbacks to the demonstrated plan: {}",
                self.adapted_attempts, self.fallback_attempts
            )?;
        }
        writeln!(
            f,
            "  first decision a subgoal: {}/{} episodes; subgoal attempts that ended in the \
             subgoal's cell: {}/{}",
            self.first_decisions_subgoal,
            self.episodes,
            self.subgoals_reached,
            self.subgoal_attempts
        )?;
        let rows = [
            ("success rate per seed", &self.success_rate),
            ("robot, first step: box Y (cm)", &self.robot_first_step_y_cm),
            (
                "robot, second step: box X (cm)",
                &self.robot_second_step_x_cm,
            ),
            (
                "teacher, push to the left: box Y (cm)",
                &self.teacher_first_push_y_cm,
            ),
            (
                "teacher, push forward from there: box X (cm)",
                &self.teacher_second_push_x_cm,
            ),
            ("actions found", &self.actions_found),
            ("wall time per seed (s)", &self.wall_s),
            ("times real time (sim_s / wall_s)", &self.real_time_factor),
        ];
        crate::experiment::write_spread_rows(f, &rows).map(|_| ())
    }
}

/// Attempts over all seeds whose adaptation played `which`.
fn count(rs: &[MultistepResult], which: impl Fn(runtime::Played) -> bool) -> usize {
    rs.iter()
        .flat_map(|r| r.attempts.iter())
        .filter(|a| a.adaptation.as_ref().is_some_and(|x| which(x.played)))
        .count()
}

/// Summarises several seeds.
pub(super) fn sweep(rs: &[MultistepResult]) -> MultistepSweep {
    let sum = |f: &dyn Fn(&MultistepResult) -> usize| rs.iter().map(f).sum::<usize>();
    let robot = |step: u32, d: usize| -> Vec<f64> {
        rs.iter()
            .flat_map(|r| r.attempts.iter())
            .filter(|a| a.step == step)
            .map(|a| a.end_cm[d])
            .collect()
    };
    let teacher = |kind: &str, d: usize| -> Vec<f64> {
        rs.iter()
            .flat_map(|r| r.shown.iter())
            .filter(|s| s.kind == kind)
            .map(|s| s.end_cm[d])
            .collect()
    };
    MultistepSweep {
        seeds: rs.len(),
        episodes: sum(&|r| r.episodes),
        episodes_succeeded: sum(&|r| r.episodes_succeeded),
        two_step_successes: sum(&|r| r.two_step_successes),
        one_step_successes: sum(&|r| r.one_step_successes),
        episodes_succeeded_wilson95: crate::eval::wilson95(
            sum(&|r| r.episodes_succeeded),
            sum(&|r| r.episodes),
        ),
        adapted_attempts: count(rs, |p| p == runtime::Played::Adapted),
        fallback_attempts: count(rs, runtime::Played::is_fallback),
        first_decisions_subgoal: sum(&|r| r.first_decisions_subgoal),
        subgoal_attempts: sum(&|r| r.subgoal_attempts),
        subgoals_reached: sum(&|r| r.subgoals_reached),
        success_rate: crate::experiment::spread(
            &rs.iter().map(|r| r.success_rate).collect::<Vec<_>>(),
        ),
        robot_first_step_y_cm: crate::experiment::spread(&robot(1, 1)),
        robot_second_step_x_cm: crate::experiment::spread(&robot(2, 0)),
        teacher_first_push_y_cm: crate::experiment::spread(&teacher("push_left (first)", 1)),
        teacher_second_push_x_cm: crate::experiment::spread(&teacher("push_forward (second)", 0)),
        actions_found: crate::experiment::spread(
            &rs.iter()
                .map(|r| r.actions_found as f64)
                .collect::<Vec<_>>(),
        ),
        wall_s: crate::experiment::spread(&rs.iter().map(|r| r.wall_s).collect::<Vec<_>>()),
        real_time_factor: crate::experiment::spread(
            &rs.iter()
                .map(|r| crate::experiment::real_time_factor(r.sim_s, r.wall_s))
                .collect::<Vec<_>>(),
        ),
    }
}
