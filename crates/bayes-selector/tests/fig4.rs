//! The story of the paper's Fig. 4, rebuilt from counts alone (issue 3 acceptance).
//!
//! The teacher lifts the box to chest height 13 times with one hand (action A) and twice with
//! two hands (action B), so the prior favours A, and P_h says both reach the goal. The robot
//! cannot lift with one hand: every attempt of A leaves the box on the table. While
//! n_h(A) ≥ n_r(A) the selector keeps trusting P_h and picks A (iterations 1–14, as in the
//! paper); once n_r(A) = 14 > 13 it switches to B, and after B's third robot sample
//! (n_r(B) = 3 > n_h(B) = 2) B's forward term comes from P_r too. B occasionally fails (the
//! "slight dips"), but stays ahead. Every breakdown value is checked against a hand computation
//! with the default settings (α = 1, p₀ = ½, β = 1).

use approx::assert_relative_eq;
use bayes_selector::sparse_histogram::{Discretizer, DiscretizerBuilder};
use bayes_selector::{
    ActionScore, BayesSelector, Collapse, Decision, ForwardSource, Goal, GoalKey, PriorSource,
    SelectorConfig, Target,
};
use vocabulary::ActionId;

const A: ActionId = ActionId(1); // one-hand lift
const B: ActionId = ActionId(2); // two-hand lift
const LIFT: GoalKey = GoalKey::Id(0);

/// Box on the table, in the robot frame O_r: [X, Y, Z, θx, θy, θz, σx, σy, σz].
fn on_table(dx: f64) -> [f64; 9] {
    [0.30 + dx, 0.0, 0.06, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
}

/// Box held at chest height, a little off-centre by `d` metres.
fn held(d: f64) -> [f64; 9] {
    [0.30 + d, -d, 0.35 + d, 0.0, 0.05, 0.0, 1.0, 1.0, 1.0]
}

fn grids() -> (Discretizer, Discretizer) {
    // Conditions coarser (5 cm, 30° bins) than outcomes (1 cm, 10°): DESIGN.md "States are regions".
    let condition = DiscretizerBuilder::object_state(0.05, 12, 0.5)
        .build()
        .expect("valid grid");
    let outcome = DiscretizerBuilder::object_state(0.01, 36, 0.1)
        .build()
        .expect("valid grid");
    (condition, outcome)
}

/// "Box held at chest height": Z in [0.30, 0.40], X-Y within 10 cm of the table spot,
/// any orientation and scale.
fn goal(outcome: &Discretizer) -> Goal {
    let mut bounds = vec![None; 9];
    bounds[0] = Some((0.20, 0.40));
    bounds[1] = Some((-0.10, 0.10));
    bounds[2] = Some((0.30, 0.40));
    Goal::new(LIFT, outcome.region_within(&bounds).expect("valid goal"))
}

fn watched() -> BayesSelector {
    let (condition, outcome) = grids();
    let mut sel =
        BayesSelector::new(SelectorConfig::default(), condition, outcome).expect("same dims");
    for i in 0..13 {
        let d = 0.005 * f64::from(i % 5);
        sel.observe_demonstration(A, &on_table(0.0), &held(d), LIFT)
            .expect("valid states");
    }
    for i in 0..2 {
        sel.observe_demonstration(B, &on_table(0.0), &held(0.01 * f64::from(i)), LIFT)
            .expect("valid states");
    }
    sel
}

fn score(d: &Decision, a: u32) -> ActionScore {
    *d.score(ActionId(a)).expect("eligible action")
}

/// Iterations where the robot's two-hand lift slips.
const B_FAILS: [u32; 2] = [22, 31];

#[test]
fn fig4_selection_switches_from_one_hand_to_two_hand_lift() {
    let mut sel = watched();
    let g = goal(sel.outcome_grid());
    let start = on_table(0.0);
    let mut chosen = Vec::new();
    let mut decisions = Vec::new();
    for it in 1..=40u32 {
        let d = sel.select(&start, &g).expect("a decision");
        assert_eq!(
            d.target,
            Target::Goal {
                reason: Collapse::NextStepReachesGoal
            }
        );
        let end = match d.action {
            // The robot's hand is too small: the box slides on the table.
            A => on_table(0.01 * f64::from(it % 3)),
            B if B_FAILS.contains(&it) => on_table(0.02),
            B => held(0.005),
            other => panic!("unexpected action {other}"),
        };
        sel.observe_robot(d.action, &start, &end)
            .expect("valid states");
        chosen.push(d.action);
        decisions.push(d);
    }
    // A for iterations 1–14, B from 15 on ("After iteration 14 ... the system instead begins
    // to execute a two-handed lift").
    assert_eq!(&chosen[..14], &[A; 14]);
    assert_eq!(&chosen[14..], &[B; 26]);

    // Which forward model each action used, iteration by iteration.
    for (i, d) in decisions.iter().enumerate() {
        let it = i as u32 + 1;
        let (a, b) = (score(d, A.0), score(d, B.0));
        assert_eq!(a.n_human, 13);
        assert_eq!(a.n_robot, u64::from(it.min(15) - 1));
        let a_model = if it <= 14 {
            ForwardSource::Human
        } else {
            ForwardSource::Robot
        };
        assert_eq!(a.forward_source, Some(a_model), "A at iteration {it}");
        // B: robot samples from iteration 15; P_r once it has 3 of them (iteration 18 on).
        assert_eq!(b.n_robot, u64::from(it.saturating_sub(15)));
        let b_model = if it <= 17 {
            ForwardSource::Human
        } else {
            ForwardSource::Robot
        };
        assert_eq!(b.forward_source, Some(b_model), "B at iteration {it}");
        // The prior never changes (Fig. 4b, black bars).
        assert_relative_eq!(a.log_prior, (14.0f64 / 17.0).ln(), epsilon = 1e-12);
        assert_relative_eq!(b.log_prior, (3.0f64 / 17.0).ln(), epsilon = 1e-12);
    }
}

#[test]
fn fig4b_breakdown_at_iterations_1_14_15_18_and_40() {
    let mut sel = watched();
    let g = goal(sel.outcome_grid());
    let start = on_table(0.0);
    let at = |sel: &BayesSelector| sel.select(&start, &g).expect("a decision");

    // Iteration 1: P_h for both. Prior (n_a + 1)/(15 + 2); forward (m + ½)/(n + 1).
    let d = at(&sel);
    let (a, b) = (score(&d, A.0), score(&d, B.0));
    assert_eq!(
        (a.prior_source, a.prior_count, a.prior_total),
        (PriorSource::StateGoal, 13, 15)
    );
    assert_eq!((b.prior_count, b.prior_total), (2, 15));
    assert_eq!((a.target_mass, a.total_weight), (13.0, 13.0));
    assert_eq!((b.target_mass, b.total_weight), (2.0, 2.0));
    assert_relative_eq!(a.log_forward, (13.5f64 / 14.0).ln(), epsilon = 1e-12);
    assert_relative_eq!(b.log_forward, (2.5f64 / 3.0).ln(), epsilon = 1e-12);
    let (sa, sb) = (
        (14.0f64 / 17.0).ln() + (13.5f64 / 14.0).ln(),
        (3.0f64 / 17.0).ln() + (2.5f64 / 3.0).ln(),
    );
    assert_relative_eq!(a.score, sa, epsilon = 1e-12);
    assert_relative_eq!(b.score, sb, epsilon = 1e-12);
    // Eq. 1 normalised over the two actions.
    assert_relative_eq!(
        a.posterior,
        sa.exp() / (sa.exp() + sb.exp()),
        epsilon = 1e-12
    );
    assert_eq!(d.action, A);

    // 13 failed one-hand lifts: n_r(A) = 13 = n_h(A), the tie still goes to P_h (iteration 14).
    for _ in 0..13 {
        sel.observe_robot(A, &start, &on_table(0.0))
            .expect("valid states");
    }
    let d = at(&sel);
    assert_eq!(score(&d, A.0).forward_source, Some(ForwardSource::Human));
    assert_eq!(d.action, A);

    // The 14th failure tips it: P_r(A) = (0 + ½)/(14 + 1) (iteration 15).
    sel.observe_robot(A, &start, &on_table(0.0))
        .expect("valid states");
    let d = at(&sel);
    let a = score(&d, A.0);
    assert_eq!(
        (a.forward_source, a.n_robot, a.target_mass),
        (Some(ForwardSource::Robot), 14, 0.0)
    );
    assert_relative_eq!(a.log_forward, (0.5f64 / 15.0).ln(), epsilon = 1e-12);
    assert_relative_eq!(
        a.score,
        (14.0f64 / 17.0).ln() + (0.5f64 / 15.0).ln(),
        epsilon = 1e-12
    );
    assert_eq!(d.action, B);

    // Three successful two-hand lifts: n_r(B) = 3 > n_h(B) = 2 (iteration 18).
    for _ in 0..3 {
        sel.observe_robot(B, &start, &held(0.0))
            .expect("valid states");
    }
    let b = score(&at(&sel), B.0);
    assert_eq!(
        (b.forward_source, b.n_robot),
        (Some(ForwardSource::Robot), 3)
    );
    assert_relative_eq!(b.log_forward, (3.5f64 / 4.0).ln(), epsilon = 1e-12);

    // Iterations 18–39: 22 more B attempts, two of which fail (iteration 40).
    for i in 0..22 {
        let end = if i == 4 || i == 13 {
            on_table(0.02)
        } else {
            held(0.005)
        };
        sel.observe_robot(B, &start, &end).expect("valid states");
    }
    let d = at(&sel);
    let (a, b) = (score(&d, A.0), score(&d, B.0));
    assert_eq!((b.n_robot, b.target_mass, b.total_weight), (25, 23.0, 25.0));
    assert_relative_eq!(b.log_forward, (23.5f64 / 26.0).ln(), epsilon = 1e-12);
    assert_relative_eq!(
        b.score,
        (3.0f64 / 17.0).ln() + (23.5f64 / 26.0).ln(),
        epsilon = 1e-12
    );
    assert_relative_eq!(a.log_forward, (0.5f64 / 15.0).ln(), epsilon = 1e-12);
    assert!(
        b.posterior > 0.8,
        "two-hand lift is much more likely to reach the goal"
    );
    assert_eq!(d.action, B);
}

#[test]
fn actions_appear_while_watching_and_start_with_p_h() {
    let mut sel = watched();
    let g = goal(sel.outcome_grid());
    // A new HMM (a two-hand variant) appears mid-run, with one human demonstration.
    sel.observe_demonstration(ActionId(7), &on_table(0.0), &held(0.0), LIFT)
        .expect("valid states");
    let d = sel.select(&on_table(0.0), &g).expect("a decision");
    let v = score(&d, 7);
    assert_eq!(
        (v.n_human, v.n_robot, v.forward_source),
        (1, 0, Some(ForwardSource::Human))
    );
    // Three known actions now: prior (1 + 1)/(16 + 3).
    assert_relative_eq!(v.log_prior, (2.0f64 / 19.0).ln(), epsilon = 1e-12);
    assert_eq!(sel.actions().collect::<Vec<_>>(), vec![A, B, ActionId(7)]);
}
