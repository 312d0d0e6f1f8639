//! Runs as read, put on one grid and cut into segments, each placed on the course.

use std::sync::Arc;

use serde::Serialize;

use super::align::{ALIGN_RATE, align};
use super::{AlignMethod, CourseSpec, Dropouts, MeasurementSpec, Role, RunSpec, SpeedKind};
use crate::diagnose::inputs::{self, RoadError};
use crate::diagnose::measured::{Course, MeasuredRun, RoadInput, low_passed, speed_travel};
use crate::error::{Error, Result};
use frw_core::road::Profile;
use frw_core::scenario::Scenario;
use frw_core::sensors::{Sensor, unit};
use frw_core::vehicle::STATIONS;

/// One column as read: its time stamps (s) and raw values (NaN where missing).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Time (s).
    pub t: Vec<f64>,
    /// Values (raw unit).
    pub v: Vec<f64>,
}

/// One run's data as read: a series per sensor (in the description's order), then the
/// speed source's columns ([`MeasurementSpec::speed_columns`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RawRun {
    /// The run's file, for messages.
    pub file: String,
    /// Sensor series, then speed series.
    pub series: Vec<Series>,
}

/// How one run was prepared.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunPrep {
    /// Run name.
    pub name: String,
    /// `fit` or `holdout`.
    pub role: Role,
    /// The front station's position on the course at the run's first sample (m).
    pub start: f64,
    /// The alignment's mean correlation (`None` when the start was given).
    pub correlation: Option<f64>,
    /// The start the nominal model's alignment found, when the chosen model's moved it.
    pub first_start: Option<f64>,
    /// The grid's rate (Hz) and the slowest channel's (Hz).
    pub rates: [f64; 2],
    /// Mean and range of the speed (m/s).
    pub speed: [f64; 3],
    /// Dropouts found `[t0, t1]` (s), each longer than `max_gap`.
    pub dropouts: Vec<[f64; 2]>,
    /// The segments used `[t0, t1]` (s).
    pub segments: Vec<[f64; 2]>,
    /// What was left out and why.
    pub notes: Vec<String>,
}

/// The runs a description yields, ready for the diagnosis.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Fit runs (segments).
    pub fit: Vec<MeasuredRun>,
    /// Held-out runs (segments).
    pub holdout: Vec<MeasuredRun>,
    /// How each run was prepared.
    pub runs: Vec<RunPrep>,
    /// The run (index in `runs`) each fit segment comes from.
    pub fit_owner: Vec<usize>,
    /// The run each held-out segment comes from.
    pub holdout_owner: Vec<usize>,
}

impl Prepared {
    /// Moves run `i`'s start on the course by `delta` (m), in every segment.
    pub(super) fn shift(&mut self, i: usize, delta: f64) {
        let segs = self
            .fit
            .iter_mut()
            .zip(&self.fit_owner)
            .chain(self.holdout.iter_mut().zip(&self.holdout_owner));
        for (run, _) in segs.filter(|(_, o)| **o == i) {
            if let RoadInput::Course { start, .. } = &mut run.road {
                *start += delta;
            }
        }
        self.runs[i].start += delta;
    }

    /// Run `i`'s segments.
    pub(super) fn segments(&self, i: usize) -> Vec<MeasuredRun> {
        self.fit
            .iter()
            .zip(&self.fit_owner)
            .chain(self.holdout.iter().zip(&self.holdout_owner))
            .filter(|(_, o)| **o == i)
            .map(|(r, _)| r.clone())
            .collect()
    }
}

/// A course profile from (x, z) as read, in the course's unit: uniform, or
/// interpolated to `dx` (default the median spacing).
pub fn course_profile(spec: &CourseSpec, x: &[f64], z: &[f64]) -> Result<Profile> {
    let (fx, fz) = spec.scales()?;
    let x: Vec<f64> = x.iter().map(|v| v * fx).collect();
    let z: Vec<f64> = z.iter().map(|v| v * fz).collect();
    if let Ok(p) = Profile::from_samples(&x, &z)
        && spec.dx.is_none()
    {
        return Ok(p);
    }
    let dx = match spec.dx {
        Some(d) => d,
        None => {
            let mut d: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
            d.sort_by(f64::total_cmp);
            d.get(d.len() / 2).copied().unwrap_or(0.0)
        }
    };
    Ok(Profile::through(&x, &z, dx)?)
}

/// Course `p` as `spec` measured it: with the description's `noise` (rms, in the
/// elevation's unit), its error in space ([`inputs::described`], wavenumber for
/// frequency) and its Wiener estimate in its place; as it is, taken as exact, without
/// one (or with `noise = 0`).
///
/// A course's noise is not searched for in its spectrum as a road channel's is: a
/// profile resolves wavelengths down to centimetres, where real roads leave ISO 8608's
/// slope (macrotexture flattens the spectrum just as noise does), and the search found
/// 1.6 mm of "noise" on the exact 25-mm course of an `frw twin --layout logger` case,
/// whose synthetic road flattens above 8 cycles/m. The profilometer's specification
/// says what its noise is.
fn measured_course(
    spec: &CourseSpec,
    p: Arc<Profile>,
) -> Result<(Arc<Profile>, Option<RoadError>)> {
    let (_, fz) = spec.scales()?;
    let Some(e) = spec
        .noise
        .and_then(|n| inputs::described(p.z(), 1.0 / p.dx(), n * fz))
        .filter(|e| e.noise > 0.0)
    else {
        return Ok((p, None));
    };
    let z = inputs::wiener(p.z(), &e);
    Ok((Arc::new(Profile::new(p.x_start(), p.dx(), z)?), Some(e)))
}

/// Prepares every run of `spec` (data in `raw`, one per `spec.runs`) on `course` for
/// the nominal model `nominal`. `min_seconds` is the shortest segment worth keeping.
pub(crate) fn prepare(
    spec: &MeasurementSpec,
    nominal: &Scenario,
    course: Arc<Profile>,
    raw: &[RawRun],
    min_seconds: f64,
) -> Result<Prepared> {
    let sensors = spec.validate(nominal.comfort.seat_x)?;
    let speed_cols = spec.speed_columns()?;
    let (course, error) = measured_course(&spec.course, course)?;
    let shared = Course::measured(
        course.clone(),
        spec.course.between,
        error,
        spec.course.footprint,
    );
    let mut out = Prepared {
        fit: vec![],
        holdout: vec![],
        runs: vec![],
        fit_owner: vec![],
        holdout_owner: vec![],
    };
    // each run on its own (aligning one simulates the whole course), in parallel; the
    // first run's error in the description's order is the one reported
    use rayon::prelude::*;
    let prepared: Vec<Result<(Vec<MeasuredRun>, RunPrep)>> = spec
        .runs
        .par_iter()
        .zip(raw)
        .map(|(rs, rr)| {
            prepare_run(
                spec,
                rs,
                rr,
                &sensors,
                &speed_cols,
                nominal,
                &shared,
                min_seconds,
            )
        })
        .collect();
    for (i, (rs, done)) in spec.runs.iter().zip(prepared).enumerate() {
        let (runs, prep) = done?;
        match rs.role {
            Role::Fit => {
                out.fit_owner.extend(std::iter::repeat_n(i, runs.len()));
                out.fit.extend(runs);
            }
            Role::Holdout => {
                out.holdout_owner.extend(std::iter::repeat_n(i, runs.len()));
                out.holdout.extend(runs);
            }
        }
        out.runs.push(prep);
    }
    if out.fit.is_empty() {
        // say why, run by run: the notes name each segment left out, its length and the
        // length the diagnosis needs
        let why: Vec<String> = out
            .runs
            .iter()
            .filter(|r| r.role == Role::Fit)
            .map(|r| {
                let notes = if r.notes.is_empty() {
                    format!("no segment of at least {min_seconds:.0} s")
                } else {
                    r.notes.join("; ")
                };
                format!("{}: {notes}", r.name)
            })
            .collect();
        return Err(Error::input(format!(
            "no fit run has a usable segment of at least {min_seconds:.0} s ({}); give longer runs, fewer or shorter `exclude` windows, or bridge short dropouts with dropouts.max_gap",
            why.join("; ")
        )));
    }
    Ok(out)
}

/// A series on the grid: values and whether each grid point is backed by data.
struct Gridded {
    v: Vec<f64>,
    ok: Vec<bool>,
    rate: f64,
    dropouts: Vec<[f64; 2]>,
}

/// Median step of increasing times `t`, or an error naming the first row that is not.
fn median_step(run: &str, col: &str, t: &[f64]) -> Result<f64> {
    if t.len() < 3 {
        return Err(Error::measured(
            run,
            format!("column `{col}` has only {} samples", t.len()),
            "give at least a few seconds of data",
        ));
    }
    if let Some(k) = (1..t.len()).find(|&k| !(t[k] > t[k - 1])) {
        return Err(Error::measured(
            run,
            format!(
                "column `{col}`: time does not increase at sample {} (t = {} s after {} s)",
                k + 1,
                t[k],
                t[k - 1]
            ),
            "sort the samples by time and drop duplicates",
        ));
    }
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_by(f64::total_cmp);
    Ok(d[d.len() / 2])
}

/// A uniform time grid: `t0 + k/fs` for k < n.
#[derive(Debug, Clone, Copy)]
struct Grid {
    t0: f64,
    fs: f64,
    n: usize,
}

/// Puts `s` on grid `g`, bridging gaps up to `max_gap` s (or all gaps with
/// `bridge_all`).
fn grid(
    run: &str,
    col: &str,
    s: &Series,
    g: Grid,
    max_gap: f64,
    bridge_all: bool,
) -> Result<Gridded> {
    let Grid { t0, fs, n } = g;
    let step = median_step(run, col, &s.t)?;
    // the samples that are there
    let (t, v): (Vec<f64>, Vec<f64>) =
        s.t.iter()
            .zip(&s.v)
            .filter(|(_, v)| v.is_finite())
            .map(|(a, b)| (*a, *b))
            .unzip();
    if t.len() < 2 {
        return Err(Error::measured(
            run,
            format!("column `{col}` has no finite values"),
            "check the column, or leave the sensor out",
        ));
    }
    let mut dropouts = Vec::new();
    for w in t.windows(2) {
        if w[1] - w[0] > 1.5 * step && w[1] - w[0] > max_gap {
            dropouts.push([w[0], w[1]]);
        }
    }
    let mut out = Gridded {
        v: vec![0.0; n],
        ok: vec![false; n],
        rate: 1.0 / step,
        dropouts,
    };
    let mut j = 0;
    for k in 0..n {
        let tk = t0 + k as f64 / fs;
        while j + 2 < t.len() && t[j + 1] < tk {
            j += 1;
        }
        let (ta, tb) = (t[j], t[j + 1]);
        if tk < ta - 1e-9 || tk > tb + 1e-9 {
            continue;
        }
        let f = ((tk - ta) / (tb - ta)).clamp(0.0, 1.0);
        out.v[k] = v[j] + f * (v[j + 1] - v[j]);
        // a grid point on a sample is backed by it, whatever gap follows or precedes it
        let on_sample = (tk - ta).abs() < 1e-9 || (tk - tb).abs() < 1e-9;
        out.ok[k] = bridge_all || on_sample || !(tb - ta > 1.5 * step && tb - ta > max_gap);
    }
    Ok(out)
}

/// Centred moving average over `w` samples (odd), shrinking at the ends.
fn smooth(x: &[f64], w: usize) -> Vec<f64> {
    if w <= 1 {
        return x.to_vec();
    }
    let h = w / 2;
    let mut cum = vec![0.0; x.len() + 1];
    for (k, v) in x.iter().enumerate() {
        cum[k + 1] = cum[k] + v;
    }
    (0..x.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(h), (k + h + 1).min(x.len()));
            (cum[b] - cum[a]) / (b - a) as f64
        })
        .collect()
}

/// The most samples a run's grid may hold (14 h at 1 kHz): a time column in the wrong
/// unit or one stray time stamp would otherwise ask for a grid of terabytes.
pub const MAX_GRID_SAMPLES: usize = 50_000_000;

/// One run's data on one uniform time grid, before it is placed on the course.
#[derive(Debug, Clone, PartialEq)]
pub struct OnGrid {
    /// Grid rate (Hz): the fastest channel's.
    pub fs: f64,
    /// Time of the first grid sample (s): the latest first sample of the channels.
    pub t0: f64,
    /// Grid samples.
    pub len: usize,
    /// Rate of the slowest sensor channel (Hz).
    pub slowest: f64,
    /// Each sensor's name and values on the grid (SI).
    pub channels: Vec<(String, Vec<f64>)>,
    /// Whether every channel has data at each grid sample.
    pub ok: Vec<bool>,
    /// Dropouts longer than `dropouts.max_gap` (s, from–to), sorted.
    pub dropouts: Vec<[f64; 2]>,
    /// Speed on the grid (m/s, ≥ 0).
    pub speed: Vec<f64>,
}

/// Puts run `rr` (read for `spec`, its sensors `sensors` and speed columns
/// `speed_cols` as [`MeasurementSpec::validate`] and [`MeasurementSpec::speed_columns`]
/// give them) on one grid: the fastest channel's rate over the span every channel
/// covers, gaps up to `dropouts.max_gap` bridged, the speed derived from its source.
/// `label` names the run in errors.
pub fn on_grid(
    spec: &MeasurementSpec,
    sensors: &[Sensor],
    speed_cols: &[(String, f64)],
    rr: &RawRun,
    label: &str,
) -> Result<OnGrid> {
    let ns = sensors.len();
    if rr.series.len() != ns + speed_cols.len() {
        return Err(Error::measured(
            label,
            format!(
                "{} series for {ns} sensors and {} speed columns",
                rr.series.len(),
                speed_cols.len()
            ),
            "read one series per sensor, then one per speed column",
        ));
    }
    // the grid: the fastest channel's rate, over the span every channel covers
    let mut fs: f64 = 0.0;
    let (mut t_lo, mut t_hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (s, name) in rr.series.iter().zip(
        spec.sensors
            .iter()
            .map(|s| s.column.clone().unwrap_or_default())
            .chain(speed_cols.iter().map(|c| c.0.clone())),
    ) {
        let step = median_step(label, &name, &s.t)?;
        fs = fs.max(1.0 / step);
        t_lo = t_lo.max(s.t[0]);
        t_hi = t_hi.min(*s.t.last().expect("checked"));
    }
    if !(t_hi > t_lo) {
        return Err(Error::measured(
            label,
            format!(
                "its channels share no time span (the latest start is {t_lo} s, the earliest end {t_hi} s)"
            ),
            "check the time column of each file and channel",
        ));
    }
    let span = (t_hi - t_lo) * fs * (1.0 + 1e-9);
    if !(span < MAX_GRID_SAMPLES as f64) {
        return Err(Error::measured(
            label,
            format!(
                "it spans {} s at {fs:.4} Hz: over {MAX_GRID_SAMPLES} samples",
                t_hi - t_lo
            ),
            "check the time column's unit ([time] unit) and look for a stray time stamp",
        ));
    }
    let n = span.floor() as usize + 1;
    let gr = Grid { t0: t_lo, fs, n };
    let dp = &spec.dropouts;
    let bridge_all = dp.handle == Dropouts::Interpolate;
    let mut channels = Vec::with_capacity(ns);
    let mut ok = vec![true; n];
    let mut slowest = f64::INFINITY;
    let mut dropouts: Vec<[f64; 2]> = Vec::new();
    for (i, s) in rr.series[..ns].iter().enumerate() {
        let col = spec.sensors[i].column.as_deref().unwrap_or_default();
        let g = grid(label, col, s, gr, dp.max_gap, bridge_all)?;
        if dp.handle == Dropouts::Refuse
            && let Some(d) = g.dropouts.first()
        {
            return Err(Error::measured(
                label,
                format!("column `{col}` drops out from t = {} s to {} s", d[0], d[1]),
                "set dropouts.handle = \"split\" to use the data around it, or \"interpolate\"",
            ));
        }
        slowest = slowest.min(g.rate);
        dropouts.extend(&g.dropouts);
        for (o, k) in ok.iter_mut().zip(&g.ok) {
            *o &= *k;
        }
        let sensor = &sensors[i];
        channels.push((
            sensor.name.clone(),
            g.v.iter().map(|&r| sensor.to_si(r)).collect::<Vec<f64>>(),
        ));
    }
    dropouts.sort_by(|a, b| a[0].total_cmp(&b[0]));
    dropouts.dedup();
    let speed = speed_on_grid(spec, speed_cols, &rr.series[ns..], gr, label)?;
    Ok(OnGrid {
        fs,
        t0: t_lo,
        len: n,
        slowest,
        channels,
        ok,
        dropouts,
        speed,
    })
}

/// The speed (m/s, ≥ 0) on grid `gr` from the speed source's `series` (its own gaps
/// always bridged), smoothed over `speed.smoothing`.
fn speed_on_grid(
    spec: &MeasurementSpec,
    speed_cols: &[(String, f64)],
    series: &[Series],
    gr: Grid,
    label: &str,
) -> Result<Vec<f64>> {
    let Grid { fs, n, .. } = gr;
    let smooth_n = ((spec.speed.smoothing * fs).round() as usize) | 1;
    Ok(match spec.speed.source {
        SpeedKind::Constant => {
            let f = spec
                .speed
                .unit
                .as_deref()
                .map_or(Ok(1.0), |u| unit(u, "speed.unit").map(|u| u.1))?;
            vec![spec.speed.value.expect("validated") * f; n]
        }
        SpeedKind::Speed => {
            let g = grid(label, &speed_cols[0].0, &series[0], gr, 0.0, true)?;
            smooth(&g.v, smooth_n)
                .iter()
                .map(|v| (v * speed_cols[0].1).max(0.0))
                .collect()
        }
        SpeedKind::Distance | SpeedKind::Gnss => {
            let d: Vec<f64> = if spec.speed.source == SpeedKind::Distance {
                let g = grid(label, &speed_cols[0].0, &series[0], gr, 0.0, true)?;
                g.v.iter().map(|v| v * speed_cols[0].1).collect()
            } else {
                let lat = grid(label, &speed_cols[0].0, &series[0], gr, 0.0, true)?;
                let lon = grid(label, &speed_cols[1].0, &series[1], gr, 0.0, true)?;
                let r = 6_371_000.0f64;
                let mut d = vec![0.0; n];
                for k in 1..n {
                    let la = (lat.v[k] + lat.v[k - 1]).to_radians() / 2.0;
                    let dy = (lat.v[k] - lat.v[k - 1]).to_radians() * r;
                    let dx = (lon.v[k] - lon.v[k - 1]).to_radians() * r * la.cos();
                    d[k] = d[k - 1] + dx.hypot(dy);
                }
                d
            };
            let d = smooth(&d, smooth_n);
            let mut v: Vec<f64> = (0..n)
                .map(|k| {
                    let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
                    (d[b] - d[a]) * fs / (b - a) as f64
                })
                .collect();
            v = smooth(&v, smooth_n);
            v.iter().map(|x| x.max(0.0)).collect()
        }
    })
}

#[allow(clippy::too_many_arguments)]
fn prepare_run(
    spec: &MeasurementSpec,
    rs: &RunSpec,
    rr: &RawRun,
    sensors: &[Sensor],
    speed_cols: &[(String, f64)],
    nominal: &Scenario,
    shared: &Arc<Course>,
    min_seconds: f64,
) -> Result<(Vec<MeasuredRun>, RunPrep)> {
    let course = shared.profile();
    let label = format!("{} ({})", rs.name, rr.file);
    let anti_alias = spec.logger.anti_alias()?;
    let OnGrid {
        fs,
        t0: t_lo,
        len: n,
        slowest,
        channels,
        mut ok,
        dropouts,
        speed,
    } = on_grid(spec, sensors, speed_cols, rr, &label)?;
    let travel = speed_travel(&label, fs, &speed)?;
    let duration = (n - 1) as f64 / fs;
    let total = travel.distance(duration);
    let mean_speed = total / duration;
    let (vlo, vhi) = speed
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    // the whole run, as the alignment sees it
    let whole = MeasuredRun {
        label: label.clone(),
        fs,
        slowest,
        t0: t_lo,
        len: n,
        travel: travel.clone(),
        channels,
        sensors: sensors.to_vec(),
        road: RoadInput::Course {
            course: shared.clone(),
            start: 0.0,
        },
        road_error: None,
        anti_alias,
        resampled: false,
        logged_fs: fs,
    };
    let l = nominal.vehicle.stations;
    let wheelbase = l[0] - l[STATIONS - 1];
    let (start, correlation) = match spec.align.method {
        AlignMethod::Given => (rs.start.or(spec.align.start).expect("validated"), None),
        AlignMethod::Auto => {
            let smooth = Arc::new(low_passed(course, 0.45 * ALIGN_RATE / vhi.max(1e-3))?);
            let (s, r) = align(&whole, &ok, nominal, &smooth, spec.align.search)?;
            if r < spec.align.min_correlation {
                return Err(Error::measured(
                    &label,
                    format!(
                        "its best alignment to the course (start = {s:.2} m) correlates only {r:.2}, below align.min_correlation = {}",
                        spec.align.min_correlation
                    ),
                    "check that the run was driven on this course and the sensors' columns, or give the start (align.method = \"given\")",
                ));
            }
            (s, Some(r))
        }
    };
    let (need_from, need_to) = (start - wheelbase, start + total);
    if need_from < course.x_start() - 1e-9 || need_to > course.x_end() + 1e-9 {
        return Err(Error::measured(
            &label,
            format!(
                "the run needs the course from {need_from:.1} m to {need_to:.1} m (start {start:.1} m, {total:.1} m travelled, wheelbase {wheelbase:.2} m), the profile covers {:.1} m to {:.1} m",
                course.x_start(),
                course.x_end()
            ),
            "give a longer course profile, or check the run's start and speed",
        ));
    }
    // usable samples: in a window, not excluded, backed by data
    let t_of = |k: usize| t_lo + k as f64 / fs;
    for (k, o) in ok.iter_mut().enumerate() {
        let t = t_of(k);
        let inside = rs.windows.is_empty() || rs.windows.iter().any(|w| t >= w[0] && t <= w[1]);
        let out = rs.exclude.iter().any(|w| t >= w[0] && t <= w[1]);
        *o &= inside && !out;
    }
    let mut segments: Vec<(usize, usize)> = Vec::new();
    let mut k = 0;
    while k < n {
        if !ok[k] {
            k += 1;
            continue;
        }
        let a = k;
        while k < n && ok[k] {
            k += 1;
        }
        segments.push((a, k));
    }
    let mut notes = Vec::new();
    let mut runs = Vec::new();
    let mut used = Vec::new();
    for &(a, b) in &segments {
        let secs = (b - a - 1) as f64 / fs;
        if secs < min_seconds {
            notes.push(format!(
                "{:.2}–{:.2} s left out: {secs:.1} s is shorter than the {min_seconds:.0} s the diagnosis needs",
                t_of(a),
                t_of(b - 1)
            ));
            continue;
        }
        let seg_travel = speed_travel(&label, fs, &speed[a..b])?;
        // the course's error as this segment's wheels meet it, at its mean speed
        let seg_speed = seg_travel.distance(secs) / secs.max(1e-9);
        let tag = if segments.len() > 1 || a > 0 || b < n {
            format!("{} [{:.1}–{:.1} s]", rs.name, t_of(a), t_of(b - 1))
        } else {
            rs.name.clone()
        };
        runs.push(MeasuredRun {
            label: tag,
            fs,
            slowest,
            t0: t_of(a),
            len: b - a,
            travel: seg_travel,
            channels: whole
                .channels
                .iter()
                .map(|(n, c)| (n.clone(), c[a..b].to_vec()))
                .collect(),
            sensors: sensors.to_vec(),
            road: RoadInput::Course {
                course: shared.clone(),
                start: start + travel.distance(a as f64 / fs),
            },
            road_error: shared.error().map(|e| e.at_speed(seg_speed)),
            anti_alias,
            resampled: false,
            logged_fs: fs,
        });
        used.push([t_of(a), t_of(b - 1)]);
    }
    let prep = RunPrep {
        name: rs.name.clone(),
        role: rs.role,
        start,
        correlation,
        first_start: None,
        rates: [fs, slowest],
        speed: [mean_speed, vlo, vhi],
        dropouts,
        segments: used,
        notes,
    };
    Ok((runs, prep))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::measured::Between;

    #[test]
    fn a_course_in_m_and_mm_is_read_at_its_own_units() {
        let spec = |unit: &str, x_unit: Option<&str>, z_unit: Option<&str>| CourseSpec {
            profile: "course.csv".into(),
            x_column: "x".into(),
            z_column: "z".into(),
            unit: unit.into(),
            x_unit: x_unit.map(Into::into),
            z_unit: z_unit.map(Into::into),
            dx: None,
            between: Default::default(),
            noise: None,
            footprint: None,
        };
        // a profilometer's file: x in m every 5 cm, z in mm
        let x: Vec<f64> = (0..200).map(|k| 0.05 * k as f64).collect();
        let z: Vec<f64> = x.iter().map(|x| 12.0 * (x * 0.7).sin()).collect();
        let p = course_profile(&spec("m", None, Some("mm")), &x, &z).unwrap();
        assert!((p.dx() - 0.05).abs() < 1e-12);
        assert!((p.z()[100] - 0.012 * (5.0f64 * 0.7).sin()).abs() < 1e-12);
        // one unit for both reads the same file 1000x too short
        let both = course_profile(&spec("mm", None, None), &x, &z).unwrap();
        assert!((both.dx() - 5e-5).abs() < 1e-15);
        // x_unit over unit
        let cm = course_profile(&spec("mm", Some("cm"), None), &x, &z).unwrap();
        assert!((cm.dx() - 5e-4).abs() < 1e-15);
        let e = course_profile(&spec("m", None, Some("inch")), &x, &z).unwrap_err();
        assert!(e.to_string().contains("course.z_unit"), "{e}");
    }

    fn course_spec(noise: Option<f64>, footprint: Option<f64>) -> CourseSpec {
        CourseSpec {
            profile: "course.csv".into(),
            x_column: "x".into(),
            z_column: "z".into(),
            unit: "m".into(),
            x_unit: None,
            z_unit: Some("mm".into()),
            dx: None,
            between: Default::default(),
            noise,
            footprint,
        }
    }

    /// A class D road of 600 m at 25 mm (G(n) = 1.024e-5·n^−2 m²/(cycles/m), random
    /// phases up to its Nyquist wavenumber, not frw's ISO-band synthesis), and the same
    /// with white noise of `sigma` m on it, as a profilometer with that noise gives it.
    fn courses(sigma: f64) -> (Arc<Profile>, Arc<Profile>) {
        let dx = 0.025;
        let (clean, noisy) = inputs::tests::road(1.024e-5, 2.0, 1.0 / dx, 600.0, sigma, 5);
        let p = |z: Vec<f64>| Arc::new(Profile::new(0.0, dx, z).unwrap());
        (p(clean), p(noisy))
    }

    fn rms_from(a: &[f64], b: &[f64]) -> f64 {
        (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
    }

    #[test]
    fn a_described_course_noise_is_taken_in_the_elevation_s_unit_and_its_estimate_driven() {
        let sigma = 1e-3;
        let (clean, noisy) = courses(sigma);
        // 1 mm described (z in mm)
        let (est, e) = measured_course(&course_spec(Some(1.0), None), noisy.clone()).unwrap();
        let e = e.expect("described");
        assert_eq!(e.source, inputs::ErrorSource::Description);
        assert!((e.rms - sigma).abs() < 1e-12, "{}", e.rms);
        // in space: the rate is the course's samples per metre
        assert!((e.fs - 1.0 / clean.dx()).abs() < 1e-9);
        // the profile the model drives is its Wiener estimate, nearer the road (the
        // noise is removed only above ~14 cycles/m, where it exceeds the road), by as
        // much as the error it still misses says
        let (before, after) = (rms_from(noisy.z(), clean.z()), rms_from(est.z(), clean.z()));
        assert!(after < 0.9 * before, "{after} against {before}");
        let dn = 0.01;
        let missed: f64 = (1..(0.5 * e.fs / dn) as usize)
            .map(|k| e.error_psd(k as f64 * dn) * dn)
            .sum();
        let ratio = after * after / missed;
        assert!(
            (0.7..1.4).contains(&ratio),
            "measured over predicted {ratio}"
        );
        // noise = 0 says the course is exact: nothing estimated, nothing filtered
        let (same, none) = measured_course(&course_spec(Some(0.0), None), noisy.clone()).unwrap();
        assert!(none.is_none() && Arc::ptr_eq(&same, &noisy));
    }

    #[test]
    fn a_course_without_a_described_noise_is_taken_as_exact() {
        // frw's own synthetic road at 25 mm flattens above 8 cycles/m, as a noisy
        // profile would: no noise is read into it
        let synthetic = Arc::new(Scenario::default().road.spec().synthesize(600.0).unwrap());
        let (same, none) = measured_course(&course_spec(None, None), synthetic.clone()).unwrap();
        assert!(none.is_none() && Arc::ptr_eq(&same, &synthetic));
        let (_, noisy) = courses(1e-3);
        let (same, none) = measured_course(&course_spec(None, None), noisy.clone()).unwrap();
        assert!(none.is_none() && Arc::ptr_eq(&same, &noisy));
    }

    #[test]
    fn a_footprint_coarser_than_the_spacing_sets_the_course_s_resolution() {
        let (clean, _) = courses(0.0);
        let sampled = Course::measured(clean.clone(), Between::Linear, None, None);
        assert!((sampled.resolution() - 0.4 / clean.dx()).abs() < 1e-9);
        let wide = Course::measured(clean.clone(), Between::Linear, None, Some(0.25));
        assert!((wide.resolution() - 0.44 / 0.25).abs() < 1e-9);
        let narrow = Course::measured(clean.clone(), Between::Linear, None, Some(0.001));
        assert!((narrow.resolution() - 0.4 / clean.dx()).abs() < 1e-9);
    }

    #[test]
    fn gaps_are_bridged_up_to_max_gap_and_marked_beyond() {
        // 100 Hz, a NaN stretch of 0.03 s and a gap of 1 s in time
        let mut t: Vec<f64> = (0..300).map(|k| k as f64 / 100.0).collect();
        t.extend((400..600).map(|k| k as f64 / 100.0));
        let mut v: Vec<f64> = t.iter().map(|t| t * 2.0).collect();
        v[50] = f64::NAN;
        v[51] = f64::NAN;
        let s = Series { t, v };
        let on_grid = |bridge_all: bool| {
            let g = Grid {
                t0: 0.0,
                fs: 100.0,
                n: 600,
            };
            grid("r", "c", &s, g, 0.05, bridge_all).unwrap()
        };
        let g = on_grid(false);
        assert!(g.ok[50] && (g.v[50] - 1.0).abs() < 1e-9);
        assert!(!g.ok[350] && g.ok[299] && g.ok[400]);
        assert_eq!(g.dropouts, vec![[2.99, 4.0]]);
        let all = on_grid(true);
        assert!(all.ok[350] && (all.v[350] - 7.0).abs() < 1e-9);
    }

    #[test]
    fn smoothing_keeps_a_line() {
        let x: Vec<f64> = (0..50).map(|k| k as f64).collect();
        let y = smooth(&x, 5);
        assert!((y[20] - 20.0).abs() < 1e-12);
    }
}
