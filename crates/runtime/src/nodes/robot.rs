//! The robot node: the simulated HOAP-2 at its table with the box (`sim::World`). It steps
//! one 1/120 s frame per robot command — tick k only on the learner's command for tick k, so
//! robot and learner run in lockstep at any speed — and publishes the measured world (the box
//! in O_r, the link poses) after each step. A command with [`COMMAND_RESET_WORLD`] puts the
//! robot at rest and the box back at its start — as imprecisely as the scene's
//! `reset_noise` says a human does it (footnote 4), seeded — and that reset is published as
//! an event with the box where it landed (DESIGN.md "Resetting the world").

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::time::Duration;

use anyhow::{Context, Result};
use pipeline::{CommandMode, MAX_LINKS};
use pipeline::{Event, EventKind, LinkPose, NodeContext, RobotCommand, Stamper, Wire, WorldState};

use super::Env;
use crate::run::{COMMAND_RESET_WORLD, SOURCE_ROBOT, robot_object};

/// The measured world at capture time `t`.
fn world_state(world: &sim::World, header: pipeline::Header) -> WorldState {
    let mut w = WorldState {
        header,
        object_count: 1,
        ..WorldState::ZERO
    };
    w.objects[0] = robot_object(world);
    let mut n = 0;
    for (link, pose) in world.body_poses().into_iter().take(MAX_LINKS) {
        let t = pose.translation.vector;
        let q = pose.rotation.coords;
        w.links[n] = LinkPose {
            link_id: link.index() as u32,
            reserved: 0,
            translation: [t.x, t.y, t.z],
            rotation: [q.x, q.y, q.z, q.w],
        };
        n += 1;
    }
    w.link_count = n as u32;
    w
}

/// Runs the node until stopped.
pub(super) fn run(ctx: &NodeContext, env: &Env) -> Result<()> {
    let run = &env.run;
    let commands = ctx.subscriber::<RobotCommand>()?;
    let world_pub = ctx.publisher::<WorldState>()?;
    let events = ctx.publisher::<Event>()?;
    let (scene, model) = run.load_scene()?;
    let mut world = sim::World::new(&scene, &model).context("building the robot's world")?;
    env.mark_ready(ctx.name())?;
    let mut states = Stamper::new(SOURCE_ROBOT);
    let mut resets = Stamper::new(SOURCE_ROBOT);
    let mut pending: BTreeMap<u64, RobotCommand> = BTreeMap::new();
    // Tick 0 is the initial world; commands start at tick 1.
    let mut next = 1u64;
    let mut unknown = 0u64;
    let mut resets_done = 0u64;
    ctx.wait_loop(&[&commands], Duration::from_millis(100), |_| {
        commands.drain(|c| {
            if c.header.sequence >= next {
                pending.insert(c.header.sequence, c);
            }
        })?;
        while let Some(c) = pending.remove(&next) {
            // The world is measured at the tick the command is for.
            let t = c.header.capture_time_ns;
            if c.flags & COMMAND_RESET_WORLD != 0 {
                // The human puts the box back, as precisely as the scene says: seeded by the
                // run and the reset's number, so a replay puts it back the same way.
                resets_done += 1;
                let seed = run
                    .seed
                    .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                    .wrapping_add(resets_done);
                if let Err(e) = world.reset_imprecise(seed) {
                    return Err(pipeline::Error::Body(format!(
                        "resetting the world: {}",
                        pipeline::chain(&e)
                    )));
                }
                let e =
                    Event::with_object(resets.stamp(t), EventKind::BoxReset, robot_object(&world));
                events.send(&e)?;
            } else {
                match CommandMode::from_code(c.mode) {
                    Some(CommandMode::Mimic | CommandMode::Playback) => {
                        // The learner's player already clamped and guard-checked the pose;
                        // the world refuses only non-finite targets (then it holds).
                        if world.command(&c.joints).is_err() {
                            world.hold();
                        }
                    }
                    Some(CommandMode::Hold) => world.hold(),
                    _ => {
                        unknown += 1;
                        world.hold();
                    }
                }
            }
            // A world at rest with its set-point held is not simulated (`sim::World`).
            world.step();
            world_pub.send(&world_state(&world, states.stamp(t)))?;
            next += 1;
        }
        Ok(ControlFlow::Continue(()))
    })?;
    if unknown > 0 {
        eprintln!("robot: {unknown} command(s) of an unknown mode were held");
    }
    Ok(())
}
