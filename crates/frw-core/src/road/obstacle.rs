//! Discrete obstacles on a course (`[[road.obstacles]]`): half-rounds, trapezoids, steps
//! and potholes, added to the random or measured profile (`docs/model.md`, "Road").

use serde::{Deserialize, Serialize};

use super::Profile;
use crate::error::{Error, Result, require_positive};

/// A discrete obstacle on the course (`[[road.obstacles]]`), added to the random or
/// measured profile: the shock test course is a flat road with one. `at` is the distance
/// (m) from the front station's position at the start of the run to the obstacle's
/// leading edge; heights are in m, up positive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Obstacle {
    /// A circular segment `height` high on a circle of `diameter` (default 2·height: a
    /// half-round, the NRMM shock obstacle).
    HalfRound {
        /// Leading edge (m ahead of the front station's start).
        at: f64,
        /// Height (m).
        height: f64,
        /// Circle diameter (m, >= height); twice the height when left out.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        diameter: Option<f64>,
    },
    /// Ramps of `ramp` m up to a flat top `length` m long at `height`, and down again (a
    /// ramp alone: a long top).
    Trapezoid {
        /// Leading edge (m).
        at: f64,
        /// Height (m).
        height: f64,
        /// Length of each ramp (m).
        ramp: f64,
        /// Length of the flat top (m).
        length: f64,
    },
    /// A step of `height` (negative: down) from `at` on.
    Step {
        /// Position (m).
        at: f64,
        /// Height (m), negative for a step down.
        height: f64,
    },
    /// A pothole `depth` m deep and `length` m long, with vertical edges.
    Pothole {
        /// Leading edge (m).
        at: f64,
        /// Depth (m, > 0).
        depth: f64,
        /// Length (m).
        length: f64,
    },
}

impl Obstacle {
    /// Leading edge (m ahead of the front station's start).
    pub fn at(&self) -> f64 {
        match *self {
            Obstacle::HalfRound { at, .. }
            | Obstacle::Trapezoid { at, .. }
            | Obstacle::Step { at, .. }
            | Obstacle::Pothole { at, .. } => at,
        }
    }

    /// Its length along the course (m; 0 for a step).
    pub fn length(&self) -> f64 {
        match *self {
            Obstacle::HalfRound {
                height, diameter, ..
            } => {
                let r = diameter.unwrap_or(2.0 * height) / 2.0;
                2.0 * (r * r - (r - height).powi(2)).max(0.0).sqrt()
            }
            Obstacle::Trapezoid { ramp, length, .. } => 2.0 * ramp + length,
            Obstacle::Step { .. } => 0.0,
            Obstacle::Pothole { length, .. } => length,
        }
    }

    /// Its size for grouping results: the height (m), or the pothole's depth.
    pub fn size(&self) -> f64 {
        match *self {
            Obstacle::HalfRound { height, .. }
            | Obstacle::Trapezoid { height, .. }
            | Obstacle::Step { height, .. } => height,
            Obstacle::Pothole { depth, .. } => depth,
        }
    }

    /// Its name in reports: `half_round`, `trapezoid`, `step`, `pothole`.
    pub fn shape(&self) -> &'static str {
        match self {
            Obstacle::HalfRound { .. } => "half_round",
            Obstacle::Trapezoid { .. } => "trapezoid",
            Obstacle::Step { .. } => "step",
            Obstacle::Pothole { .. } => "pothole",
        }
    }

    /// Elevation (m) it adds at distance `s` (m) ahead of the front station's start.
    pub fn elevation(&self, s: f64) -> f64 {
        let u = s - self.at();
        match *self {
            Obstacle::HalfRound {
                height, diameter, ..
            } => {
                let r = diameter.unwrap_or(2.0 * height) / 2.0;
                let c = self.length() / 2.0;
                let d = u - c;
                if d.abs() >= c {
                    0.0
                } else {
                    (r * r - d * d).sqrt() - (r - height)
                }
            }
            Obstacle::Trapezoid {
                height,
                ramp,
                length,
                ..
            } => {
                if u <= 0.0 || u >= 2.0 * ramp + length {
                    0.0
                } else if u < ramp {
                    height * u / ramp
                } else if u <= ramp + length {
                    height
                } else {
                    height * (2.0 * ramp + length - u) / ramp
                }
            }
            Obstacle::Step { height, .. } => {
                if u >= 0.0 {
                    height
                } else {
                    0.0
                }
            }
            Obstacle::Pothole { depth, length, .. } => {
                if u >= 0.0 && u <= length {
                    -depth
                } else {
                    0.0
                }
            }
        }
    }

    /// Checks its dimensions; `k` is its index in `[[road.obstacles]]`.
    pub fn validate(&self, k: usize) -> Result<()> {
        let key = |f: &str| format!("road.obstacles[{k}].{f}");
        let finite_ge0 = |f: &str, v: f64| -> Result<()> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(Error::param(
                    &key(f),
                    v,
                    "must be finite and >= 0",
                    "give metres",
                ))
            }
        };
        finite_ge0("at", self.at())?;
        match *self {
            Obstacle::HalfRound {
                height, diameter, ..
            } => {
                require_positive(&key("height"), height)?;
                if let Some(d) = diameter
                    && !(d >= height && d.is_finite())
                {
                    return Err(Error::param(
                        &key("diameter"),
                        d,
                        "a circular segment cannot be higher than its circle's diameter",
                        "give a diameter >= height, or leave it out for a half-round (2 x height)",
                    ));
                }
            }
            Obstacle::Trapezoid {
                height,
                ramp,
                length,
                ..
            } => {
                require_positive(&key("height"), height)?;
                require_positive(&key("ramp"), ramp)?;
                finite_ge0("length", length)?;
            }
            Obstacle::Step { height, .. } => {
                if !(height.is_finite() && height != 0.0) {
                    return Err(Error::param(
                        &key("height"),
                        height,
                        "a step needs a non-zero height",
                        "give metres, negative for a step down",
                    ));
                }
            }
            Obstacle::Pothole { depth, length, .. } => {
                require_positive(&key("depth"), depth)?;
                require_positive(&key("length"), length)?;
            }
        }
        Ok(())
    }
}

impl Profile {
    /// Adds `obstacles` to the profile, distances counted from `origin` (the profile x of
    /// the front station at the start of the run).
    pub(crate) fn add_obstacles(&mut self, obstacles: &[Obstacle], origin: f64) {
        if obstacles.is_empty() {
            return;
        }
        for (k, z) in self.z.iter_mut().enumerate() {
            let s = self.x0 + k as f64 * self.dx - origin;
            *z += obstacles.iter().map(|o| o.elevation(s)).sum::<f64>();
        }
        self.refresh_slopes();
    }
}
