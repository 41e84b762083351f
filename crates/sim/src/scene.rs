//! The scene file (`assets/scenes/*.json`): physics rate, the box, and two stations — the
//! robot's and the teacher's — each a body placed in the lab (O_v) with its own table and
//! its own copy of the box ("one box, two bodies", DESIGN.md).
//!
//! Positions of a station's table and box are given **in the station's base frame** (the
//! pelvis frame at the waist joint, x forward, y left, z up; metres), so the file reads as
//! "the box is 0.15 m in front of the robot's waist". The box starts resting on the table
//! top (its z follows from the table). Unknown fields are errors; every value is range
//! checked and a bad one is reported with its JSON path.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::error::{Error, Result};
use vocabulary::{Dof, Joints};

/// Physics settings.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSpec {
    /// Frames per second of the simulation (and of the mocap stream): 120.
    pub frame_rate_hz: f64,
    /// Physics steps per frame.
    pub substeps: u32,
    /// Solver iterations per physics step.
    pub solver_iterations: u32,
    /// Gravity, m/s² (pointing −z).
    pub gravity: f64,
}

/// The box both bodies act on.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Size along its x (depth, away from the body), y (width, between the hands), z, m.
    pub size: [f64; 3],
    /// Mass, kg.
    pub mass: f64,
    /// Coulomb friction coefficient (combined with the other body's by averaging).
    pub friction: f64,
}

/// A placement in the plane: position and heading.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Placement {
    /// Position, m.
    pub xyz: [f64; 3],
    /// Heading about +z, rad.
    pub yaw: f64,
}

impl Placement {
    /// As an isometry.
    #[must_use]
    pub fn isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.xyz)),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw),
        )
    }
}

/// A table: a fixed slab.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSpec {
    /// Centre of the top surface, station base frame, m.
    pub top_center: [f64; 3],
    /// Length (x), width (y), thickness (z), m.
    pub size: [f64; 3],
    /// Friction coefficient.
    pub friction: f64,
}

/// Position-motor gains of a body's 9 DOF (force based: torque = k·error + d·rate error,
/// saturated at the joint's URDF effort scaled by `max_torque_scale`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorSpec {
    /// Stiffness, N·m/rad.
    pub stiffness: f64,
    /// Damping, N·m·s/rad.
    pub damping: f64,
    /// Fraction of the URDF effort used as the torque limit (1 = the full 9 N·m).
    pub max_torque_scale: f64,
}

/// One body at its table.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationSpec {
    /// The base frame (pelvis, at the waist joint) in O_v.
    pub base: Placement,
    /// Starting / resting pose, radians, DOF order.
    pub rest_pose: Joints,
    /// Motor gains.
    pub motor: MotorSpec,
    /// Friction of the body's links other than the hands.
    pub link_friction: f64,
    /// Friction of the hands.
    pub hand_friction: f64,
    /// Whether the body's links are gravity compensated (as a human's motor control is).
    pub gravity_compensation: bool,
    /// The table.
    pub table: TableSpec,
    /// The largest joint acceleration a command may ask of this body, rad/s² (every DOF; the
    /// speeds are the URDF's `<limit velocity>`). Only the robot's commands are limited by it.
    #[serde(default = "default_max_acceleration")]
    pub max_acceleration_rad_s2: f64,
    /// The box's start: `xyz[0..2]` on the table (base frame), `xyz[2]` is ignored and
    /// recomputed so that the box rests on the table top.
    pub box_start: Placement,
    /// How imprecisely a human puts the box back between attempts (the paper's footnote 4);
    /// absent: put back exactly. Used by [`crate::World::reset_imprecise`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reset_noise: Option<ResetNoise>,
}

/// A servo of the HOAP-2's class reaches its 5 rad/s in 25 ms. Measured on the CMU box
/// pickups (README, mimic): at 50 rad/s² the robot lags 0.2–0.28 rad on average and gets no
/// closer to a reversing target on up to 4.4 % of the frames (braking); at 200, 0.09–0.11 rad
/// and at most 1.6 %.
fn default_max_acceleration() -> f64 {
    200.0
}

/// The spread of a hand-made reset: the box lands displaced from its start by a Gaussian
/// offset in the table plane and in yaw, each cut at 2.5 σ (a human does not put it back
/// 10 cm off).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResetNoise {
    /// Standard deviation of the X and Y offsets, m.
    pub position_sigma_m: f64,
    /// Standard deviation of the yaw offset, degrees.
    pub yaw_sigma_deg: f64,
}

/// The teacher's claw-like hand: a palm plate with a fixed finger pad on the inner side and
/// a thumb pad on the outer side that slides to pinch (the human's fingers, which the 9
/// robot DOF do not capture).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClawSpec {
    /// Palm plate length (forward from the wrist), width (between the pads), thickness, m.
    pub palm: [f64; 3],
    /// How far the pads reach below the palm, m.
    pub pad_height: f64,
    /// Pad thickness, m.
    pub pad_thickness: f64,
    /// How far the claw's centre sits from the wrist towards the body's midline, m (the
    /// wrist stays outside the box when the inner pad presses its face).
    pub inner_offset: f64,
    /// Mass of palm + finger pad, kg (the thumb pad weighs a quarter of it).
    pub mass: f64,
    /// Friction of palm and pads.
    pub friction: f64,
    /// Maximum pinch force of the thumb, N.
    pub grip_force: f64,
}

/// The teacher: the robot's chain scaled up, at its own station.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeacherSpec {
    /// Length scale relative to the robot.
    pub scale: f64,
    /// Mass scale relative to the robot.
    pub mass_scale: f64,
    /// The teacher's station.
    pub station: StationSpec,
    /// The teacher's hands.
    pub hand: ClawSpec,
    /// Substeps and solver iterations of the teacher's world, if they differ from the
    /// robot's (`physics`; the frame rate and gravity must be the same). The shipped lab
    /// leaves it out: with fewer small steps than the robot's 2 × 4 one of the teacher's
    /// sloppy two-handed lifts loses its box (`tests/lift.rs`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub physics: Option<PhysicsSpec>,
}

/// A whole scene.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The robot URDF, relative to the scene file's directory.
    pub urdf: String,
    /// Physics settings.
    pub physics: PhysicsSpec,
    /// The box.
    #[serde(rename = "box")]
    pub box_spec: BoxSpec,
    /// The robot's station.
    pub robot: StationSpec,
    /// The teacher.
    pub teacher: TeacherSpec,
    #[serde(skip)]
    source: String,
    #[serde(skip)]
    dir: PathBuf,
}

struct Check<'a> {
    file: &'a str,
}

impl Check<'_> {
    fn err(&self, element: impl Into<String>, reason: impl Into<String>) -> Error {
        Error::SceneInvalid {
            file: self.file.to_owned(),
            element: element.into(),
            reason: reason.into(),
        }
    }
    fn range(&self, element: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(())
        } else {
            Err(self.err(element, format!("must be in [{lo}, {hi}], got {v}")))
        }
    }
    fn positive(&self, element: &str, v: f64, hi: f64) -> Result<()> {
        if v.is_finite() && v > 0.0 && v <= hi {
            Ok(())
        } else {
            Err(self.err(element, format!("must be in (0, {hi}], got {v}")))
        }
    }
    fn finite(&self, element: &str, v: &[f64]) -> Result<()> {
        match v.iter().position(|x| !x.is_finite()) {
            None => Ok(()),
            Some(i) => Err(self.err(format!("{element}[{i}]"), "must be finite")),
        }
    }
    fn physics(&self, p: &str, s: &PhysicsSpec) -> Result<()> {
        self.range(
            &format!("{p}.frame_rate_hz"),
            s.frame_rate_hz,
            10.0,
            10_000.0,
        )?;
        if !(1..=64).contains(&s.substeps) {
            return Err(self.err(format!("{p}.substeps"), "must be in 1..=64"));
        }
        if !(1..=64).contains(&s.solver_iterations) {
            return Err(self.err(format!("{p}.solver_iterations"), "must be in 1..=64"));
        }
        self.range(&format!("{p}.gravity"), s.gravity, 0.0, 100.0)
    }
    fn sizes(&self, element: &str, v: &[f64; 3], hi: f64) -> Result<()> {
        for (i, &s) in v.iter().enumerate() {
            self.positive(&format!("{element}[{i}]"), s, hi)?;
        }
        Ok(())
    }
    fn station(&self, p: &str, s: &StationSpec, box_size: &[f64; 3]) -> Result<()> {
        self.finite(&format!("{p}.base.xyz"), &s.base.xyz)?;
        self.finite(&format!("{p}.base.yaw"), &[s.base.yaw])?;
        for (i, &v) in s.rest_pose.iter().enumerate() {
            if !v.is_finite() {
                return Err(self.err(
                    format!("{p}.rest_pose[{i}]"),
                    format!("{} must be finite", Dof::ALL[i].name()),
                ));
            }
        }
        self.positive(&format!("{p}.motor.stiffness"), s.motor.stiffness, 1e9)?;
        self.range(&format!("{p}.motor.damping"), s.motor.damping, 0.0, 1e9)?;
        self.positive(
            &format!("{p}.motor.max_torque_scale"),
            s.motor.max_torque_scale,
            1e6,
        )?;
        self.range(&format!("{p}.link_friction"), s.link_friction, 0.0, 5.0)?;
        self.range(&format!("{p}.hand_friction"), s.hand_friction, 0.0, 5.0)?;
        self.range(
            &format!("{p}.max_acceleration_rad_s2"),
            s.max_acceleration_rad_s2,
            1e-3,
            1e4,
        )?;
        self.finite(&format!("{p}.table.top_center"), &s.table.top_center)?;
        self.sizes(&format!("{p}.table.size"), &s.table.size, 100.0)?;
        self.range(&format!("{p}.table.friction"), s.table.friction, 0.0, 5.0)?;
        self.finite(&format!("{p}.box_start.xyz"), &s.box_start.xyz)?;
        self.finite(&format!("{p}.box_start.yaw"), &[s.box_start.yaw])?;
        if let Some(n) = &s.reset_noise {
            let e = format!("{p}.reset_noise");
            self.range(
                &format!("{e}.position_sigma_m"),
                n.position_sigma_m,
                0.0,
                0.05,
            )?;
            self.range(&format!("{e}.yaw_sigma_deg"), n.yaw_sigma_deg, 0.0, 30.0)?;
        }
        // The box's footprint must lie on the table top.
        let (c, h) = (s.box_start.yaw.cos().abs(), s.box_start.yaw.sin().abs());
        let half = [
            0.5 * (box_size[0] * c + box_size[1] * h),
            0.5 * (box_size[0] * h + box_size[1] * c),
        ];
        for (k, half_k) in half.iter().enumerate() {
            let d = (s.box_start.xyz[k] - s.table.top_center[k]).abs() + half_k;
            if d > 0.5 * s.table.size[k] + 1e-9 {
                return Err(self.err(
                    format!("{p}.box_start.xyz[{k}]"),
                    "the box does not rest entirely on the table top",
                ));
            }
        }
        Ok(())
    }
}

impl Scene {
    /// Read and validate a scene file.
    ///
    /// # Errors
    /// [`Error::Io`], [`Error::SceneSyntax`] (with line and column; the message names a
    /// missing or unknown field) or [`Error::SceneInvalid`] (with the field's JSON path).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            file: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_json_str(&text, &path.display().to_string(), dir)
    }

    /// Parse and validate scene JSON; `file` labels errors, `dir` resolves the URDF path.
    ///
    /// # Errors
    /// As [`Scene::from_file`].
    pub fn from_json_str(text: &str, file: &str, dir: impl Into<PathBuf>) -> Result<Self> {
        let mut scene: Scene = serde_json::from_str(text).map_err(|e| {
            // serde_json ends its message with the position, which the error says already.
            let reason = e.to_string();
            let at = format!(" at line {} column {}", e.line(), e.column());
            Error::SceneSyntax {
                file: file.to_owned(),
                line: e.line(),
                column: e.column(),
                reason: reason.strip_suffix(&at).unwrap_or(&reason).to_owned(),
            }
        })?;
        scene.source = file.to_owned();
        scene.dir = dir.into();
        scene.validate()?;
        Ok(scene)
    }

    fn validate(&self) -> Result<()> {
        let c = Check { file: &self.source };
        if self.urdf.trim().is_empty() {
            return Err(c.err("urdf", "must name the robot's URDF file"));
        }
        c.physics("physics", &self.physics)?;
        if let Some(p) = &self.teacher.physics {
            c.physics("teacher.physics", p)?;
            if p.frame_rate_hz != self.physics.frame_rate_hz || p.gravity != self.physics.gravity {
                return Err(c.err(
                    "teacher.physics",
                    "frame_rate_hz and gravity must equal the scene's physics",
                ));
            }
        }
        c.sizes("box.size", &self.box_spec.size, 10.0)?;
        c.positive("box.mass", self.box_spec.mass, 1000.0)?;
        c.range("box.friction", self.box_spec.friction, 0.0, 5.0)?;
        c.station("robot", &self.robot, &self.box_spec.size)?;
        c.station(
            "teacher.station",
            &self.teacher.station,
            &self.box_spec.size,
        )?;
        c.positive("teacher.scale", self.teacher.scale, 100.0)?;
        c.positive("teacher.mass_scale", self.teacher.mass_scale, 1e6)?;
        let h = &self.teacher.hand;
        c.sizes("teacher.hand.palm", &h.palm, 10.0)?;
        c.positive("teacher.hand.pad_height", h.pad_height, 10.0)?;
        c.positive("teacher.hand.pad_thickness", h.pad_thickness, 1.0)?;
        if 2.0 * h.pad_thickness >= h.palm[1] {
            return Err(c.err(
                "teacher.hand.pad_thickness",
                "two pads must fit inside the palm width",
            ));
        }
        c.range("teacher.hand.inner_offset", h.inner_offset, 0.0, 10.0)?;
        c.positive("teacher.hand.mass", h.mass, 1000.0)?;
        c.range("teacher.hand.friction", h.friction, 0.0, 5.0)?;
        c.positive("teacher.hand.grip_force", h.grip_force, 1e5)?;
        Ok(())
    }

    /// Where the scene was read from.
    #[must_use]
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The URDF path, resolved against the scene file's directory.
    #[must_use]
    pub fn urdf_path(&self) -> PathBuf {
        self.dir.join(&self.urdf)
    }

    /// The frame period, s.
    #[must_use]
    pub fn frame_dt(&self) -> f64 {
        1.0 / self.physics.frame_rate_hz
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn lab_path() -> PathBuf {
        PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/scenes/lab.json"
        ))
    }

    #[test]
    fn lab_scene_loads() {
        let s = Scene::from_file(lab_path()).unwrap();
        assert_eq!(s.physics.frame_rate_hz, 120.0);
        assert!(s.urdf_path().ends_with("hoap2.urdf"));
        assert!(s.urdf_path().exists());
    }

    #[test]
    fn the_teacher_may_have_its_own_substeps_but_not_its_own_clock() {
        let good = std::fs::read_to_string(lab_path()).unwrap();
        let v: serde_json::Value = serde_json::from_str(&good).unwrap();
        let mut w = v.clone();
        w["teacher"]["physics"] = serde_json::json!({
            "frame_rate_hz": 120.0, "substeps": 1, "solver_iterations": 2, "gravity": 9.81
        });
        let s =
            Scene::from_json_str(&w.to_string(), "t.json", lab_path().parent().unwrap()).unwrap();
        let p = s.teacher.physics.as_ref().unwrap();
        assert_eq!((p.substeps, p.solver_iterations), (1, 2));
        assert_eq!(s.physics.substeps, 2, "the robot's settings are its own");
        w["teacher"]["physics"]["frame_rate_hz"] = serde_json::json!(60.0);
        let e = err_of(&w.to_string());
        assert!(
            e.contains("`teacher.physics`") && e.contains("frame_rate_hz"),
            "{e}"
        );
        let mut w = v;
        w["teacher"]["physics"] = serde_json::json!({
            "frame_rate_hz": 120.0, "substeps": 0, "solver_iterations": 2, "gravity": 9.81
        });
        let e = err_of(&w.to_string());
        assert!(e.contains("`teacher.physics.substeps`"), "{e}");
    }

    fn err_of(text: &str) -> String {
        Scene::from_json_str(text, "bad.json", ".")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn malformed_scene_errors_name_file_and_field() {
        let good = std::fs::read_to_string(lab_path()).unwrap();
        let e = err_of("{ not json");
        assert!(e.starts_with("bad.json: line 1"), "{e}");
        let e = err_of(&good.replacen("\"mass\": 0.3", "\"mass\": -0.3", 1));
        assert!(e.contains("bad.json") && e.contains("`box.mass`"), "{e}");
        let e = err_of(&good.replacen("\"friction\": 0.6", "\"friction_typo\": 0.6", 1));
        assert!(e.contains("friction_typo"), "{e}");
        let e = err_of(&good.replacen("\"substeps\"", "\"substepz\"", 1));
        assert!(e.contains("substepz") || e.contains("substeps"), "{e}");
        let v: serde_json::Value = serde_json::from_str(&good).unwrap();
        let mut w = v.clone();
        w["robot"]["box_start"]["xyz"][0] = serde_json::json!(5.0);
        let e = err_of(&w.to_string());
        assert!(e.contains("`robot.box_start.xyz[0]`"), "{e}");
        let mut w = v.clone();
        w["teacher"]["station"]["table"]["size"][2] = serde_json::json!(0.0);
        let e = err_of(&w.to_string());
        assert!(e.contains("`teacher.station.table.size[2]`"), "{e}");
        let mut w = v;
        w["robot"]["rest_pose"] = serde_json::json!([0, 0, 0]);
        let e = err_of(&w.to_string());
        assert!(e.contains("bad.json: line"), "{e}");
        assert!(
            Scene::from_file("/nonexistent/lab.json")
                .unwrap_err()
                .to_string()
                .contains("/nonexistent/lab.json")
        );
    }

    mod props {
        use super::*;
        use proptest::prelude::*;

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(200))]
            /// Truncated or corrupted scene JSON never panics: it loads or it errors naming
            /// the file.
            #[test]
            fn corrupted_scene_is_an_error_not_a_panic(cut in 0usize..6_000, at in 0usize..6_000, byte in 0u8..128) {
                let text = std::fs::read_to_string(lab_path()).unwrap();
                let cut = cut.min(text.len());
                let mut bytes = text.as_bytes()[..cut].to_vec();
                if !bytes.is_empty() {
                    let i = at % bytes.len();
                    bytes[i] = byte;
                }
                let s = String::from_utf8_lossy(&bytes);
                if let Err(e) = Scene::from_json_str(&s, "fuzz.json", ".") {
                    prop_assert!(e.to_string().starts_with("fuzz.json"), "{e}");
                }
            }
        }
    }
}
