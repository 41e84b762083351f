//! JSON messages and JSON schemas for the Foxglove channels and our own JSON channels.
//!
//! JSON cannot carry NaN or ±Inf: every non-finite number is written as `null` (the schemas
//! allow it). Finite `f64` values are written in shortest round-trip form, so they read back
//! bit for bit. The raw channels keep the exact bytes either way; replay uses only those.

use serde_json::{Value, json};
use vocabulary::Selection;

use crate::messages::{
    CommandMode, Decision, Event, EventKind, ForwardModel, JOINT_NAMES, LinkPose, MAX_ACTIONS,
    Mode, ModelUpdate, NONE_ID, ObjectPose, Origin, RECOGNITION_NOVEL, RecognitionPosterior,
    RetargetedPose, RobotCommand, UpdateKind, WorldState,
};

/// A robot collision box drawn in the `foxglove.SceneUpdate` channel (paper Fig. 6).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollisionBox {
    /// Entity id.
    pub id: String,
    /// Frame the box is attached to (a link name).
    pub frame_id: String,
    /// Box centre in that frame, metres.
    pub center: [f64; 3],
    /// Box orientation in that frame, quaternion `(x, y, z, w)`.
    pub rotation: [f64; 4],
    /// Edge lengths, metres.
    pub size: [f64; 3],
}

/// A JSON number, or `null` for NaN/±Inf.
pub(crate) fn num(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

fn nums(xs: &[f64]) -> Value {
    Value::Array(xs.iter().copied().map(num).collect())
}

/// Foxglove `time`: `{sec, nsec}` from nanoseconds.
pub(crate) fn time(ns: u64) -> Value {
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

fn id_or_null(id: u32) -> Value {
    if id == NONE_ID {
        Value::Null
    } else {
        json!(id)
    }
}

/// Frame name of an origin.
pub(crate) fn origin_frame(code: u32) -> String {
    match Origin::from_code(code) {
        Some(Origin::Mocap) => "O_v".into(),
        Some(Origin::Human) => "O_h".into(),
        Some(Origin::Robot) => "O_r".into(),
        _ => format!("origin_{code}"),
    }
}

/// Quaternion `(x, y, z, w)` of `Rz(θz)·Ry(θy)·Rx(θx)`.
pub fn quaternion_from_euler(theta_x: f64, theta_y: f64, theta_z: f64) -> [f64; 4] {
    let (sr, cr) = (theta_x / 2.0).sin_cos();
    let (sp, cp) = (theta_y / 2.0).sin_cos();
    let (sy, cy) = (theta_z / 2.0).sin_cos();
    [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]
}

fn name_of(names: &[String], id: u32, stem: &str) -> String {
    names
        .get(id as usize)
        .cloned()
        .unwrap_or_else(|| format!("{stem}{id}"))
}

fn vec3(v: [f64; 3]) -> Value {
    json!({ "x": num(v[0]), "y": num(v[1]), "z": num(v[2]) })
}

fn quat(q: [f64; 4]) -> Value {
    json!({ "x": num(q[0]), "y": num(q[1]), "z": num(q[2]), "w": num(q[3]) })
}

fn object_frame(o: &ObjectPose, object_names: &[String]) -> String {
    name_of(object_names, o.object_id, "object")
}

/// `foxglove.FrameTransforms` of a world state: every link under `O_r`, every valid object
/// under its origin's frame.
pub fn frame_transforms(w: &WorldState, link_names: &[String], object_names: &[String]) -> Value {
    let t = time(w.header.capture_time_ns);
    let mut transforms: Vec<Value> = w
        .links()
        .iter()
        .map(|l: &LinkPose| {
            json!({
                "timestamp": t,
                "parent_frame_id": "O_r",
                "child_frame_id": name_of(link_names, l.link_id, "link"),
                "translation": vec3(l.translation),
                "rotation": quat(l.rotation),
            })
        })
        .collect();
    for o in w.objects().iter().filter(|o| o.is_valid()) {
        let p = o.pose;
        transforms.push(json!({
            "timestamp": t,
            "parent_frame_id": origin_frame(o.origin),
            "child_frame_id": object_frame(o, object_names),
            "translation": vec3([p[0], p[1], p[2]]),
            "rotation": quat(quaternion_from_euler(p[3], p[4], p[5])),
        }));
    }
    json!({ "transforms": transforms })
}

fn cube_entity(
    t: &Value,
    id: &str,
    frame_id: &str,
    center: [f64; 3],
    rot: [f64; 4],
    size: [f64; 3],
    color: [f64; 4],
) -> Value {
    json!({
        "timestamp": t,
        "frame_id": frame_id,
        "id": id,
        "lifetime": { "sec": 0, "nsec": 0 },
        "frame_locked": true,
        "metadata": [],
        "arrows": [],
        "cubes": [{
            "pose": { "position": vec3(center), "orientation": quat(rot) },
            "size": vec3(size),
            "color": { "r": color[0], "g": color[1], "b": color[2], "a": color[3] },
        }],
        "spheres": [],
        "cylinders": [],
        "lines": [],
        "triangles": [],
        "texts": [],
        "models": [],
    })
}

/// `foxglove.SceneUpdate` with the robot's collision boxes (frame-locked to their links) and
/// each valid object drawn as a box of edge lengths σ in its own frame.
pub fn scene_update(
    capture_time_ns: u64,
    boxes: &[CollisionBox],
    objects: &[ObjectPose],
    object_names: &[String],
) -> Value {
    let t = time(capture_time_ns);
    let mut entities: Vec<Value> = boxes
        .iter()
        .map(|b| {
            cube_entity(
                &t,
                &b.id,
                &b.frame_id,
                b.center,
                b.rotation,
                b.size,
                [0.9, 0.3, 0.2, 0.35],
            )
        })
        .collect();
    for o in objects.iter().filter(|o| o.is_valid()) {
        let frame = object_frame(o, object_names);
        let p = o.pose;
        entities.push(cube_entity(
            &t,
            &frame,
            &frame,
            [0.0; 3],
            [0.0, 0.0, 0.0, 1.0],
            [p[6], p[7], p[8]],
            [0.8, 0.6, 0.2, 0.8],
        ));
    }
    json!({ "deletions": [], "entities": entities })
}

/// `foxglove.JointStates` of nine joint angles in [`JOINT_NAMES`] order.
pub fn joint_states(capture_time_ns: u64, joints: &[f64; 9]) -> Value {
    let joints: Vec<Value> = JOINT_NAMES
        .iter()
        .zip(joints)
        .map(|(name, q)| json!({ "name": name, "position": num(*q) }))
        .collect();
    json!({ "timestamp": time(capture_time_ns), "joints": joints })
}

/// `foxglove.JointStates` of a robot command.
pub fn command_joint_states(c: &RobotCommand) -> Value {
    let mut v = joint_states(c.header.capture_time_ns, &c.joints);
    v["mode"] = json!(match CommandMode::from_code(c.mode) {
        Some(CommandMode::Hold) => "hold".to_string(),
        Some(CommandMode::Mimic) => "mimic".to_string(),
        Some(CommandMode::Playback) => "playback".to_string(),
        _ => format!("unknown({})", c.mode),
    });
    v
}

fn dof_names(mask: u32) -> Vec<&'static str> {
    JOINT_NAMES
        .iter()
        .enumerate()
        .filter(|(i, _)| mask & (1 << i) != 0)
        .map(|(_, n)| *n)
        .collect()
}

/// `hoapimit.json.Command`: what a robot command asked for and what was sent, how far apart
/// they are, and what limited it (speed, collision and which link pairs).
pub fn robot_command(c: &RobotCommand, link_names: &[String]) -> Value {
    use crate::messages::{
        COMMAND_COLLISION_LIMITED, COMMAND_GUARD_BLOCKED, COMMAND_RAMP, COMMAND_RATE_LIMITED,
    };
    let (t, source_id, sequence) = stamp(&c.header);
    let distance = c
        .target
        .iter()
        .zip(&c.joints)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt();
    let pairs: Vec<Value> = c
        .limiting_pairs()
        .map(|(a, b)| {
            json!([
                name_of(link_names, u32::from(a), "link"),
                name_of(link_names, u32::from(b), "link")
            ])
        })
        .collect();
    json!({
        "timestamp": t,
        "source_id": source_id,
        "sequence": sequence,
        "mode": command_joint_states(c)["mode"],
        "target": nums(&c.target),
        "sent": nums(&c.joints),
        "distance_rad": num(distance),
        "rate_limited": c.flags & COMMAND_RATE_LIMITED != 0,
        "collision_limited": c.flags & COMMAND_COLLISION_LIMITED != 0,
        "blocked": c.flags & COMMAND_GUARD_BLOCKED != 0,
        "ramp": c.flags & COMMAND_RAMP != 0,
        "rate_limited_dofs": dof_names(c.rate_limited),
        "accel_exceeded_dofs": dof_names(c.accel_exceeded),
        "limiting_pairs": pairs,
    })
}

/// `foxglove.JointStates` of a retargeted teacher pose.
pub fn pose_joint_states(p: &RetargetedPose) -> Value {
    joint_states(p.header.capture_time_ns, &p.joints)
}

fn stamp(h: &crate::messages::Header) -> (Value, u32, u64) {
    (time(h.capture_time_ns), h.source_id, h.sequence)
}

/// `hoapimit.json.Recognition`.
pub fn recognition(r: &RecognitionPosterior) -> Value {
    let (t, source_id, sequence) = stamp(&r.header);
    let n = (r.count as usize).min(MAX_ACTIONS);
    let actions: Vec<Value> = (0..n)
        .map(|i| {
            json!({
                "action_id": r.action_ids[i],
                "log_posterior": num(r.log_posterior[i]),
                "log_likelihood_per_frame": num(r.log_likelihood_per_frame[i]),
            })
        })
        .collect();
    let best = (r.best_index as usize)
        .lt(&n)
        .then(|| r.action_ids[r.best_index as usize]);
    json!({
        "timestamp": t,
        "source_id": source_id,
        "sequence": sequence,
        "frames": r.frames,
        "novel": r.flags & RECOGNITION_NOVEL != 0,
        "threshold": num(r.threshold),
        "best_action_id": best,
        "actions": actions,
    })
}

fn forward_model_name(code: u8) -> String {
    match ForwardModel::from_code(code) {
        Some(ForwardModel::None) => "none".into(),
        Some(ForwardModel::Human) => "human".into(),
        Some(ForwardModel::Robot) => "robot".into(),
        _ => format!("unknown({code})"),
    }
}

/// `hoapimit.json.Decision`.
pub fn decision(d: &Decision) -> Value {
    let (t, source_id, sequence) = stamp(&d.header);
    let n = (d.count as usize).min(MAX_ACTIONS);
    let candidates: Vec<Value> = (0..n)
        .map(|i| {
            json!({
                "action_id": d.candidate_ids[i],
                "forward_model": forward_model_name(d.forward_model[i]),
                "human_count": d.human_count[i],
                "robot_count": d.robot_count[i],
                "log_prior": num(d.log_prior[i]),
                "log_forward": num(d.log_forward[i]),
                "log_posterior": num(d.log_posterior[i]),
            })
        })
        .collect();
    json!({
        "timestamp": t,
        "source_id": source_id,
        "sequence": sequence,
        "action_id": id_or_null(d.action_id),
        "selection": match Selection::from_code(d.selection) {
            Some(Selection::Map) => "map".to_string(),
            // The value other tools read since the first recordings (not `Selection::name`).
            Some(Selection::Sample) => "sampled".to_string(),
            _ => format!("unknown({})", d.selection),
        },
        "candidates": candidates,
    })
}

/// `hoapimit.json.ModelUpdate`.
pub fn model_update(u: &ModelUpdate) -> Value {
    let (t, source_id, sequence) = stamp(&u.header);
    json!({
        "timestamp": t,
        "source_id": source_id,
        "sequence": sequence,
        "kind": match UpdateKind::from_code(u.kind) {
            Some(UpdateKind::NewAction) => "new_action".to_string(),
            Some(UpdateKind::Retrained) => "retrained".to_string(),
            Some(UpdateKind::HumanForward) => "human_forward".to_string(),
            Some(UpdateKind::RobotForward) => "robot_forward".to_string(),
            _ => format!("unknown({})", u.kind),
        },
        "action_id": id_or_null(u.action_id),
        "human_count": u.human_count,
        "robot_count": u.robot_count,
        "log_likelihood_per_frame": num(u.log_likelihood_per_frame),
        "start_state": nums(&u.start_state),
        "end_state": nums(&u.end_state),
    })
}

/// `hoapimit.json.Event`.
pub fn event(e: &Event) -> Value {
    let (t, source_id, sequence) = stamp(&e.header);
    let kind = EventKind::from_code(e.kind);
    let mode = (kind == Some(EventKind::ModeSwitch)).then(|| match Mode::from_code(e.mode) {
        Some(Mode::Idle) => "idle".to_string(),
        Some(Mode::Mimic) => "mimic".to_string(),
        Some(Mode::Watch) => "watch".to_string(),
        Some(Mode::Imitate) => "imitate".to_string(),
        _ => format!("unknown({})", e.mode),
    });
    let object = e.object.is_valid().then(|| {
        json!({
            "object_id": e.object.object_id,
            "frame_id": origin_frame(e.object.origin),
            "pose": nums(&e.object.pose),
        })
    });
    json!({
        "timestamp": t,
        "source_id": source_id,
        "sequence": sequence,
        "kind": match kind {
            Some(EventKind::SegmentStart) => "segment_start".to_string(),
            Some(EventKind::SegmentEnd) => "segment_end".to_string(),
            Some(EventKind::GoalCapture) => "goal_capture".to_string(),
            Some(EventKind::ModeSwitch) => "mode_switch".to_string(),
            Some(EventKind::BoxReset) => "box_reset".to_string(),
            _ => format!("unknown({})", e.kind),
        },
        "mode": mode,
        "object": object,
    })
}

/// JSON schemas (draft 2020-12 style, as Foxglove reads them) of every JSON channel.
pub mod schemas {
    use serde_json::{Value, json};

    fn time() -> Value {
        json!({
            "type": "object",
            "title": "time",
            "properties": {
                "sec": { "type": "integer", "minimum": 0 },
                "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 }
            }
        })
    }

    fn number() -> Value {
        json!({ "type": ["number", "null"] })
    }

    fn vec3() -> Value {
        json!({ "type": "object", "properties": { "x": number(), "y": number(), "z": number() } })
    }

    fn quat() -> Value {
        json!({ "type": "object", "properties": {
            "x": number(), "y": number(), "z": number(), "w": number() } })
    }

    /// `foxglove.FrameTransforms`.
    pub fn frame_transforms() -> Value {
        json!({
            "title": "foxglove.FrameTransforms",
            "description": "An array of FrameTransform messages",
            "type": "object",
            "properties": {
                "transforms": {
                    "type": "array",
                    "items": {
                        "title": "foxglove.FrameTransform",
                        "type": "object",
                        "properties": {
                            "timestamp": time(),
                            "parent_frame_id": { "type": "string" },
                            "child_frame_id": { "type": "string" },
                            "translation": vec3(),
                            "rotation": quat()
                        }
                    }
                }
            }
        })
    }

    /// `foxglove.SceneUpdate` (the primitives we emit: cubes).
    pub fn scene_update() -> Value {
        let color = json!({ "type": "object", "properties": {
            "r": { "type": "number" }, "g": { "type": "number" },
            "b": { "type": "number" }, "a": { "type": "number" } } });
        let duration = json!({ "type": "object", "title": "duration", "properties": {
            "sec": { "type": "integer" }, "nsec": { "type": "integer", "minimum": 0 } } });
        let any_array = json!({ "type": "array", "items": { "type": "object" } });
        json!({
            "title": "foxglove.SceneUpdate",
            "description": "An update to the entities displayed in a 3D scene",
            "type": "object",
            "properties": {
                "deletions": {
                    "type": "array",
                    "items": { "type": "object", "properties": {
                        "timestamp": time(), "type": { "type": "integer" }, "id": { "type": "string" } } }
                },
                "entities": {
                    "type": "array",
                    "items": {
                        "title": "foxglove.SceneEntity",
                        "type": "object",
                        "properties": {
                            "timestamp": time(),
                            "frame_id": { "type": "string" },
                            "id": { "type": "string" },
                            "lifetime": duration,
                            "frame_locked": { "type": "boolean" },
                            "metadata": { "type": "array", "items": { "type": "object", "properties": {
                                "key": { "type": "string" }, "value": { "type": "string" } } } },
                            "arrows": any_array,
                            "cubes": {
                                "type": "array",
                                "items": {
                                    "title": "foxglove.CubePrimitive",
                                    "type": "object",
                                    "properties": {
                                        "pose": { "type": "object", "properties": {
                                            "position": vec3(), "orientation": quat() } },
                                        "size": vec3(),
                                        "color": color
                                    }
                                }
                            },
                            "spheres": any_array,
                            "cylinders": any_array,
                            "lines": any_array,
                            "triangles": any_array,
                            "texts": any_array,
                            "models": any_array
                        }
                    }
                }
            }
        })
    }

    /// `foxglove.JointStates`.
    pub fn joint_states() -> Value {
        json!({
            "title": "foxglove.JointStates",
            "description": "The state of a set of joints at a given time",
            "type": "object",
            "properties": {
                "timestamp": time(),
                "joints": {
                    "type": "array",
                    "items": {
                        "title": "foxglove.JointState",
                        "type": "object",
                        "properties": {
                            "name": { "type": "string" },
                            "position": number(),
                            "velocity": number(),
                            "acceleration": number(),
                            "effort": number()
                        }
                    }
                },
                "mode": { "type": "string", "description": "hoapimit: command mode (robot channel only)" }
            }
        })
    }

    fn stamped(title: &str, description: &str, mut properties: Value) -> Value {
        properties["timestamp"] = time();
        properties["source_id"] = json!({ "type": "integer" });
        properties["sequence"] = json!({ "type": "integer" });
        json!({ "title": title, "description": description, "type": "object", "properties": properties })
    }

    /// `hoapimit.json.Command`.
    pub fn robot_command() -> Value {
        let nine = json!({ "type": "array", "items": number(), "minItems": 9, "maxItems": 9 });
        let names = json!({ "type": "array", "items": { "type": "string" } });
        stamped(
            "hoapimit.json.Command",
            "A robot command: the pose asked for, the pose sent and what limited it",
            json!({
                "mode": { "type": "string" },
                "target": nine,
                "sent": nine,
                "distance_rad": number(),
                "rate_limited": { "type": "boolean" },
                "collision_limited": { "type": "boolean" },
                "blocked": { "type": "boolean" },
                "ramp": { "type": "boolean" },
                "rate_limited_dofs": names,
                "accel_exceeded_dofs": names,
                "limiting_pairs": { "type": "array", "items": names }
            }),
        )
    }

    /// `hoapimit.json.Recognition`.
    pub fn recognition() -> Value {
        stamped(
            "hoapimit.json.Recognition",
            "Classification of one segment against the action database",
            json!({
                "frames": { "type": "integer" },
                "novel": { "type": "boolean" },
                "threshold": number(),
                "best_action_id": { "type": ["integer", "null"] },
                "actions": { "type": "array", "items": { "type": "object", "properties": {
                    "action_id": { "type": "integer" },
                    "log_posterior": number(),
                    "log_likelihood_per_frame": number() } } }
            }),
        )
    }

    /// `hoapimit.json.Decision`.
    pub fn decision() -> Value {
        stamped(
            "hoapimit.json.Decision",
            "An action choice in imitate mode",
            json!({
                "action_id": { "type": ["integer", "null"] },
                "selection": { "type": "string" },
                "candidates": { "type": "array", "items": { "type": "object", "properties": {
                    "action_id": { "type": "integer" },
                    "forward_model": { "type": "string", "enum": ["none", "human", "robot"] },
                    "human_count": { "type": "integer" },
                    "robot_count": { "type": "integer" },
                    "log_prior": number(),
                    "log_forward": number(),
                    "log_posterior": number() } } }
            }),
        )
    }

    /// `hoapimit.json.ModelUpdate`.
    pub fn model_update() -> Value {
        let state = json!({ "type": "array", "items": number(), "minItems": 9, "maxItems": 9 });
        stamped(
            "hoapimit.json.ModelUpdate",
            "A change to the model databases",
            json!({
                "kind": { "type": "string" },
                "action_id": { "type": ["integer", "null"] },
                "human_count": { "type": "integer" },
                "robot_count": { "type": "integer" },
                "log_likelihood_per_frame": number(),
                "start_state": state,
                "end_state": state
            }),
        )
    }

    /// `hoapimit.json.Event`.
    pub fn event() -> Value {
        stamped(
            "hoapimit.json.Event",
            "A teacher key press or world reset",
            json!({
                "kind": { "type": "string" },
                "mode": { "type": ["string", "null"] },
                "object": { "type": ["object", "null"], "properties": {
                    "object_id": { "type": "integer" },
                    "frame_id": { "type": "string" },
                    "pose": { "type": "array", "items": number() } } }
            }),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::Header;
    use crate::wire::Wire;

    #[test]
    fn non_finite_numbers_become_null() {
        assert_eq!(num(f64::NAN), Value::Null);
        assert_eq!(num(f64::INFINITY), Value::Null);
        assert_eq!(num(1.5), json!(1.5));
    }

    #[test]
    fn finite_numbers_round_trip_exactly() {
        for x in [0.1, -1e-300, 1.0 / 3.0, f64::MAX, f64::MIN_POSITIVE, 5e-324] {
            let text = serde_json::to_string(&num(x)).unwrap();
            let back: f64 = serde_json::from_str(&text).unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{text}");
        }
    }

    #[test]
    fn euler_to_quaternion_matches_single_axis_rotations() {
        let q = quaternion_from_euler(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        for (a, b) in q.iter().zip([0.0, 0.0, h, h]) {
            assert!((a - b).abs() < 1e-12);
        }
        let q = quaternion_from_euler(1.0, 0.0, 0.0);
        assert!((q[0] - 0.5_f64.sin()).abs() < 1e-12 && (q[3] - 0.5_f64.cos()).abs() < 1e-12);
    }

    #[test]
    fn joint_states_name_every_dof_and_carry_the_capture_time() {
        let v = joint_states(3_500_000_000, &[0.0; 9]);
        assert_eq!(v["timestamp"], json!({ "sec": 3, "nsec": 500_000_000 }));
        assert_eq!(v["joints"].as_array().map(Vec::len), Some(9));
        assert_eq!(v["joints"][8]["name"], "r_elbow");
    }

    #[test]
    fn unknown_codes_are_shown_not_dropped() {
        let e = Event {
            kind: 99,
            ..Event::new(Header::ZERO, EventKind::BoxReset)
        };
        assert_eq!(event(&e)["kind"], "unknown(99)");
    }
}
