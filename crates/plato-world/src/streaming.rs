//! The streaming window's configuration: how far around the vehicle a
//! streamed world keeps its obstacles.

use serde::{Deserialize, Serialize};

use crate::error::{WorldError, check_range};

/// How far around the vehicle obstacles are kept (m).
///
/// The streamed window is `[x - behind, x + ahead]` around the last
/// position passed to [`crate::Track::advance`], widened outward to multiples of
/// `chunk` so that the spatial index is rebuilt at most once per `chunk`
/// metres of travel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StreamingConfig {
    /// Distance kept behind the vehicle (m), default 10, allowed [0, 1e6].
    pub behind: f64,
    /// Distance generated ahead of the vehicle (m), default 40, allowed
    /// [0, 1e6].
    pub ahead: f64,
    /// Granularity of window updates (m), default 10, allowed (0, 1e6].
    pub chunk: f64,
}

impl Default for StreamingConfig {
    fn default() -> Self {
        Self {
            behind: 10.0,
            ahead: 40.0,
            chunk: 10.0,
        }
    }
}

impl StreamingConfig {
    /// Largest allowed value of each field (m).
    pub const MAX_LENGTH: f64 = 1e6;

    /// Checks the fields: `behind` and `ahead` in `[0, 1e6]` m, `chunk` in
    /// `(0, 1e6]` m ([`StreamingConfig::MAX_LENGTH`]). The error names the
    /// field and the allowed range; nothing is generated before this check.
    pub fn validate(&self) -> Result<(), WorldError> {
        let max = Self::MAX_LENGTH;
        check_range(
            "StreamingConfig::behind",
            self.behind,
            0.0,
            max,
            false,
            "[0, 1e6] m",
        )?;
        check_range(
            "StreamingConfig::ahead",
            self.ahead,
            0.0,
            max,
            false,
            "[0, 1e6] m",
        )?;
        check_range(
            "StreamingConfig::chunk",
            self.chunk,
            0.0,
            max,
            true,
            "(0, 1e6] m",
        )
    }

    /// Checks that a sensor of `range` (m, e.g. [`crate::Sensor::max_range`])
    /// sees, in every orientation, every obstacle within its range once the
    /// world has been advanced to the sensor's position ([`crate::Track::advance`]).
    ///
    /// The window keeps at least `behind` behind and `ahead` ahead of that
    /// position (widened outward to chunks), so `behind >= range` and
    /// `ahead >= range` suffice. This is the orientation-free condition an
    /// omnidirectional (e.g. 360°) sensor needs; a forward-looking sensor
    /// may get by with less, which is why the sensors also check their
    /// actual ray fan at every reading (see [`crate::Geometry::coverage`] and
    /// [`WorldError::BeyondCoverage`]). The error names the field and the
    /// allowed range; a `range` that is not finite and non-negative is
    /// rejected as `"sensor range"`.
    pub fn check_sensor_range(&self, range: f64) -> Result<(), WorldError> {
        check_range(
            "sensor range",
            range,
            0.0,
            Self::MAX_LENGTH,
            false,
            "[0, 1e6] m",
        )?;
        for (field, value) in [
            ("StreamingConfig::behind", self.behind),
            ("StreamingConfig::ahead", self.ahead),
        ] {
            if value.is_nan() || value < range {
                return Err(WorldError::InvalidParameter {
                    field,
                    value,
                    allowed: format!("[{range}, 1e6] m (at least the sensor range, {range} m)"),
                });
            }
        }
        Ok(())
    }
}
