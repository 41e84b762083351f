//! The instructors: each one's speed, amplitude, posture and sloppiness.

use vocabulary::{Joints, NUM_DOF};

use crate::error::{Error, Result};

/// One instructor's style.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Instructor {
    /// Name, copied into each demonstration.
    pub name: String,
    /// Mean speed factor (1 = the script's timing).
    pub speed: f64,
    /// Mean amplitude factor.
    pub amplitude: f64,
    /// Joint noise standard deviation, degrees.
    pub noise_deg: f64,
    /// Probability that a demonstration is sloppy.
    pub sloppy_probability: f64,
    /// Posture offset added to every keyframe's posture (elbows out, shoulders up...), rad.
    pub posture: Joints,
}

/// Builder for [`Instructor`].
///
/// | name | default | meaning | range |
/// |---|---|---|---|
/// | `speed` | 1.0 | mean speed factor | 0.7–1.3 |
/// | `amplitude` | 1.0 | mean amplitude factor | 0.8–1.2 |
/// | `noise_deg` | 1.5 | joint noise σ, degrees | 0–3 |
/// | `sloppy_probability` | 0.1 | chance of a sloppy demonstration | 0–1 |
/// | `posture` | zeros | posture offset, rad | each within ±0.2 |
#[must_use]
#[derive(Debug, Clone)]
pub struct InstructorBuilder(Instructor);

impl InstructorBuilder {
    /// Mean speed factor.
    pub fn speed(mut self, v: f64) -> Self {
        self.0.speed = v;
        self
    }
    /// Mean amplitude factor.
    pub fn amplitude(mut self, v: f64) -> Self {
        self.0.amplitude = v;
        self
    }
    /// Joint noise σ, degrees.
    pub fn noise_deg(mut self, v: f64) -> Self {
        self.0.noise_deg = v;
        self
    }
    /// Chance of a sloppy demonstration.
    pub fn sloppy_probability(mut self, v: f64) -> Self {
        self.0.sloppy_probability = v;
        self
    }
    /// Posture offset.
    pub fn posture(mut self, v: Joints) -> Self {
        self.0.posture = v;
        self
    }
    /// Validate and build.
    ///
    /// # Errors
    /// [`Error::Config`] naming the parameter out of range.
    pub fn build(self) -> Result<Instructor> {
        let i = self.0;
        let check = |field: &'static str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(Error::Config {
                    field,
                    reason: format!("must be in [{lo}, {hi}], got {v}"),
                })
            }
        };
        check("speed", i.speed, 0.7, 1.3)?;
        check("amplitude", i.amplitude, 0.8, 1.2)?;
        check("noise_deg", i.noise_deg, 0.0, 3.0)?;
        check("sloppy_probability", i.sloppy_probability, 0.0, 1.0)?;
        for &p in &i.posture {
            check("posture", p, -0.2, 0.2)?;
        }
        Ok(i)
    }
}

impl Instructor {
    /// A builder with the defaults of the table on [`InstructorBuilder`].
    pub fn builder(name: impl Into<String>) -> InstructorBuilder {
        InstructorBuilder(Instructor {
            name: name.into(),
            speed: 1.0,
            amplitude: 1.0,
            noise_deg: 1.5,
            sloppy_probability: 0.1,
            posture: [0.0; NUM_DOF],
        })
    }

    /// Three instructors with different styles and speeds (paper §IV-C): a brisk precise
    /// one, a slow one who keeps the elbows high, a quick loose one.
    #[must_use]
    pub fn roster() -> Vec<Instructor> {
        let mk = |name: &str, speed, amp, noise, sloppy, posture| Instructor {
            name: name.to_owned(),
            speed,
            amplitude: amp,
            noise_deg: noise,
            sloppy_probability: sloppy,
            posture,
        };
        vec![
            mk("ana", 1.1, 1.0, 1.0, 0.05, [0.0; NUM_DOF]),
            mk(
                "ben",
                0.8,
                1.05,
                1.5,
                0.1,
                [0.0, -0.05, 0.06, 0.05, -0.06, -0.05, -0.06, -0.05, -0.06],
            ),
            mk(
                "chloe",
                1.2,
                0.95,
                2.0,
                0.15,
                [0.03, 0.04, -0.03, -0.05, 0.05, 0.04, 0.03, 0.05, 0.05],
            ),
        ]
    }
}
