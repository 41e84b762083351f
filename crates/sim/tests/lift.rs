//! The paper's central fact (§IV-B), from physics alone: the adult teacher lifts the box
//! with one hand and with two; the small robot, replaying the same joint angles, cannot lift
//! it with one hand but usually can with two.

mod common;

use common::{STATES, lab, replay, robot_lifted, teacher_displacement};
use sim::{Action, ActionKind, CollisionGuard, Instructor, Teacher, World};

const TRIALS: u64 = 20;

fn trials(kind: ActionKind) -> (Vec<bool>, Vec<f64>) {
    let mut teacher_rises = Vec::new();
    let mut tilts = Vec::new();
    let (scene, model) = lab();
    let mut teacher = Teacher::new(&scene, &model).unwrap();
    let mut world = World::new(&scene, &model).unwrap();
    let guard = CollisionGuard::new(&model);
    let roster = Instructor::roster();
    let mut lifted = Vec::new();
    let mut rises = Vec::new();
    for seed in 0..TRIALS {
        let instructor = &roster[(seed % 3) as usize];
        let action = Action {
            kind,
            variant: (seed % 3) as u8,
        };
        let demo = teacher.demonstrate(action, instructor, seed, 0.0).unwrap();
        // The teacher itself always succeeds: its box ends well above the table.
        let d = teacher_displacement(&teacher, &demo);
        assert!(
            d[2] > 0.2,
            "teacher {kind:?} v{} seed {seed} ({}) raised its box only {:.3} m",
            action.variant,
            instructor.name,
            d[2]
        );
        teacher_rises.push(d[2]);
        let r = replay(&mut world, &guard, &demo);
        rises.push(r.final_object[2] - r.start_object[2]);
        tilts.push(r.final_object[3].abs().max(r.final_object[4].abs()));
        lifted.push(robot_lifted(&r));
    }
    println!("{kind:?}: teacher rises {teacher_rises:.3?}; robot final tilts {tilts:.2?}");
    (lifted, rises)
}

#[test]
fn robot_cannot_lift_the_box_with_one_hand() {
    let (lifted, rises) = trials(ActionKind::LiftOneHand);
    let n = lifted.iter().filter(|&&l| l).count();
    println!("one-handed: robot lifted {n}/{TRIALS}; rises {rises:.3?}");
    assert_eq!(n, 0, "a 5 cm hand cannot pinch the box: rises {rises:?}");
    assert!(
        rises.iter().all(|&r| r < 0.02),
        "the box stays down: {rises:?}"
    );
}

#[test]
fn robot_usually_lifts_the_box_with_two_hands() {
    let (lifted, rises) = trials(ActionKind::LiftTwoHands);
    let n = lifted.iter().filter(|&&l| l).count();
    println!(
        "two-handed: robot lifted {n}/{TRIALS} (replaying {STATES} state means); rises {rises:.3?}"
    );
    assert!(
        n * 10 >= TRIALS as usize * 8,
        "only {n}/{TRIALS}: rises {rises:?}"
    );
}
