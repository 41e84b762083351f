//! The mapping file: which skeleton joints drive which robot DOF, how the skeleton's axes
//! sit, the linear map and the limits.
//!
//! JSON (serde_json), every field checked, unknown fields rejected. The CMU cgspeed →
//! HOAP-2 mapping ships as `assets/retarget/cmu_cgspeed_hoap2.json` and is compiled in as
//! [`MappingConfig::cmu_cgspeed`]:
//!
//! ```json
//! {
//!   "format": "hoapimit-retarget-mapping",
//!   "version": 1,
//!   "description": ["free text, one string per line"],
//!   "axes": { "forward": "+z", "left": "+x", "up": "+y" },
//!   "waist": { "pelvis": "Hips", "chest": "Spine1" },
//!   "left_arm": { "torso": "Spine1", "upper_arm": "LeftArm", "forearm": "LeftForeArm",
//!                 "elbow_flexion_axis": [0.0, -0.8660254, 0.5] },
//!   "right_arm": { "torso": "Spine1", "upper_arm": "RightArm", "forearm": "RightForeArm",
//!                  "elbow_flexion_axis": [0.0, 0.8660254, -0.5] },
//!   "linear_map": { "gain": [1, 1, 1, 1, 1, 1, 1, 1, 1], "offset_rad": [0, 0, 0, 0, 0, 0, 0, 0, 0] },
//!   "gimbal_band_deg": [2.0, 10.0]
//! }
//! ```
//!
//! `linear_map` may give `"matrix"` (9 rows of 9, row = robot DOF) instead of `"gain"`.
//! The joint limits are not part of a mapping: they are the robot's, read from its URDF, and
//! given to [`crate::Retargeter::for_skeleton`]. A file that still has the `"limits"` key of
//! earlier versions is refused with a message that says so.

use std::path::Path;

use crate::error::{Error, Result};
use crate::extract::{ArmJoints, Axes, GimbalBand, WaistJoints};
use crate::linear_map::LinearMap;

/// The value of the `format` field.
pub(crate) const FORMAT: &str = "hoapimit-retarget-mapping";
/// The supported `version`.
pub(crate) const VERSION: u32 = 1;

/// The shipped CMU cgspeed → HOAP-2 mapping (the text of
/// `assets/retarget/cmu_cgspeed_hoap2.json`).
pub const CMU_CGSPEED_JSON: &str = include_str!("../../../assets/retarget/cmu_cgspeed_hoap2.json");

/// Which BVH axis points forward, left and up (`"+x"`, `"-z"`, ...).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxesNames {
    /// The BVH axis along the actor's forward direction.
    pub forward: String,
    /// The BVH axis to the actor's left.
    pub left: String,
    /// The BVH axis up.
    pub up: String,
}

/// A parsed mapping file (see the module documentation for the format).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MappingConfig {
    /// Must be `"hoapimit-retarget-mapping"`.
    pub format: String,
    /// Must be 1.
    pub version: u32,
    /// Free text.
    #[serde(default)]
    pub description: Vec<String>,
    /// The skeleton's axes.
    pub axes: AxesNames,
    /// Joints of the waist pitch.
    pub waist: WaistJoints,
    /// Joints of the left arm.
    pub left_arm: ArmJoints,
    /// Joints of the right arm.
    pub right_arm: ArmJoints,
    /// Human → robot linear map.
    pub linear_map: LinearMap,
    /// Inner and outer edge of the shoulder's gimbal band, degrees from roll = ±90°.
    #[serde(default = "default_band")]
    pub gimbal_band_deg: [f64; 2],
    /// The `"limits"` key of earlier versions, kept only to refuse it with a clear message.
    #[serde(default, rename = "limits", skip_serializing)]
    legacy_limits: Option<serde_json::Value>,
}

fn default_band() -> [f64; 2] {
    [2.0, 10.0]
}

impl MappingConfig {
    /// Parse and check a mapping file's text.
    ///
    /// # Errors
    /// [`Error::Json`] (with line and column) for malformed JSON or a field of the wrong
    /// shape, [`Error::Config`] for a wrong `format`/`version`, bad axes or gimbal band.
    pub fn from_json_str(text: &str) -> Result<Self> {
        let c: Self = serde_json::from_str(text).map_err(|e| Error::from_json(&e))?;
        c.validate()?;
        Ok(c)
    }

    /// Read and parse a mapping file; errors name the path.
    ///
    /// # Errors
    /// [`Error::File`] wrapping the I/O or parse error.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let wrap = |e: Error| Error::File {
            path: path.to_path_buf(),
            source: Box::new(e),
        };
        let text = std::fs::read_to_string(path).map_err(|e| wrap(Error::Io(e)))?;
        Self::from_json_str(&text).map_err(wrap)
    }

    /// The shipped CMU cgspeed → HOAP-2 mapping ([`CMU_CGSPEED_JSON`]).
    ///
    /// # Errors
    /// Only if the shipped file were broken (a test guards it).
    pub fn cmu_cgspeed() -> Result<Self> {
        Self::from_json_str(CMU_CGSPEED_JSON)
    }

    /// Pretty JSON in the file format (e.g. to save a fitted linear map).
    ///
    /// # Errors
    /// [`Error::Json`] if serialization fails (it does not for valid configurations).
    pub fn to_json_string(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(|e| Error::from_json(&e))
    }

    fn validate(&self) -> Result<()> {
        if self.legacy_limits.is_some() {
            return Err(Error::Config {
                field: "limits".into(),
                reason: "joint limits are the robot's and come from its URDF, not from a \
                         mapping: remove the key"
                    .into(),
            });
        }
        if self.format != FORMAT {
            return Err(Error::Config {
                field: "format".into(),
                reason: format!("expected {FORMAT:?}, found {:?}", self.format),
            });
        }
        if self.version != VERSION {
            return Err(Error::Config {
                field: "version".into(),
                reason: format!("version {} is not supported (only {VERSION})", self.version),
            });
        }
        self.axes()?;
        self.gimbal_band()?;
        Ok(())
    }

    /// The axes as a matrix.
    ///
    /// # Errors
    /// [`Error::Config`] for invalid axis names.
    pub fn axes(&self) -> Result<Axes> {
        Axes::from_names(&self.axes.forward, &self.axes.left, &self.axes.up)
    }

    /// The gimbal band in radians.
    ///
    /// # Errors
    /// [`Error::Config`] unless `0 ≤ inner < outer ≤ 45`.
    pub fn gimbal_band(&self) -> Result<GimbalBand> {
        let [a, b] = self.gimbal_band_deg;
        GimbalBand::new(a.to_radians(), b.to_radians()).map_err(|e| Error::Config {
            field: "gimbal_band_deg".into(),
            reason: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_mapping_parses_and_roundtrips() {
        let c = MappingConfig::cmu_cgspeed().unwrap();
        assert_eq!(c.waist.pelvis, "Hips");
        assert_eq!(c.left_arm.upper_arm, "LeftArm");
        assert_eq!(c.linear_map, LinearMap::identity());
        assert_eq!(c.axes().unwrap(), Axes::cmu_cgspeed());
        let back = MappingConfig::from_json_str(&c.to_json_string().unwrap()).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn bad_mappings_name_the_problem() {
        let good = CMU_CGSPEED_JSON;
        let e = MappingConfig::from_json_str(&good.replace("\"+z\"", "\"+q\"")).unwrap_err();
        assert!(
            matches!(&e, Error::Config { field, .. } if field == "axes.forward"),
            "{e}"
        );
        let e = MappingConfig::from_json_str(&good.replace("\"version\": 1", "\"version\": 2"))
            .unwrap_err();
        assert!(matches!(&e, Error::Config { field, .. } if field == "version"));
        // The joint limits are the robot's (its URDF): an old mapping's key is refused, said so.
        let legacy = good.replacen(
            "\"gimbal_band_deg\"",
            "\"limits\": {\"lower_rad\": [0,0,0,0,0,0,0,0,0], \"upper_rad\": [1,1,1,1,1,1,1,1,1]},\n  \"gimbal_band_deg\"",
            1,
        );
        assert_ne!(legacy, good);
        let e = MappingConfig::from_json_str(&legacy).unwrap_err();
        assert!(
            matches!(&e, Error::Config { field, .. } if field == "limits"),
            "{e}"
        );
        assert!(e.to_string().contains("URDF"), "{e}");
        let e = MappingConfig::from_json_str(&good.replace("\"waist\"", "\"waste\"")).unwrap_err();
        assert!(matches!(e, Error::Json { line, .. } if line > 1), "{e}");
        let e = MappingConfig::from_json_str(&good.replace("\"gain\"", "\"gains\"")).unwrap_err();
        assert!(e.line().is_some(), "{e}");
        let e = MappingConfig::from_json_str("{").unwrap_err();
        assert!(matches!(e, Error::Json { line: 1, .. }));
    }

    #[test]
    fn from_path_names_the_file() {
        let e = MappingConfig::from_path("/nonexistent/map.json").unwrap_err();
        assert!(e.to_string().contains("/nonexistent/map.json"), "{e}");
    }
}
