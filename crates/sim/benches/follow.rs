//! The nearest-safe-pose path of mimicry, which runs inside the 120 Hz frame loop: the time
//! of one `SafeFollower::follow` on frames where the guard refuses the speed-limited pose
//! (percentiles; issue 15's target is p99 ≤ 100 µs), and the brute-force cross-check of every
//! pose it sends over 200 000 frames (CI's test runs 10 000).
//!
//! Frames come from a follower driven from random free poses into random colliding targets
//! for half a second each, then toward a random target: the robot runs into its own body and
//! slides along it, as a mimicked box carry does.
//!
//! `cargo bench -p sim --bench follow`

use std::hint::black_box;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use sim::{CollisionGuard, RobotModel, SafeFollower};
use vocabulary::Joints;

const DT: f64 = 1.0 / 120.0;

fn random_pose(model: &RobotModel, rng: &mut impl Rng) -> Joints {
    let l = model.limits();
    std::array::from_fn(|i| rng.random_range(l.lower()[i]..=l.upper()[i]))
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

#[allow(clippy::disallowed_methods)] // Benchmarks may read the wall clock (clippy.toml).
fn main() {
    let model = RobotModel::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/hoap2.urdf"
    ))
    .expect("urdf");
    let guard = CollisionGuard::new(&model);
    let limits = model.motion_limits(50.0).expect("limits");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(15);
    let (mut limited, mut free, mut checks) = (Vec::new(), Vec::new(), Vec::new());
    let (mut frames, mut held, mut colliding) = (0usize, 0usize, 0usize);
    while frames < 200_000 {
        let start = random_pose(&model, &mut rng);
        if !guard.is_free(&start) {
            continue;
        }
        let mut f = SafeFollower::new(limits, DT, &start, &guard).expect("follower");
        for k in 0..2 {
            let target = loop {
                let q = random_pose(&model, &mut rng);
                if k == 1 || !guard.is_free(&q) {
                    break q;
                }
            };
            for _ in 0..[60, 20][k] {
                let t = Instant::now();
                let out = f.follow(&guard, black_box(&target)).expect("finite");
                let s = t.elapsed().as_secs_f64();
                if out.collision_limited {
                    limited.push(s);
                    checks.push(f64::from(out.checks));
                } else {
                    free.push(s);
                }
                held += usize::from(out.held);
                colliding += usize::from(
                    !guard
                        .check_brute_force(&out.sent)
                        .expect("finite")
                        .is_empty(),
                );
                frames += 1;
            }
        }
    }
    for v in [&mut limited, &mut free, &mut checks] {
        v.sort_by(f64::total_cmp);
    }
    let us = |v: &[f64], p: f64| percentile(v, p) * 1e6;
    println!(
        "follow, {frames} frames: {} collision-limited ({held} held), {} free",
        limited.len(),
        free.len()
    );
    println!(
        "  collision-limited frame: median {:.1} µs, p99 {:.1} µs, max {:.1} µs; guard checks median {}, p99 {}, max {}",
        us(&limited, 0.5),
        us(&limited, 0.99),
        us(&limited, 1.0),
        percentile(&checks, 0.5),
        percentile(&checks, 0.99),
        percentile(&checks, 1.0)
    );
    println!(
        "  free frame:              median {:.1} µs, p99 {:.1} µs",
        us(&free, 0.5),
        us(&free, 0.99)
    );
    println!("  poses sent that collide by brute force: {colliding}");
    assert_eq!(colliding, 0, "the guard let a colliding pose through");
}
