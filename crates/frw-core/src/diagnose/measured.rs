//! A measured run (`MODEL.md`, "Measured runs"), checked and turned into the road the
//! model drives over.
//!
//! In the ideal layout, columns are `t` first (s, constant sample rate), the road under
//! the front station `road_1` (m) or all five `road_i`, an optional `speed` (m/s, which
//! may vary), and any subset of the response channels of the dictionary, in SI units.
//! A measurement description (frw-io's `measurement`) builds the same run from a
//! logger's files: its sensors where they really are, in their own units, the course
//! profile by distance and the speed from a channel.

use std::sync::{Arc, Mutex};

use crate::channels::{Channels, NAMES, nearest};
use crate::diagnose::compare::Case;
use crate::error::{Error, Result};
use crate::road::Profile;
use crate::sensors::Sensor;
use crate::travel::{SpeedProfile, Travel};
use crate::vehicle::STATIONS;

/// Response channels the diagnosis compares (the dictionary less `t`, the roads and the
/// 0/1 contact flags).
pub fn is_response(name: &str) -> bool {
    name != "t" && !name.starts_with("road_") && !name.starts_with("contact_")
}

/// The road a measured run was driven over.
#[derive(Debug, Clone)]
pub enum RoadInput {
    /// Sampled in time under the front station (one value per sample, m), and under the
    /// rear one if it was measured (the ideal layout of `MODEL.md`).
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
}

/// A course profile z(x) and the roads the model has read from it ([`course_road`], one
/// per cut-off, spacing and stretch), kept so that the runs placed on it, and placed
/// again while they are aligned, build each only once.
#[derive(Debug)]
pub struct Course {
    profile: Arc<Profile>,
    between: Between,
    roads: Mutex<Vec<([u64; 4], Arc<Profile>)>>,
}

/// What a course is between its samples, as the diagnosis's model reads it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Between {
    /// Its linear interpolant: how `frw run` and most vehicle simulators read a z(x)
    /// file, and so how a simulated truth drove it (the default).
    #[default]
    Linear,
    /// The band-limited signal through the samples: a profilometer that low-passed the
    /// road before sampling it.
    BandLimited,
}

/// A stretch of course read for a run reaches this far past the run's ends (m)...
const STRETCH_MARGIN: f64 = 10.0;
/// ...and its ends are rounded out to multiples of this (m), so that the trial starts
/// of an alignment share one stretch.
const STRETCH_GRID: f64 = 50.0;

impl Course {
    /// Course `profile`, read as `between` says, with no road read from it yet.
    pub fn new(profile: Arc<Profile>, between: Between) -> Arc<Course> {
        Arc::new(Course {
            profile,
            between,
            roads: Mutex::new(Vec::new()),
        })
    }

    /// The profile as given.
    pub fn profile(&self) -> &Arc<Profile> {
        &self.profile
    }

    /// [`course_road`] of the profile at `cut` (cycles/m) and spacing `fine` (m), over
    /// the stretch from `from` to `to` (m along the course) with 10 m either side,
    /// rounded out to multiples of 50 m and kept within the course: a long course is not
    /// resampled whole for each run. Built on first use.
    pub fn road(&self, cut: f64, fine: f64, from: f64, to: f64) -> Result<Arc<Profile>> {
        let p = &self.profile;
        let last = p.z().len() - 1;
        let index = |x: f64| ((x - p.x_start()) / p.dx()).clamp(0.0, last as f64) as usize;
        let snap = |x: f64, round: fn(f64) -> f64| round(x / STRETCH_GRID) * STRETCH_GRID;
        let i0 = index(snap(from - STRETCH_MARGIN, f64::floor)).min(last - 1);
        let i1 = index(snap(to + STRETCH_MARGIN, f64::ceil)).max(i0 + 1);
        let key = [cut.to_bits(), fine.to_bits(), i0 as u64, i1 as u64];
        let find = |roads: &[([u64; 4], Arc<Profile>)]| {
            roads
                .iter()
                .find(|(k, _)| *k == key)
                .map(|(_, r)| r.clone())
        };
        if let Some(r) = find(&self.roads.lock().unwrap_or_else(|e| e.into_inner())) {
            return Ok(r);
        }
        // built outside the lock: two threads may both build one, and the first kept
        let stretch = Profile::new(
            p.x_start() + i0 as f64 * p.dx(),
            p.dx(),
            p.z()[i0..=i1].to_vec(),
        )?;
        let r = Arc::new(course_road(&stretch, cut, fine, self.between)?);
        let mut roads = self.roads.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(r) = find(&roads) {
            return Ok(r);
        }
        roads.push((key, r.clone()));
        Ok(r)
    }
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
}

impl MeasuredRun {
    /// Checks `names`/`columns` in the ideal layout of `MODEL.md` (as read from a CSV or
    /// MCAP file): time regular and increasing, every value finite, every name known, a
    /// road present, a speed given by a `speed` column (m/s, which may vary) or by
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
                "name columns as in the channel dictionary of MODEL.md (t, body_acc, defl_1, road_1, speed, ...), or describe the logger's names in a measurement description",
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
        let front = col("road_1")
            .ok_or_else(|| {
                bad(
                    "no road column".into(),
                    "add road_1, the road elevation (m) under the front station, or all five road_i",
                )
            })?
            .clone();
        let rear = col(&format!("road_{STATIONS}")).cloned();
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
            road: RoadInput::Sampled { front, rear },
        })
    }

    /// Duration (s).
    pub fn duration(&self) -> f64 {
        (self.len - 1) as f64 / self.fs
    }

    /// The run brought to `rate` (Hz) when it was logged faster: every channel and a
    /// sampled road resampled band-limited ([`resample`]: low-passed at 0.45 of the new
    /// rate, N samples becoming N′ = round(N·rate/fs), so the new rate is fs·N′/N, within
    /// one part in N of `rate`). Runs logged at `rate` or slower come back as they are.
    pub fn at_analysis_rate(self, rate: f64) -> MeasuredRun {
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
        }
    }

    /// Lowest and highest speed of the run (m/s).
    pub fn speed_range(&self) -> (f64, f64) {
        match &self.travel {
            Travel::Constant(v) => (*v, *v),
            Travel::Profile(p) => p
                .speeds()
                .iter()
                .fold((f64::INFINITY, 0.0), |(a, b), &v| (a.min(v), b.max(v))),
        }
    }

    /// The road under the front station at every sample (m).
    pub fn road_front(&self) -> Vec<f64> {
        match &self.road {
            RoadInput::Sampled { front, .. } => front.clone(),
            RoadInput::Course { course, start } => (0..self.len)
                .map(|k| {
                    course
                        .profile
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
    /// speed the samples are interpolated band-limited (FFT zero padding, [`UPSAMPLE`]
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
        };
        let x0 = -stations[STATIONS - 1];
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
                    dx / UPSAMPLE as f64,
                    upsample(&z, UPSAMPLE),
                )?),
                x0,
            ));
        }
        // band-limited in time first, then placed by the distance travelled
        let z_up = upsample(front, UPSAMPLE);
        let xs: Vec<f64> = (0..z_up.len())
            .map(|j| w + self.travel.distance(j as f64 / (self.fs * UPSAMPLE as f64)))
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
pub fn regular_rate(label: &str, t: &[f64]) -> Result<f64> {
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
pub fn speed_travel(label: &str, fs: f64, v: &[f64]) -> Result<Travel> {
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

/// Course profile `p` without wavenumbers above `cut` (cycles/m), on its own samples:
/// the road the alignment's model drives, whose band ends far below the course's
/// texture. The record is mirrored first so its ends do not ring.
pub fn low_passed(p: &Profile, cut: f64) -> Result<Profile> {
    let z = p.z();
    if !(cut * 2.0 * p.dx() < 1.0) {
        return Ok(p.clone());
    }
    let mirrored: Vec<f64> = z.iter().chain(z.iter().rev()).copied().collect();
    let f = crate::diagnose::compare::shaped(&mirrored, 0.0, 1.0 / p.dx(), Some((0.0, cut)));
    Profile::new(p.x_start(), p.dx(), f[..z.len()].to_vec())
}

/// The spacing of the road the model reads from a course, as a fraction of the
/// distance travelled per analysis sample at the slowest speed: the slope of its
/// linear interpolant, which the model reads as the road's rate, then departs from
/// the band-limited one by about `COURSE_SPACING`·f/fs of its amplitude at f Hz, fs the
/// analysis rate (under 2 % up to the band's top edge of 0.28·fs). Finer costs more
/// than it gains: the road grows by the same factor, and each model run reads it.
pub const COURSE_SPACING: f64 = 1.0 / 16.0;

/// The road the model reads from course `p`: the course as `between` says it is
/// between its samples, its content above `cut` (cycles/m) removed, resampled
/// band-limited at a spacing of `fine` (m) or the course's own, whichever is finer.
/// [`Between::BandLimited`] leaves out the sinc² below.
///
/// Between its samples a linear interpolant carries the in-band content at
/// sinc²(π·κ·Δx) of the samples' (κ in cycles/m, Δx the course spacing), and images of
/// it about multiples of 1/Δx. Its slope is a staircase: read at the model's steps, an
/// image 1/Δx − κ aliases into the band (at 10 m/s, 2.5 ms steps and a 2.5 cm course,
/// one at 35 cycles/m lands on 50 Hz with 14 % of the slope's amplitude at 5 cycles/m),
/// which a damper across the tyre turns into a wheel acceleration the vehicle does not
/// have. So the sinc² is kept and the images are dropped. The record is mirrored first
/// so its ends do not ring.
pub fn course_road(p: &Profile, cut: f64, fine: f64, between: Between) -> Result<Profile> {
    use num_complex::Complex64;
    let z = p.z();
    let n = z.len();
    let dx = p.dx();
    let factor = ((dx / fine).ceil() as usize).max(1);
    let big = 2 * n;
    let m = big * factor;
    let mut planner = rustfft::FftPlanner::<f64>::new();
    let buf = mirrored_spectrum(&mut planner, z);
    let mut out = vec![Complex64::new(0.0, 0.0); m];
    let dk = 1.0 / (big as f64 * dx);
    // below the samples' Nyquist only (the bin at it, if any, dropped with the images)
    for k in 0..big.div_ceil(2) {
        let kappa = k as f64 * dk;
        if kappa > cut {
            break;
        }
        let a = std::f64::consts::PI * kappa * dx;
        let h = if a == 0.0 || between == Between::BandLimited {
            1.0
        } else {
            (a.sin() / a).powi(2)
        };
        out[k] = buf[k] * h;
        if k > 0 {
            out[m - k] = buf[big - k] * h;
        }
    }
    planner.plan_fft_inverse(m).process(&mut out);
    let len = (n - 1) * factor + 1;
    Profile::new(
        p.x_start(),
        dx / factor as f64,
        out[..len].iter().map(|c| c.re / big as f64).collect(),
    )
}

/// Points per measured road sample in the profile the model reads.
pub const UPSAMPLE: usize = 4;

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

/// The spectrum of `x` followed by itself reversed (2N bins): periodic without a jump at
/// its ends, so filtering it does not ring there.
fn mirrored_spectrum(
    planner: &mut rustfft::FftPlanner<f64>,
    x: &[f64],
) -> Vec<num_complex::Complex64> {
    let mut buf: Vec<num_complex::Complex64> = x
        .iter()
        .chain(x.iter().rev())
        .map(|&v| num_complex::Complex64::new(v, 0.0))
        .collect();
    planner.plan_fft_forward(buf.len()).process(&mut buf);
    buf
}

/// `x` resampled band-limited to `n_new` samples over the same span, content above
/// `cutoff` (a fraction of the old rate, below half the new one) removed. The record is
/// mirrored first, so its ends do not wrap into each other: the mirrored record of 2N
/// samples is periodic, and its spectrum truncated to 2N′ bins is exactly the same
/// signal sampled at N′/N of the rate.
pub fn resample(x: &[f64], n_new: usize, cutoff: f64) -> Vec<f64> {
    use num_complex::Complex64;
    let n = x.len();
    let (big, small) = (2 * n, 2 * n_new);
    let mut planner = rustfft::FftPlanner::<f64>::new();
    let buf = mirrored_spectrum(&mut planner, x);
    let keep = ((cutoff * big as f64).floor() as usize).min(small / 2 - 1);
    let mut out = vec![Complex64::new(0.0, 0.0); small];
    out[0] = buf[0];
    for k in 1..=keep {
        out[k] = buf[k];
        out[small - k] = buf[big - k];
    }
    planner.plan_fft_inverse(small).process(&mut out);
    out.iter().take(n_new).map(|c| c.re / big as f64).collect()
}

/// Refuses a channel whose RMS in the compared band is far from the nominal model's
/// (outside ×1/8–8, beyond any model error worth fitting; a hull bending mode makes the
/// hull accelerometer read up to about 4.5× the rigid model): most likely a unit
/// error (g for m/s², mm for m, degrees for rad), which the diagnosis must not read as
/// physics.
pub fn check_units(case: &Case, sim: &Channels) -> Result<()> {
    for (c, (name, _)) in case.run.channels.iter().enumerate() {
        let (full, _) = case.simulated(sim, c);
        let s = &full[case.window.clone()];
        let sm = s.iter().sum::<f64>() / s.len() as f64;
        let ss = (s.iter().map(|v| (v - sm).powi(2)).sum::<f64>() / s.len() as f64).sqrt();
        let ms = (case.energy[c] / case.window.len() as f64).sqrt();
        let ratio = ms / ss;
        if !(0.125..=8.0).contains(&ratio) {
            let guess = [
                (1.0 / 9.81, "in g rather than m/s² (multiply by 9.81)"),
                (1000.0, "in mm rather than m (divide by 1000)"),
                (180.0 / std::f64::consts::PI, "in degrees rather than rad"),
                (0.001, "in km or kN rather than m or N"),
            ]
            .iter()
            .min_by(|a, b| {
                (ratio / a.0)
                    .ln()
                    .abs()
                    .total_cmp(&(ratio / b.0).ln().abs())
            })
            .filter(|g| (ratio / g.0).ln().abs() < 0.7)
            .map_or("in another unit or from another channel".to_string(), |g| {
                g.1.to_string()
            });
            return Err(Error::MeasuredData {
                run: case.run.label.clone(),
                reason: format!(
                    "channel `{name}` has an RMS {ratio:.3} times the nominal model's; it looks {guess}"
                ),
                hint: "give every channel in SI units as MODEL.md's dictionary says, or its unit in the measurement description".into(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cols(n: usize, dt: f64) -> (Vec<String>, Vec<Vec<f64>>) {
        let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let road: Vec<f64> = t.iter().map(|t| 0.01 * t.sin()).collect();
        let acc: Vec<f64> = t.iter().map(|t| t.cos()).collect();
        (
            vec!["t".into(), "road_1".into(), "body_acc".into()],
            vec![t, road, acc],
        )
    }

    #[test]
    fn a_good_run_is_read() {
        let (n, c) = cols(100, 0.005);
        let r = MeasuredRun::new("a.csv", &n, &c, Some(10.0)).unwrap();
        assert!((r.fs - 200.0).abs() < 1e-9);
        assert_eq!(r.channels.len(), 1);
        let (p, x0) = r.profile(&[1.35, 0.69, 0.02, -0.66, -1.32]).unwrap();
        assert_eq!(x0, 1.32);
        // the front station's first sample sits at x = W
        assert!((p.eval(2.67).0 - c[1][0]).abs() < 1e-12);
        assert!((p.eval(2.67 + 0.05 * 10.0).0 - c[1][10]).abs() < 1e-9);
    }

    #[test]
    fn upsampling_keeps_samples_and_interpolates_a_band_limited_signal() {
        let n = 400;
        let f = |k: f64| (2.0 * std::f64::consts::PI * 7.0 * k / n as f64).sin() + 0.01 * k;
        let z: Vec<f64> = (0..n).map(|k| f(k as f64)).collect();
        let u = upsample(&z, 4);
        assert_eq!(u.len(), (n - 1) * 4 + 1);
        for j in 40..u.len() - 40 {
            let x = j as f64 / 4.0;
            assert!((u[j] - f(x)).abs() < 2e-2, "{j}: {} vs {}", u[j], f(x));
        }
        for k in 0..n {
            assert!((u[4 * k] - z[k]).abs() < 2e-2);
        }
    }

    #[test]
    fn a_course_road_is_its_linear_interpolant_without_the_images() {
        // 5 and 12 cycles/m on a 2.5 cm course: the linear interpolant carries each at
        // sinc²(π·κ·Δx) of its samples', and a slope with no staircase
        use std::f64::consts::PI;
        let dx = 0.025;
        let n = 8000;
        let wave = |x: f64, a: f64| {
            (2.0 * PI * 5.0 * x).sin() * a + 0.3 * (2.0 * PI * 12.0 * x + 0.4).cos()
        };
        let z: Vec<f64> = (0..n).map(|k| wave(k as f64 * dx, 1.0)).collect();
        let p = Profile::new(0.0, dx, z).unwrap();
        let h = |kappa: f64| ((PI * kappa * dx).sin() / (PI * kappa * dx)).powi(2);
        let expect = |x: f64| {
            h(5.0) * (2.0 * PI * 5.0 * x).sin() + h(12.0) * 0.3 * (2.0 * PI * 12.0 * x + 0.4).cos()
        };
        let slope = |x: f64| {
            h(5.0) * 2.0 * PI * 5.0 * (2.0 * PI * 5.0 * x).cos()
                - h(12.0) * 0.3 * 2.0 * PI * 12.0 * (2.0 * PI * 12.0 * x + 0.4).sin()
        };
        let r = course_road(&p, 1e9, dx / 16.0, Between::Linear).unwrap();
        assert!((r.dx() - dx / 16.0).abs() < 1e-12);
        let (mut worst_z, mut worst_s) = (0.0f64, 0.0f64);
        for j in 0..20_000 {
            let x = 20.0 + j as f64 * 0.00731;
            let (zz, ss) = r.eval(x);
            worst_z = worst_z.max((zz - expect(x)).abs());
            worst_s = worst_s.max((ss - slope(x)).abs());
        }
        // a staircase of the fine spacing Δx' is off by at most Σ a·k²·Δx'/2 (2.1 here,
        // of a slope of amplitude 31)
        let bound: f64 = [(1.0, 5.0), (0.3, 12.0)]
            .iter()
            .map(|(a, kappa)| a * (2.0 * PI * kappa).powi(2) * r.dx() / 2.0)
            .sum();
        assert!(worst_z < 2e-3, "elevation off by {worst_z}");
        assert!(
            worst_s < 1.05 * bound,
            "slope off by {worst_s}, bound {bound}"
        );
        // the course's own staircase, 16 times as coarse, departs from it by far more
        let stair = (0..20_000)
            .map(|j| 20.0 + j as f64 * 0.00731)
            .map(|x| (p.eval(x).1 - slope(x)).abs())
            .fold(0.0f64, f64::max);
        assert!(stair > 10.0 * worst_s, "{stair} vs {worst_s}");
        // read band-limited, the samples' own content is kept whole
        let bl = course_road(&p, 1e9, dx / 16.0, Between::BandLimited).unwrap();
        let off = (0..20_000)
            .map(|j| 20.0 + j as f64 * 0.00731)
            .map(|x| (bl.eval(x).0 - wave(x, 1.0)).abs())
            .fold(0.0f64, f64::max);
        assert!(off < 2e-3, "{off}");
        // and above the cut nothing is left
        let cut = course_road(&p, 8.0, dx / 16.0, Between::Linear).unwrap();
        let off = (0..20_000)
            .map(|j| 20.0 + j as f64 * 0.00731)
            .map(|x| (cut.eval(x).0 - h(5.0) * (2.0 * PI * 5.0 * x).sin()).abs())
            .fold(0.0f64, f64::max);
        assert!(off < 2e-3, "{off}");
    }

    #[test]
    fn a_course_reads_the_stretch_a_run_drives_and_keeps_it() {
        use std::f64::consts::PI;
        // 2 km at 2.5 cm: 1, 3 and 7 cycles/m
        let dx = 0.025;
        let z: Vec<f64> = (0..80_001)
            .map(|k| {
                let x = k as f64 * dx;
                (2.0 * PI * x).sin() + 0.2 * (6.0 * PI * x).cos() + 0.05 * (14.0 * PI * x).sin()
            })
            .collect();
        let p = Arc::new(Profile::new(-100.0, dx, z).unwrap());
        let course = Course::new(p.clone(), Between::Linear);
        let r = course.road(8.0, dx / 8.0, 512.3, 1105.7).unwrap();
        // 10 m either side, out to 50 m
        assert!((r.x_start() - 500.0).abs() < 1e-9, "{}", r.x_start());
        assert!((r.x_end() - 1150.0).abs() < 1e-6, "{}", r.x_end());
        // a trial start a centimetre on shares it
        let again = course.road(8.0, dx / 8.0, 512.31, 1105.71).unwrap();
        assert!(Arc::ptr_eq(&r, &again));
        // within the run's stretch it is the whole course's road, but for the ripple of
        // the stretch's mirrored ends, which falls off as 1/distance (2.4e-4 of the
        // amplitude 12 m in, by numpy; the diagnosis's warm-up covers 15 m and more)
        let whole = course_road(&p, 8.0, dx / 8.0, Between::Linear).unwrap();
        let worst = (0..50_000)
            .map(|j| 512.3 + j as f64 * 0.0118)
            .map(|x| (r.eval(x).0 - whole.eval(x).0).abs())
            .fold(0.0f64, f64::max);
        assert!(worst < 5e-4, "{worst}");
        // and a stretch past the course's ends is kept within it
        let end = course.road(8.0, dx / 8.0, 1880.0, 1899.0).unwrap();
        assert!((end.x_end() - p.x_end()).abs() < 1e-6);
    }

    #[test]
    fn resampling_keeps_a_band_limited_signal() {
        // 7.3 Hz and 31 Hz at 500 Hz, to 200 Hz: both below the 90 Hz cut-off
        let f = |t: f64| {
            (2.0 * std::f64::consts::PI * 7.3 * t).sin()
                + 0.5 * (2.0 * std::f64::consts::PI * 31.0 * t + 0.4).cos()
        };
        let x: Vec<f64> = (0..5000).map(|k| f(k as f64 / 500.0)).collect();
        let y = resample(&x, 2000, 0.45 * 200.0 / 500.0);
        assert_eq!(y.len(), 2000);
        for (k, v) in y.iter().enumerate().skip(100).take(1800) {
            let want = f(k as f64 / 200.0);
            assert!((v - want).abs() < 5e-3, "{k}: {v} vs {want}");
        }
        // content above the cut-off is removed: 120 Hz is gone
        let z: Vec<f64> = (0..5000)
            .map(|k| (2.0 * std::f64::consts::PI * 120.0 * k as f64 / 500.0).sin())
            .collect();
        let r = resample(&z, 2000, 0.45 * 200.0 / 500.0);
        assert!(crate::spectra::rms(&r[100..1900]) < 1e-3);
    }

    #[test]
    fn bad_runs_are_refused_with_the_place() {
        let (mut n, mut c) = cols(100, 0.005);
        c[2][40] = f64::NAN;
        let e = MeasuredRun::new("a.csv", &n, &c, Some(10.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("body_acc") && e.contains("row 41"), "{e}");
        c[2][40] = 0.0;
        c[0][50] = c[0][49];
        let e = MeasuredRun::new("a.csv", &n, &c, Some(10.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("row 51"), "{e}");
        c[0][50] = 50.0 * 0.005 + 0.002;
        let e = MeasuredRun::new("a.csv", &n, &c, Some(10.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("irregular"), "{e}");
        let (_, c) = cols(100, 0.005);
        n[2] = "body_ac".into();
        let e = MeasuredRun::new("a.csv", &n, &c, Some(10.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("did you mean `body_acc`"), "{e}");
        n[2] = "body_acc".into();
        n[1] = "pitch".into();
        let e = MeasuredRun::new("a.csv", &n, &c, Some(10.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("road_1"), "{e}");
        n[1] = "road_1".into();
        let e = MeasuredRun::new("a.csv", &n, &c, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("speed"), "{e}");
    }
}
