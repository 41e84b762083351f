//! The simulated teacher's scripts of the pipeline commands: lift demonstrations and the
//! goal.

use runtime::Step;
use sim::ActionKind;

/// The teacher's demonstrations: one- and two-handed box lifts, one-handed twice as often
/// (DESIGN.md "The teacher's mix makes the prior"), by the three instructors in turn, mostly
/// the plain variant.
fn lift_demos(n: usize, seed: u64) -> Vec<Step> {
    (0..n)
        .map(|i| Step::Demo {
            kind: if i % 3 == 1 {
                ActionKind::LiftTwoHands
            } else {
                ActionKind::LiftOneHand
            },
            variant: if i % 7 == 6 { 1 } else { 0 },
            instructor: i % 3,
            seed: seed.wrapping_mul(1000).wrapping_add(i as u64),
            speed: 1.0,
        })
        .collect()
}

/// Watch `n` lifts and capture the goal at the end of the last (the box held at chest height).
pub(crate) fn watch_script(n: usize, seed: u64) -> Vec<Step> {
    let mut s = vec![Step::SetMode(imitation::Mode::Watch), Step::Rest(30)];
    for (i, d) in lift_demos(n, seed).into_iter().enumerate() {
        if i > 0 {
            s.push(Step::Rest(30));
        }
        s.push(d);
    }
    s.push(Step::CaptureGoal);
    s
}

pub(crate) fn kinds(steps: &[Step]) -> Vec<ActionKind> {
    steps
        .iter()
        .filter_map(|s| match s {
            Step::Demo { kind, .. } => Some(*kind),
            _ => None,
        })
        .collect()
}
