//! Settings of the simulated world. Every field documents its default and why.

use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// Settings of the world: cameras, contact thresholds, step bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Width of each robot camera image in pixels (default 64: 64x64 grey, the simulator's default camera).
    pub image_width: usize,
    /// Height of each robot camera image in pixels (default 64).
    pub image_height: usize,
    /// Horizontal field of view of the robot cameras in degrees (default 45: an 8 cm object at
    /// 1 m spans about 6 px of a 64 px image, and a random head pose still sees much of the table).
    pub fov_deg: f32,
    /// Penetration depth in metres beyond which an arm step is refused as `blocked`
    /// (default 0.004: a few mm, like a soft contact).
    pub contact_tolerance: f32,
    /// Distance in metres under which a touch area reports contact (default 0.006: a touch
    /// sensor's reach; larger than the tolerance so that a touch can be felt without blocking).
    pub touch_margin: f32,
    /// Largest change of one arm joint in one step, radians (default 0.1). Larger requests are
    /// clamped component-wise.
    pub max_arm_delta: f32,
    /// Largest change of one head joint in one step, radians (default 0.2).
    pub max_head_delta: f32,
    /// Overview camera image width in pixels (default 480).
    pub overview_width: usize,
    /// Overview camera image height in pixels (default 360).
    pub overview_height: usize,
    /// The robot cameras also give colour (default false: grey cameras). With it
    /// every robot camera image carries the R, G, B values its grey is the luma of
    /// ([`crate::GreyImage::rgb`]); the grey is the same to the bit either way.
    pub colour_cameras: bool,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            image_width: 64,
            image_height: 64,
            fov_deg: 45.0,
            contact_tolerance: 0.004,
            touch_margin: 0.006,
            max_arm_delta: 0.1,
            max_head_delta: 0.2,
            overview_width: 480,
            overview_height: 360,
            colour_cameras: false,
        }
    }
}

impl SimConfig {
    /// Parses a TOML settings file's text; `source_name` names the file in errors.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, SimError> {
        let config: SimConfig = toml::from_str(text).map_err(|e| SimError::ConfigParse {
            file: source_name.to_string(),
            message: e.to_string(),
        })?;
        config.validate(source_name)?;
        Ok(config)
    }

    /// Checks every range; the error names the setting and `source_name`.
    pub fn validate(&self, source_name: &str) -> Result<(), SimError> {
        let bad = |key: &str, value: String, expected: &str| SimError::OutOfRange {
            source_name: source_name.to_string(),
            key: key.to_string(),
            value,
            expected: expected.to_string(),
        };
        for (key, v) in [
            ("image_width", self.image_width),
            ("image_height", self.image_height),
            ("overview_width", self.overview_width),
            ("overview_height", self.overview_height),
        ] {
            if !(4..=4096).contains(&v) {
                return Err(bad(key, v.to_string(), "an integer in [4, 4096]"));
            }
        }
        if !(self.fov_deg > 1.0 && self.fov_deg < 170.0) {
            return Err(bad("fov_deg", self.fov_deg.to_string(), "degrees in (1, 170)"));
        }
        if !(self.contact_tolerance >= 0.0 && self.contact_tolerance < 0.05) {
            return Err(bad(
                "contact_tolerance",
                self.contact_tolerance.to_string(),
                "metres in [0, 0.05)",
            ));
        }
        if !(self.touch_margin > 0.0 && self.touch_margin < 0.05) {
            return Err(bad(
                "touch_margin",
                self.touch_margin.to_string(),
                "metres in (0, 0.05)",
            ));
        }
        for (key, v) in [
            ("max_arm_delta", self.max_arm_delta),
            ("max_head_delta", self.max_head_delta),
        ] {
            if !(v > 0.0 && v <= 1.0) {
                return Err(bad(key, v.to_string(), "radians in (0, 1]"));
            }
        }
        Ok(())
    }
}
