//! `hoapimit mimic`: the robot's upper body follows a teacher's motion frame by frame
//! (paper §II, Fig. 2b) — retargeted, clamped to the joint limits, and every target pose
//! checked for self-collision before it is sent (§II-B).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use retarget::{Bvh, MappingConfig, RetargetedPose, Retargeter, TeacherFrame, TrajectorySummary};
use serde::Serialize;
use sim::{CollisionGuard, LinkId, World};

/// Arguments of `hoapimit mimic`.
#[derive(Debug, clap::Args)]
pub(crate) struct MimicArgs {
    /// BVH motion-capture file to follow (e.g. assets/mocap/115_02.bvh, CMU "pick box up").
    #[arg(long)]
    pub(crate) bvh: PathBuf,
    /// Joint mapping (skeleton joint names, axes, linear map); defaults to the shipped CMU
    /// cgspeed → HOAP-2 mapping (assets/retarget/cmu_cgspeed_hoap2.json).
    #[arg(long)]
    pub(crate) mapping: Option<PathBuf>,
    /// Scene file (robot, table, box, physics).
    #[arg(long, default_value = "assets/scenes/lab.json")]
    pub(crate) scene: PathBuf,
    /// Run as fast as possible instead of at the file's frame rate.
    #[arg(long)]
    pub(crate) fast: bool,
    /// Write the retargeted trajectory as CSV: frame,t,q0..q8,clamped,blocked (radians;
    /// `clamped` is the bit mask of clamped DOF, `blocked` 1 when the guard refused the pose).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Print a machine-readable summary as one JSON object.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Serialize)]
struct Blocked {
    frame: u64,
    pairs: Vec<(String, String)>,
}

#[derive(Serialize)]
struct Summary {
    bvh: String,
    frames: usize,
    frame_rate_hz: f64,
    /// Frames with at least one DOF clamped to a limit.
    clamped: usize,
    clamped_per_dof: [usize; 9],
    /// Frames whose pose the collision guard refused (the robot held its previous pose).
    blocked: usize,
    blocked_frames: Vec<Blocked>,
    /// Largest frame-to-frame change of each DOF in the retargeted trajectory, radians.
    max_jump_rad: [f64; 9],
    /// Largest |measured − commanded| joint angle in the simulator after the first second.
    max_tracking_error_rad: f64,
    wall_s: f64,
    realtime: bool,
}

/// Everything mimicry produced, for the CLI and for tests.
pub(crate) struct MimicRun {
    pub(crate) poses: Vec<RetargetedPose>,
    pub(crate) blocked: Vec<(u64, Vec<(LinkId, LinkId)>)>,
    pub(crate) max_tracking_error: f64,
}

/// Follows every frame of `bvh` on the simulated robot. `pace` is called before each frame
/// with that frame's time offset, so the caller decides between real time and fast.
pub(crate) fn follow(
    bvh: &Bvh,
    mapping: &MappingConfig,
    world: &mut World,
    mut pace: impl FnMut(f64),
    mut row: impl FnMut(&RetargetedPose, bool) -> Result<()>,
) -> Result<MimicRun> {
    let mut retargeter = Retargeter::for_skeleton(bvh.skeleton(), mapping)?;
    let guard = CollisionGuard::new(world.model());
    let dt_file = bvh.frame_time();
    let dt_sim = world.frame_dt();
    let mut sim_time = 0.0;
    let mut pairs = Vec::new();
    let mut run = MimicRun {
        poses: Vec::with_capacity(bvh.num_frames()),
        blocked: Vec::new(),
        max_tracking_error: 0.0,
    };
    for (k, frame) in bvh.frames().enumerate() {
        let t = k as f64 * dt_file;
        pace(t);
        let pose = retargeter
            .step(TeacherFrame::Skeleton(frame))
            .with_context(|| format!("frame {k}"))?;
        guard.check_into(&pose.q, &mut pairs)?;
        let blocked = !pairs.is_empty();
        if blocked {
            // §II-B: "If a collision is detected, the robot simply remains in its previous state."
            world.hold();
            run.blocked.push((pose.frame, pairs.clone()));
        } else {
            world.command(&pose.q)?;
        }
        // Advance the simulator to the frame's time (file and sim rates may differ).
        while sim_time < t + dt_file - 1e-9 {
            world.step();
            sim_time += dt_sim;
        }
        if t >= 1.0 {
            let measured = world.joint_angles();
            let commanded = world.commanded();
            for (m, c) in measured.iter().zip(&commanded) {
                run.max_tracking_error = run.max_tracking_error.max((m - c).abs());
            }
        }
        row(&pose, blocked)?;
        run.poses.push(pose);
    }
    Ok(run)
}

fn mapping(path: Option<&Path>) -> Result<MappingConfig> {
    Ok(match path {
        Some(p) => MappingConfig::from_path(p)?,
        None => MappingConfig::cmu_cgspeed()?,
    })
}

/// Runs the command.
pub(crate) fn run(args: &MimicArgs) -> Result<()> {
    let bvh = Bvh::from_path(&args.bvh)?;
    let mapping = mapping(args.mapping.as_deref())?;
    let mut world = World::from_scene_file(&args.scene)?;
    let mut csv = match &args.out {
        Some(p) => {
            let f =
                std::fs::File::create(p).with_context(|| format!("creating {}", p.display()))?;
            let mut w = std::io::BufWriter::new(f);
            writeln!(w, "frame,t,q0,q1,q2,q3,q4,q5,q6,q7,q8,clamped,blocked")?;
            Some(w)
        }
        None => None,
    };
    let dt = bvh.frame_time();
    let bar = indicatif::ProgressBar::new(bvh.num_frames() as u64);
    #[allow(clippy::disallowed_methods)] // the binary owns the wall clock
    let start = std::time::Instant::now();
    let realtime = !args.fast;
    let run = follow(
        &bvh,
        &mapping,
        &mut world,
        |t| {
            if realtime {
                // Absolute deadlines: lateness never accumulates.
                let deadline = start + std::time::Duration::from_secs_f64(t);
                #[allow(clippy::disallowed_methods)] // the binary owns the wall clock
                let now = std::time::Instant::now();
                if deadline > now {
                    std::thread::sleep(deadline - now);
                }
            }
            bar.inc(1);
        },
        |pose, blocked| {
            if let Some(w) = csv.as_mut() {
                write!(w, "{},{:.6}", pose.frame, pose.frame as f64 * dt)?;
                for q in pose.q {
                    write!(w, ",{q:.9}")?;
                }
                writeln!(w, ",{},{}", pose.clamped.bits(), u8::from(blocked))?;
            }
            Ok(())
        },
    )?;
    bar.finish_and_clear();
    if let Some(mut w) = csv {
        w.flush()?;
    }
    let traj = TrajectorySummary::from_poses(&run.poses);
    let summary = Summary {
        bvh: args.bvh.display().to_string(),
        frames: traj.frames,
        frame_rate_hz: bvh.frame_rate(),
        clamped: traj.clamped_frames,
        clamped_per_dof: traj.clamped_per_dof,
        blocked: run.blocked.len(),
        blocked_frames: run
            .blocked
            .iter()
            .map(|(f, p)| Blocked {
                frame: *f,
                pairs: p
                    .iter()
                    .map(|(a, b)| (a.urdf_name().to_string(), b.urdf_name().to_string()))
                    .collect(),
            })
            .collect(),
        max_jump_rad: traj.max_jump,
        max_tracking_error_rad: run.max_tracking_error,
        wall_s: start.elapsed().as_secs_f64(),
        realtime,
    };
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!(
            "{}: {} frames at {:.1} Hz",
            summary.bvh, summary.frames, summary.frame_rate_hz
        );
        println!(
            "  clamped frames: {} (per DOF {:?})",
            summary.clamped, summary.clamped_per_dof
        );
        println!("  blocked by the collision guard: {}", summary.blocked);
        for b in &summary.blocked_frames {
            println!("    frame {}: {:?}", b.frame, b.pairs);
        }
        println!(
            "  max frame-to-frame jump (rad): {:.3?}",
            summary.max_jump_rad
        );
        println!(
            "  max tracking error after 1 s (rad): {:.4}",
            summary.max_tracking_error_rad
        );
        println!(
            "  wall time: {:.2} s ({})",
            summary.wall_s,
            if realtime { "real time" } else { "fast" }
        );
    }
    Ok(())
}
