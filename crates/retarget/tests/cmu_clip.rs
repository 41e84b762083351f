//! Acceptance tests on the real CMU clip(s) in `assets/mocap/` (issue 5): loading, T-pose
//! FK symmetry, hand-checked joint extraction, and a smooth in-limit trajectory.
//!
//! Not here: "the guard blocks no frame of natural motion" needs the `sim` crate's
//! collision guard, which this crate must not depend on (DESIGN.md layering); that test
//! belongs with `hoapimit mimic` (top-level `tests/`), feeding these same `q` targets
//! through the guard.
//!
//! Frames used below (cgspeed convention, see `retarget::extract`): BVH y up, x to the
//! actor's left, z forward; robot x forward, y left, z up; `C` maps BVH → robot
//! (`(x, y, z)_bvh ↦ (z, x, y)_robot`), so a BVH rotation about x/y/z becomes a robot
//! rotation about y/z/x: `C·Rx_bvh(a)·Cᵀ = Ry(a)`, `C·Ry_bvh(a)·Cᵀ = Rz(a)`,
//! `C·Rz_bvh(a)·Cᵀ = Rx(a)`.

mod common;

use approx::assert_relative_eq;
use common::{channel, clip, clip_bytes, deg, mocap_dir, retargeter, urdf_limits};
use retarget::nalgebra::{Matrix3, Vector3};
use retarget::{Axes, LinearMap, Pose, Retargeter, TeacherFrame};
use vocabulary::{Dof, NUM_DOF};

/// Expected counts of every clip shipped in `assets/mocap/` (from the CMU/cgspeed README).
/// A clip added without an entry here fails `every_clip_in_assets_loads_with_its_counts`.
const CLIPS: &[(&str, usize, usize, usize)] = &[
    // file, frames, channels, joints
    ("115_02.bvh", 401, 96, 31),
    ("115_03.bvh", 453, 96, 31),
    ("115_04.bvh", 382, 96, 31),
    ("115_05.bvh", 586, 96, 31),
];

/// Each shipped clip starts with exactly one reference pose (the converter's T-pose, as the
/// mocap README says), and no captured frame of any clip is one.
#[test]
fn the_reference_pose_is_found_in_every_clip_and_only_at_its_start() {
    let config = retarget::MappingConfig::cmu_cgspeed().unwrap();
    for &(name, ..) in CLIPS {
        let bvh = retarget::Bvh::from_path(mocap_dir().join(name)).unwrap();
        let mut r = retarget::ReferencePose::new(bvh.skeleton(), &config).unwrap();
        assert_eq!(r.leading(&bvh).unwrap(), 1, "{name}");
        let later = (1..bvh.num_frames())
            .filter(|&i| {
                r.is_reference(bvh.skeleton(), bvh.frame(i).unwrap())
                    .unwrap()
            })
            .count();
        assert_eq!(later, 0, "{name}: a captured frame taken for a T-pose");
    }
}

#[test]
fn every_clip_in_assets_loads_with_its_counts() {
    let mut seen = 0;
    for entry in std::fs::read_dir(mocap_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("bvh") {
            continue;
        }
        let name = path.file_name().unwrap().to_str().unwrap().to_owned();
        let &(_, frames, channels, joints) = CLIPS
            .iter()
            .find(|c| c.0 == name)
            .unwrap_or_else(|| panic!("{name}: add its expected counts to CLIPS"));
        let bvh = retarget::Bvh::from_path(&path).unwrap();
        assert_eq!(bvh.num_frames(), frames, "{name}");
        assert_eq!(bvh.skeleton().num_channels(), channels, "{name}");
        assert_eq!(bvh.skeleton().len(), joints, "{name}");
        assert_relative_eq!(bvh.frame_rate(), 120.0, max_relative = 1e-4);

        // An independent oracle: count the motion lines and their values by plain text
        // splitting (both line ends), without the parser.
        let text = String::from_utf8(std::fs::read(&path).unwrap()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let start = lines
            .iter()
            .position(|l| l.trim_start().starts_with("Frame Time"))
            .unwrap()
            + 1;
        let rows: Vec<&str> = lines[start..]
            .iter()
            .copied()
            .filter(|l| !l.trim().is_empty())
            .collect();
        assert_eq!(rows.len(), frames, "{name}");
        assert!(
            rows.iter()
                .all(|r| r.split_whitespace().count() == channels),
            "{name}"
        );
        // The parser's first and last values agree with the text.
        let last: f64 = rows[frames - 1]
            .split_whitespace()
            .last()
            .unwrap()
            .parse()
            .unwrap();
        assert_eq!(bvh.frame(frames - 1).unwrap()[channels - 1], last);
        seen += 1;
    }
    assert!(seen >= 1, "no clip found in {}", mocap_dir().display());
}

#[test]
fn clip_with_crlf_and_lf_lines_parses_like_pure_lf() {
    let bytes = clip_bytes();
    assert!(
        bytes.windows(2).any(|w| w == b"\r\n"),
        "the shipped clip keeps its CRLF lines"
    );
    let lf: Vec<u8> = bytes.iter().copied().filter(|&b| b != b'\r').collect();
    assert_eq!(
        retarget::Bvh::parse(&lf).unwrap(),
        retarget::Bvh::parse(&bytes).unwrap()
    );
}

/// Mirror a BVH-frame vector left ↔ right (x ↦ −x).
fn mirror(v: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(-v.x, v.y, v.z)
}

#[test]
fn tpose_fk_is_left_right_symmetric() {
    let bvh = clip();
    let s = bvh.skeleton();
    let mut pose = Pose::new(s);
    s.forward_kinematics(bvh.frame(0).unwrap(), &mut pose)
        .unwrap();
    let pos = |n: &str| pose.position(s.joint_index(n).unwrap()).unwrap().coords;
    let hips = pos("Hips");
    let chains = [
        ["LeftArm", "LeftForeArm", "LeftHand"],
        ["LeftUpLeg", "LeftLeg", "LeftFoot"],
    ];
    for chain in chains {
        let right: Vec<String> = chain
            .iter()
            .map(|n| n.replacen("Left", "Right", 1))
            .collect();
        for k in 0..3 {
            // Positions: the actor's skeleton is not exactly symmetric (LeftArm sits 3.81
            // units sideways of the spine, RightArm 3.49; the left thigh is 7.27 units
            // long, the right 6.81), so mirrored positions agree to 7 % of the distance
            // from the hips (measured: at most 6.2 %).
            let l = pos(chain[k]) - hips;
            let r = mirror(pos(&right[k]) - hips);
            assert!(
                (l - r).norm() < 0.07 * l.norm(),
                "{}: {l:?} vs mirrored {r:?}",
                chain[k]
            );
        }
        for k in 0..2 {
            // Segment directions: symmetric to 0.5° (the T-pose set-up angles are ±8° for
            // the arms and ±21° for the thighs, mirrored exactly).
            let l = (pos(chain[k + 1]) - pos(chain[k])).normalize();
            let r = mirror(pos(&right[k + 1]) - pos(&right[k])).normalize();
            let angle = l.dot(&r).clamp(-1.0, 1.0).acos();
            assert!(
                angle < deg(0.5),
                "{} segment: {:.3}°",
                chain[k],
                angle.to_degrees()
            );
        }
    }
    // The T-pose arms point out sideways, drooping 8° (LeftArm Zrotation = −8).
    let upper = (pos("LeftForeArm") - pos("LeftArm")).normalize();
    assert_relative_eq!(
        upper,
        Vector3::new(deg(8.0).cos(), -deg(8.0).sin(), 0.0),
        epsilon = 1e-9
    );
}

#[test]
fn tpose_angles_match_hand_computation() {
    // Frame 0 is the cgspeed T-pose: every spine and shoulder rotation 0, LeftArm
    // Zrotation = −8°, RightArm +8°, forearms 0.
    //
    // Left upper arm relative to Spine1, robot axes: A = C·Rz_bvh(−8°)·Cᵀ = Rx(−8°).
    // Rest frame: bone (4.93, 0, 0)_bvh ↦ x₀ = (0, 1, 0); hinge (0, −cos30°, sin30°)_bvh
    // ↦ (sin30°, 0, −cos30°), y₀ = −that = (−½, 0, √3/2), z₀ = x₀ × y₀ = (√3/2, 0, ½):
    // H₀ = Rz(90°)·Rx(60°).
    // H = Rx(−8°)·Rz(90°)·Rx(60°). Rx(−8°)·Rz(90°) = Rz(90°)·Ry(8°) (conjugating by Rz(90°)
    // turns an x rotation into one about Rz(−90°)·x = −y), and Rz(90°)·Ry(8°) =
    // Ry(90°)·Rz(82°)·Rx(−90°) (both send x to (0, cos8°, −sin8°) and y to (−1, 0, 0)), so
    // H = Ry(90°)·Rz(82°)·Rx(−30°): pitch 90°, roll 82°, twist −30°.
    // Elbow: no forearm rotation → 0. Waist: no spine rotation → 0.
    // Right arm: the mirror image (M = diag(1, −1, 1), H_R = M·H_L·M) negates roll and
    // twist and keeps pitch and elbow: (90°, −82°, +30°, 0).
    let bvh = clip();
    let mut r = retargeter(&bvh);
    let p = r
        .step(TeacherFrame::Skeleton(bvh.frame(0).unwrap()))
        .unwrap();
    let want = [0.0, 90.0, 82.0, -30.0, 0.0, 90.0, -82.0, 30.0, 0.0].map(deg);
    for (i, w) in want.iter().enumerate() {
        assert_relative_eq!(p.human[i], w, epsilon = 1e-9);
        assert_relative_eq!(p.q[i], w, epsilon = 1e-9);
    }
    // All within the HOAP-2 limits; the arms are 8° from the shoulder's gimbal but the
    // first frame has no history, so the decomposition is exact.
    assert!(p.clamped.is_empty());
}

#[test]
fn hand_checked_frame_matches_hand_computation() {
    // The T-pose row with three edits:
    // * LowerBack Xrotation = 30°: the chest relative to the pelvis is
    //   C·Rx_bvh(30°)·Cᵀ = Ry(30°) → waist pitch +30° (bending forward).
    // * LeftArm Zrotation = −90° (arm hanging): H = Rx(−90°)·Rz(90°)·Rx(60°). Its x column
    //   is Rx(−90°)·(0, 1, 0) = (0, 0, −1) (arm down), its y column
    //   Rx(−90°)·Rz(90°)·(0, ½, √3/2) = Rx(−90°)·(−½, 0, √3/2) = (−½, √3/2, 0).
    //   Ry(p)·Rz(r)·Rx(t) with p = 90°, r = 0 has x column (0, 0, −1) and y column
    //   Ry(90°)·(0, cos t, sin t) = (sin t, cos t, 0) → sin t = −½, cos t = √3/2:
    //   pitch 90°, roll 0, twist −30°.
    // * LeftForeArm (Z, Y, X) = (90°, −60°, −60°): Rz(90°)·Ry(−60°)·Rx(−60°) is the 90°
    //   rotation about the hinge a = (0, −√3/2, ½): R = a·aᵀ + [a]× =
    //   [[0, −½, −√3/2], [½, ¾, −√3/4], [√3/2, −√3/4, ¼]], whose Z-Y-X angles are
    //   β = −asin(R₂₀) = −60°, α = atan2(R₁₀, R₀₀) = 90°, γ = atan2(R₂₁, R₂₂) = −60°.
    //   A rotation by 90° about the hinge is, in the upper-arm frame, Rot(−y, 90°) =
    //   Ry(−90°) → elbow −90°.
    // The right arm keeps its T-pose angles (90°, −82°, 30°, 0).
    let bvh = clip();
    let mut row = bvh.frame(0).unwrap().to_vec();
    row[channel(&bvh, "LowerBack", 2)] = 30.0;
    row[channel(&bvh, "LeftArm", 0)] = -90.0;
    let fa = channel(&bvh, "LeftForeArm", 0);
    row[fa..fa + 3].copy_from_slice(&[90.0, -60.0, -60.0]);
    let mut r = retargeter(&bvh);
    let p = r.step(TeacherFrame::Skeleton(&row)).unwrap();
    let want = [30.0, 90.0, 0.0, -30.0, -90.0, 90.0, -82.0, 30.0, 0.0].map(deg);
    for (i, w) in want.iter().enumerate() {
        assert_relative_eq!(p.q[i], w, epsilon = 1e-9);
    }
    assert!(p.clamped.is_empty());
}

fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

#[test]
fn real_frames_match_a_geometric_computation_from_fk_positions() {
    // An independent oracle for the arm angles of real frames, from joint *positions* only
    // (no rest frame, no Euler decomposition of rotations): in the chest frame (robot
    // axes) the upper-arm direction of the robot is d = (cos r cos p, sin r, −cos r sin p),
    // so r = asin(d_y), p = atan2(−d_z, d_x); the elbow is minus the angle between upper
    // arm and forearm; and the forearm in the upper-arm frame is
    // Rz(r)ᵀ·Ry(p)ᵀ·f = (cos e, sin e·sin t, −sin e·cos t), so t = atan2(−f_y, f_z) for a
    // flexed elbow. Exact when the elbow is a hinge about the configured axis — which the
    // CMU forearm is, to 0.0002°.
    let bvh = clip();
    let s = bvh.skeleton();
    let c = *Axes::cmu_cgspeed().matrix();
    let mut r = retargeter(&bvh);
    let poses = r.retarget_clip(&bvh).unwrap();
    let mut pose = Pose::new(s);
    let mut checked = 0;
    for frame in [150, 200, 300] {
        s.forward_kinematics(bvh.frame(frame).unwrap(), &mut pose)
            .unwrap();
        let chest = *pose
            .rotation(s.joint_index("Spine1").unwrap())
            .unwrap()
            .matrix();
        let pos = |n: &str| pose.position(s.joint_index(n).unwrap()).unwrap().coords;
        let to_chest = |v: Vector3<f64>| (c * chest.transpose() * v).normalize();
        for (side, k) in [("Left", 1), ("Right", 5)] {
            let d = to_chest(pos(&format!("{side}ForeArm")) - pos(&format!("{side}Arm")));
            let f = to_chest(pos(&format!("{side}Hand")) - pos(&format!("{side}ForeArm")));
            let roll = d.y.asin();
            let pitch = (-d.z).atan2(d.x);
            let elbow = -d.dot(&f).clamp(-1.0, 1.0).acos();
            let fl = rot_z(roll).transpose() * rot_y(pitch).transpose() * f;
            let twist = (-fl.y).atan2(fl.z);
            assert!(
                elbow < deg(-20.0),
                "frame {frame}: elbow flexed enough for twist"
            );
            let q = poses[frame].q;
            for (i, want) in [pitch, roll, twist, elbow].into_iter().enumerate() {
                assert!(
                    (q[k + i] - want).abs() < 1e-4,
                    "frame {frame} {side} DOF {}: {} vs geometric {}",
                    k + i,
                    q[k + i],
                    want
                );
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 6);
}

#[test]
fn whole_clip_is_smooth_within_limits_and_deterministic() {
    let bvh = clip();
    let mut r = retargeter(&bvh);
    let poses = r.retarget_clip(&bvh).unwrap();
    assert_eq!(poses.len(), bvh.num_frames());
    let limits = urdf_limits();
    // Frame 0 is the converter's T-pose, not captured motion (assets/mocap/README.md):
    // smoothness is checked over the captured frames 1..=400.
    let mut max_jump = [0.0f64; NUM_DOF];
    for w in poses[1..].windows(2) {
        for (i, m) in max_jump.iter_mut().enumerate() {
            *m = m.max((w[1].q[i] - w[0].q[i]).abs());
        }
    }
    for (i, j) in max_jump.iter().enumerate() {
        // Observed ≤ 0.064 rad (7.6 rad/s at 120 Hz, the quickest arm swing); a ±π flip
        // or a branch switch would be ≥ 1 rad.
        assert!(*j < 0.1, "{}: jump {j} rad", Dof::ALL[i].name());
    }
    for p in &poses {
        assert!(limits.contains(&p.q), "frame {}", p.frame);
        for i in 0..NUM_DOF {
            let outside =
                (p.unclamped[i] - p.unclamped[i].clamp(limits.lower()[i], limits.upper()[i])).abs();
            assert_eq!(
                p.clamped.contains(Dof::ALL[i]),
                outside > 0.0,
                "frame {} DOF {i}",
                p.frame
            );
            // The extraction itself lands near the robot's range: at most the human's
            // slight back arch (−6.5° vs the −1° waist limit) and the left arm crossing
            // 3.8° towards the body (−1° roll limit) are outside.
            assert!(
                outside < 0.15,
                "frame {} DOF {i} is {outside} rad outside",
                p.frame
            );
        }
        // Natural box-lifting motion stays far from the shoulder singularity.
        if p.frame > 0 {
            assert!(p.near_singular.is_empty(), "frame {}", p.frame);
        }
    }
    // The bend: the waist reaches ~54° while picking the box up.
    let waist_max = poses.iter().map(|p| p.q[0]).fold(f64::MIN, f64::max);
    assert!(
        (deg(50.0)..deg(58.0)).contains(&waist_max),
        "waist max {waist_max}"
    );
    // Determinism: a second run is bit-identical.
    let again = r.retarget_clip(&bvh).unwrap();
    assert_eq!(poses, again);
}

#[test]
fn simulated_teacher_joint_frames_take_the_same_path() {
    // The simulated teacher emits robot-DOF angles; fed the angles extracted from the clip,
    // a joint-space retargeter with the same (identity) map and limits gives the same
    // targets as the skeleton path, frame for frame.
    let bvh = clip();
    let poses = retargeter(&bvh).retarget_clip(&bvh).unwrap();
    let mut joint = Retargeter::joint_space(LinearMap::identity(), urdf_limits());
    for p in &poses {
        let q = joint.step(TeacherFrame::Joints(&p.human)).unwrap();
        assert_eq!(q.q, p.q);
        assert_eq!(q.clamped, p.clamped);
    }
}

#[test]
fn calibration_fit_from_the_clip_recovers_a_known_map() {
    // Calibration pairs (extracted human angles, robot targets) made with a known per-DOF
    // map; the least-squares fit recovers it and the refitted retargeter reproduces the
    // targets.
    let bvh = clip();
    let poses = retargeter(&bvh).retarget_clip(&bvh).unwrap();
    let gain = [1.2, 0.9, 1.1, 0.8, 1.0, 0.9, 1.1, 0.8, 1.0];
    let offset = [0.05, -0.1, 0.02, 0.0, 0.1, -0.1, -0.02, 0.0, 0.1];
    let truth = LinearMap::diagonal(gain, offset).unwrap();
    let pairs: Vec<_> = poses
        .iter()
        .map(|p| retarget::CalibrationPair {
            human: p.human,
            robot: truth.apply(&p.human),
        })
        .collect();
    let fit = LinearMap::fit_per_dof(&pairs).unwrap();
    assert_relative_eq!(fit.matrix(), truth.matrix(), epsilon = 1e-9);
    assert_relative_eq!(fit.offset(), truth.offset(), epsilon = 1e-9);
    let affine = LinearMap::fit_affine(&pairs).unwrap();
    assert_relative_eq!(affine.matrix(), truth.matrix(), epsilon = 1e-6);
}
