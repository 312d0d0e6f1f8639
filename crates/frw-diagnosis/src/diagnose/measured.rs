//! A measured run (`docs/model.md`, "Measured runs"), checked and turned into the road the
//! model drives over.
//!
//! In the ideal layout, columns are `t` first (s, constant sample rate), the road under
//! the front station `road_1` (m) or all five `road_i`, an optional `speed` (m/s, which
//! may vary), and any subset of the response channels of the dictionary, in SI units.
//! A measurement description (frw-io's `measurement`) builds the same run from a
//! logger's files: its sensors where they really are, in their own units, the course
//! profile by distance and the speed from a channel.

use std::sync::Arc;

use super::inputs::{self, RoadError};
use crate::error::{Error, Result};
use frw_core::antialias::AntiAlias;
use frw_core::channels::{NAMES, nearest};
use frw_core::road::Profile;
use frw_core::sensors::Sensor;
use frw_core::travel::{SpeedProfile, Travel};
use frw_core::vehicle::STATIONS;

pub use super::course::{Between, COURSE_SPACING, Course};
pub(crate) use super::course::{low_passed, resample};

/// Response channels the diagnosis compares (the dictionary less `t`, the roads and the
/// 0/1 contact flags).
pub(crate) fn is_response(name: &str) -> bool {
    name != "t" && !name.starts_with("road_") && !name.starts_with("contact_")
}

/// The road a measured run was driven over.
#[derive(Debug, Clone)]
pub enum RoadInput {
    /// Sampled in time under the front station (one value per sample, m), and under the
    /// rear one if it was measured (the ideal layout of `docs/model.md`).
    Sampled {
        /// Under the front station (m).
        front: Vec<f64>,
        /// Under the rear station (m).
        rear: Option<Vec<f64>>,
    },
    /// A course profile z(x), with the front station at `start` (m along it) at the
    /// run's first sample.
    Course {
        /// The course, shared by the runs driven on it.
        course: Arc<Course>,
        /// The front station's position on the course at the first sample (m).
        start: f64,
    },
    /// Not logged: the diagnosis estimates it from the vehicle's own channels
    /// ([`super::road_estimate`]) before anything is simulated on it.
    Unknown,
}

/// A measured run, validated: channels in SI on one uniform time grid, each with the
/// sensor that read it.
#[derive(Debug, Clone)]
pub struct MeasuredRun {
    /// Where it came from (file name, or run name and window), for messages.
    pub label: String,
    /// Sample rate of the grid (Hz).
    pub fs: f64,
    /// Slowest rate any channel was logged at (Hz): the band must stay below it.
    pub slowest: f64,
    /// Time of the first sample (s).
    pub t0: f64,
    /// Number of samples.
    pub len: usize,
    /// The vehicle's travel, in time from the first sample.
    pub travel: Travel,
    /// Measured response channels (SI), named as the sensors are.
    pub channels: Vec<(String, Vec<f64>)>,
    /// The sensor of each channel (what the model's virtual sensor reads to compare).
    pub sensors: Vec<Sensor>,
    /// The road.
    pub road: RoadInput,
    /// The logger's anti-alias filter as described (`None`: not described, detected from
    /// the data).
    pub anti_alias: Option<AntiAlias>,
    /// Whether the run was resampled from its logged rate to the analysis rate.
    pub resampled: bool,
    /// The rate it was logged at (Hz).
    pub logged_fs: f64,
    /// The road channel's own error, where its spectrum shows one
    /// ([`super::inputs::estimate`]); the road above is then its Wiener estimate.
    pub road_error: Option<RoadError>,
}

impl MeasuredRun {
    /// Checks `names`/`columns` in the ideal layout of `docs/model.md` (as read from a CSV or
    /// MCAP file): time regular and increasing, every value finite, every name known (a
    /// run without a road column has its road [`RoadInput::Unknown`]), a speed given by a `speed` column (m/s, which may vary) or by
    /// `speed` (the scenario's constant one).
    pub fn new(
        label: &str,
        names: &[String],
        columns: &[Vec<f64>],
        speed: Option<f64>,
    ) -> Result<Self> {
        let bad = |reason: String, hint: &str| Error::MeasuredData {
            run: label.to_string(),
            reason,
            hint: hint.to_string(),
        };
        let unknown: Vec<String> = names
            .iter()
            .filter(|n| n.as_str() != "speed" && !NAMES.contains(&n.as_str()))
            .map(
                |n| match nearest(n, NAMES.iter().copied().chain(["speed"])) {
                    Some(s) => format!("`{n}` (did you mean `{s}`?)"),
                    None => format!("`{n}`"),
                },
            )
            .collect();
        if !unknown.is_empty() {
            return Err(bad(
                format!("unknown column(s) {}", unknown.join(", ")),
                "name columns as in the channel dictionary of docs/model.md (t, body_acc, defl_1, road_1, speed, ...), or describe the logger's names in a measurement description",
            ));
        }
        let col = |name: &str| names.iter().position(|n| n == name).map(|i| &columns[i]);
        let t = col("t").ok_or_else(|| {
            bad(
                "no `t` column".into(),
                "put the time (s) in a column named t",
            )
        })?;
        for (name, c) in names.iter().zip(columns) {
            if c.len() != t.len() {
                return Err(bad(
                    format!("column `{name}` has {} rows, `t` has {}", c.len(), t.len()),
                    "every column needs one value per row",
                ));
            }
            if let Some(k) = c.iter().position(|v| !v.is_finite()) {
                return Err(bad(
                    format!(
                        "column `{name}` is not finite at data row {} (t = {} s)",
                        k + 1,
                        t[k]
                    ),
                    "remove or interpolate missing samples, or describe the run in a measurement description with [dropouts]",
                ));
            }
        }
        let fs = regular_rate(label, t)?;
        let n = t.len();
        let travel = match col("speed") {
            Some(v) => speed_travel(label, fs, v)?,
            None => {
                let v = speed.ok_or_else(|| {
                    bad(
                        "no `speed` column".into(),
                        "add a speed column (m/s) or set run.speed in the scenario",
                    )
                })?;
                if !(v > 0.0 && v < 100.0) {
                    return Err(bad(format!("speed {v} m/s"), "give the speed in m/s, > 0"));
                }
                Travel::Constant(v)
            }
        };
        let road = match col("road_1") {
            Some(front) => RoadInput::Sampled {
                front: front.clone(),
                rear: col(&format!("road_{STATIONS}")).cloned(),
            },
            None => RoadInput::Unknown,
        };
        let mut channels = Vec::new();
        let mut sensors = Vec::new();
        for name in NAMES.iter().filter(|n| is_response(n)) {
            if let Some(c) = col(name) {
                channels.push((name.to_string(), c.clone()));
                sensors.push(Sensor::dictionary(name));
            }
        }
        if channels.is_empty() {
            return Err(bad(
                "no response channel".into(),
                "add at least one measured response, e.g. body_acc or defl_1",
            ));
        }
        Ok(MeasuredRun {
            label: label.to_string(),
            fs,
            slowest: fs,
            t0: t[0],
            len: n,
            travel,
            channels,
            sensors,
            road,
            road_error: None,
            anti_alias: None,
            resampled: false,
            logged_fs: fs,
        })
    }

    /// The run with its road channel's error estimated from the channel's own spectrum
    /// and, where one is found, the road taken as the channel's Wiener estimate
    /// ([`super::inputs`]): at the logged rate, before anything is resampled. A course
    /// profile comes back as it is.
    pub(crate) fn with_road_estimated(mut self) -> MeasuredRun {
        if let RoadInput::Sampled { front, rear } = &self.road
            && let Some(e) = inputs::estimate(front, self.fs)
        {
            let rear = rear.as_deref().map(|r| {
                inputs::estimate(r, self.fs).map_or_else(|| r.to_vec(), |er| inputs::wiener(r, &er))
            });
            self.road = RoadInput::Sampled {
                front: inputs::wiener(front, &e),
                rear,
            };
            self.road_error = Some(e);
        }
        self
    }

    /// Leaves out the channels flagged in `drop` (one flag per channel).
    pub(crate) fn drop_channels(&mut self, drop: &[bool]) {
        let mut keep = drop.iter().map(|d| !d);
        self.channels
            .retain(|_| keep.next().expect("one per channel"));
        let mut keep = drop.iter().map(|d| !d);
        self.sensors
            .retain(|_| keep.next().expect("one per channel"));
    }

    /// Duration (s).
    pub fn duration(&self) -> f64 {
        (self.len - 1) as f64 / self.fs
    }

    /// The run brought to `rate` (Hz) when it was logged faster: every channel and a
    /// sampled road resampled band-limited ([`resample`]: low-passed at 0.45 of the new
    /// rate, N samples becoming N′ = round(N·rate/fs), so the new rate is fs·N′/N, within
    /// one part in N of `rate`). Runs logged at `rate` or slower come back as they are.
    pub(crate) fn at_analysis_rate(self, rate: f64) -> MeasuredRun {
        if self.fs <= rate * 1.01 {
            return self;
        }
        let n_new = (self.len as f64 * rate / self.fs).round() as usize;
        let fs = self.fs * n_new as f64 / self.len as f64;
        let cut = |x: &[f64]| resample(x, n_new, 0.45 * fs / self.fs);
        let road = match &self.road {
            RoadInput::Sampled { front, rear } => RoadInput::Sampled {
                front: cut(front),
                rear: rear.as_deref().map(cut),
            },
            course => course.clone(),
        };
        MeasuredRun {
            label: self.label.clone(),
            fs,
            slowest: self.slowest.min(fs),
            t0: self.t0,
            len: n_new,
            travel: self.travel.clone(),
            channels: self
                .channels
                .iter()
                .map(|(n, c)| (n.clone(), cut(c)))
                .collect(),
            sensors: self.sensors.clone(),
            road,
            road_error: self.road_error,
            anti_alias: self.anti_alias,
            resampled: true,
            logged_fs: self.logged_fs,
        }
    }

    /// Lowest and highest speed of the run (m/s).
    pub(crate) fn speed_range(&self) -> (f64, f64) {
        match &self.travel {
            Travel::Constant(v) => (*v, *v),
            Travel::Profile(p) => p
                .speeds()
                .iter()
                .fold((f64::INFINITY, 0.0), |(a, b), &v| (a.min(v), b.max(v))),
        }
    }

    /// The road under the front station at every sample (m); zero where it is unknown.
    pub(crate) fn road_front(&self) -> Vec<f64> {
        match &self.road {
            RoadInput::Unknown => vec![0.0; self.len],
            RoadInput::Sampled { front, .. } => front.clone(),
            RoadInput::Course { course, start } => (0..self.len)
                .map(|k| {
                    course
                        .profile()
                        .eval(start + self.travel.distance(k as f64 / self.fs))
                        .0
                })
                .collect(),
        }
    }

    /// The road as a profile in x, and the position of the hull's centre of mass on it
    /// at the first sample (m), for a vehicle with station positions `stations` (m).
    ///
    /// A course is read by [`Course::road`]: its linear interpolant without the images,
    /// cut at what the run's sampling resolves at its slowest (as a logger's anti-alias
    /// filter leaves a road measured in time) but never above what the model's output
    /// samples resolve at its fastest, since they are taken without an anti-alias filter
    /// and would fold a fine course's texture into the compared band (which the
    /// vehicle, driven over the real road, does not; that misfit reads as a contact
    /// patch). A sampled road is placed with the rear station at
    /// x = 0 at the first sample and the front one at x = W (the wheelbase), sample k of
    /// `road_1` at x = W + d(t_k), d the distance travelled. Ahead of the front
    /// station's first sample the road is the rear station's record when there is one
    /// (at constant speed), else the first front value held: a run's first W/v seconds
    /// then see an invented road, which the diagnosis's warm-up leaves out. At constant
    /// speed the samples are interpolated band-limited (FFT zero padding, [`upsampling`]
    /// points per sample, the line between the end values taken out first so the ends do
    /// not ring), so the wheels see the measured road's content up to its Nyquist
    /// wavenumber unattenuated; at varying speed the same band-limited interpolation is
    /// done in time, and its points are placed by the distance travelled (linear between
    /// them, at the smallest spacing).
    pub fn profile(&self, stations: &[f64; STATIONS]) -> Result<(Arc<Profile>, f64)> {
        let w = stations[0] - stations[STATIONS - 1];
        let (front, rear) = match &self.road {
            RoadInput::Course { course, start } => {
                // what the run's sampling resolves at its slowest, kept below what the
                // model's steps (at least two per sample) resolve at its fastest
                let (lo, hi) = self.speed_range();
                let cut = (0.45 * self.fs / lo.max(0.1 * hi)).min(0.9 * self.fs / hi);
                let fine = COURSE_SPACING * lo.max(0.1 * hi) / self.fs;
                let to = start + self.travel.distance(self.duration());
                return Ok((course.road(cut, fine, start - w, to)?, start - stations[0]));
            }
            RoadInput::Sampled { front, rear } => (front, rear),
            RoadInput::Unknown => {
                return Err(Error::MeasuredData {
                    run: self.label.clone(),
                    reason: "its road is unknown and was not estimated".into(),
                    hint: "estimate it first (road_estimate::estimate)".into(),
                });
            }
        };
        let x0 = -stations[STATIONS - 1];
        let up = upsampling(self.fs);
        if let Travel::Constant(v) = self.travel {
            let dx = v / self.fs;
            let before = (w / dx).ceil() as usize;
            let mut z = Vec::with_capacity(before + self.len);
            for j in (1..=before).rev() {
                let x = w - j as f64 * dx;
                let v = match rear {
                    // the rear station was at x at time x / v
                    Some(r) => {
                        let u = (x.max(0.0) / dx).min((self.len - 1) as f64);
                        let k = (u as usize).min(self.len - 2);
                        let f = u - k as f64;
                        r[k] + f * (r[k + 1] - r[k])
                    }
                    None => front[0],
                };
                z.push(v);
            }
            z.extend_from_slice(front);
            return Ok((
                Arc::new(Profile::new(
                    w - before as f64 * dx,
                    dx / up as f64,
                    upsample(&z, up),
                )?),
                x0,
            ));
        }
        // band-limited in time first, then placed by the distance travelled
        let z_up = upsample(front, up);
        let xs: Vec<f64> = (0..z_up.len())
            .map(|j| w + self.travel.distance(j as f64 / (self.fs * up as f64)))
            .collect();
        let step = xs
            .windows(2)
            .map(|p| p[1] - p[0])
            .filter(|d| *d > 0.0)
            .fold(f64::INFINITY, f64::min);
        if !step.is_finite() {
            return Err(Error::MeasuredData {
                run: self.label.clone(),
                reason: "the vehicle does not move".into(),
                hint: "check the speed channel".into(),
            });
        }
        let mut x = vec![0.0];
        let mut z = vec![front[0]];
        for (xk, zk) in xs.iter().zip(&z_up) {
            if *xk > x[x.len() - 1] {
                x.push(*xk);
                z.push(*zk);
            }
        }
        Ok((Arc::new(Profile::through(&x, &z, step)?), x0))
    }
}

/// The constant sample rate of time stamps `t` (s), or an error naming the row.
pub(crate) fn regular_rate(label: &str, t: &[f64]) -> Result<f64> {
    let bad = |reason: String, hint: &str| Error::MeasuredData {
        run: label.to_string(),
        reason,
        hint: hint.to_string(),
    };
    let n = t.len();
    if n < 3 {
        return Err(bad(
            format!("only {n} rows"),
            "give at least a few seconds of data",
        ));
    }
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    if !(dt > 0.0) {
        return Err(bad(
            "time does not increase".into(),
            "t must be increasing, in s",
        ));
    }
    for k in 1..n {
        let d = t[k] - t[k - 1];
        if !(d > 0.0) {
            return Err(bad(
                format!(
                    "time is not increasing at data row {} (t = {} s after {} s)",
                    k + 1,
                    t[k],
                    t[k - 1]
                ),
                "sort the rows by t and drop duplicates",
            ));
        }
        if (d - dt).abs() > 1e-3 * dt {
            return Err(bad(
                format!(
                    "time step is irregular at data row {}: {d} s, the mean step is {dt} s",
                    k + 1
                ),
                "resample the run to a constant rate, or describe it in a measurement description (which handles gaps)",
            ));
        }
    }
    Ok(1.0 / dt)
}

/// The travel of a speed record `v` (m/s) sampled at `fs` Hz: constant when it does
/// not vary (within 0.1 %), else a profile through its samples.
pub(crate) fn speed_travel(label: &str, fs: f64, v: &[f64]) -> Result<Travel> {
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let bad = |reason: String| Error::MeasuredData {
        run: label.to_string(),
        reason,
        hint: "give the speed in m/s, >= 0, moving on average".into(),
    };
    if !(lo >= 0.0 && hi < 100.0) {
        return Err(bad(format!("speed from {lo} to {hi} m/s")));
    }
    if hi - lo <= 1e-3 * hi.max(1e-9) {
        if !(lo > 0.0) {
            return Err(bad("speed 0 m/s".into()));
        }
        return Ok(Travel::Constant(0.5 * (lo + hi)));
    }
    let t: Vec<f64> = (0..v.len()).map(|k| k as f64 / fs).collect();
    SpeedProfile::new(t, v.to_vec(), "speed")
        .map(|p| Travel::Profile(Arc::new(p)))
        .map_err(|e| bad(e.to_string()))
}

/// Points per measured road sample in the profile the model reads at sample rate `fs`
/// (Hz): enough that a point lasts at most 1/12.8 kHz (64 at 200 Hz, 32 at 500 Hz, 16 at
/// 1 kHz), within 16–64.
///
/// The road's rate the wheels feel is the slope of the profile's cell, centred half a
/// cell from a knot, and the model reads the front station's road at knots (every sample
/// time falls on one). With 16 points at 200 Hz the rate came 156 µs early, and a fit on
/// a noise-free linear twin at its own truth took that up as 20 % less wheel damping and
/// the hull's masses and springs 0.5 % high; with 64, 1.7 % and 0.01 %.
pub fn upsampling(fs: f64) -> usize {
    ((12_800.0 / fs).ceil() as usize)
        .next_power_of_two()
        .clamp(16, 64)
}

/// Band-limited interpolation of `z` by `factor` (the last sample kept as the end).
fn upsample(z: &[f64], factor: usize) -> Vec<f64> {
    use num_complex::Complex64;
    let n = z.len();
    let (a, b) = (z[0], z[n - 1]);
    let line = |k: f64| a + (b - a) * k / (n - 1) as f64;
    let mut planner = rustfft::FftPlanner::<f64>::new();
    let mut buf: Vec<Complex64> = z
        .iter()
        .enumerate()
        .map(|(k, &v)| Complex64::new(v - line(k as f64), 0.0))
        .collect();
    planner.plan_fft_forward(n).process(&mut buf);
    let m = n * factor;
    let mut big = vec![Complex64::new(0.0, 0.0); m];
    let half = n / 2;
    for k in 0..n {
        let kk = if k <= half { k } else { m - (n - k) };
        big[kk] = buf[k];
    }
    if n.is_multiple_of(2) {
        // split the Nyquist bin between +/- frequencies
        let v = buf[half] * 0.5;
        big[half] = v;
        big[m - half] = v;
    }
    planner.plan_fft_inverse(m).process(&mut big);
    let out_len = (n - 1) * factor + 1;
    (0..out_len)
        .map(|j| big[j].re / n as f64 + line(j as f64 / factor as f64))
        .collect()
}

#[cfg(test)]
mod tests;
