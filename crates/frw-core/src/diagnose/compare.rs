//! Measured against simulated: the sensor model (delay, gain, offset per channel) and the
//! cost every candidate is fitted and ranked by.
//!
//! The prediction of a measured channel m from a simulated one s is
//! `p(t) = gain·s(t − delay) + offset`: sensor artefacts are fitted here, apart from the
//! physics, so that a sensor delay is never blamed on a damper. The offset is taken per
//! run (the channel means are not compared: sensors are zeroed per run); delay and gain
//! belong to the sensor and carry over from the fit run to the held-out one.
//!
//! The cost of a model on a run is the mean over channels of the normalised mean-square
//! error `NMSE_c = Σ (m − p)² / Σ (m − m̄)²` over the run's scored window.

use std::ops::Range;
use std::sync::Arc;

use num_complex::Complex64;
use serde::Serialize;

use crate::channels::Channels;
use crate::diagnose::measured::MeasuredRun;
use crate::error::{Error, Result};
use crate::road::Profile;
use crate::scenario::Scenario;
use crate::simulate::Simulation;

/// Largest sensor delay looked for (s).
pub const MAX_DELAY: f64 = 0.01;
/// Range the sensor gain is kept in.
pub const GAIN_RANGE: (f64, f64) = (0.8, 1.25);

/// One sensor's artefacts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sensor {
    /// Delay of the measurement behind the motion (s).
    pub delay: f64,
    /// Gain (measured over true).
    pub gain: f64,
    /// Offset (channel unit), per run.
    pub offset: f64,
}

impl Default for Sensor {
    fn default() -> Self {
        Sensor {
            delay: 0.0,
            gain: 1.0,
            offset: 0.0,
        }
    }
}

/// A measured run prepared for comparison: its road as a profile and the scored window.
#[derive(Debug, Clone)]
pub struct Case {
    /// The run.
    pub run: Arc<MeasuredRun>,
    /// Its road.
    pub road: Arc<Profile>,
    /// Samples that count (after the warm-up, before the tail).
    pub window: Range<usize>,
    /// Measured mean of each channel over the window.
    pub mean: Vec<f64>,
    /// Σ (m − m̄)² of each channel over the window.
    pub energy: Vec<f64>,
    /// Largest RK4 step the fit simulations use (s).
    pub dt_max: f64,
    /// The compared band (Hz): both sides are limited to it before any comparison, so
    /// that content the model cannot resolve (road texture beyond the measured road's
    /// resolution, noise beyond the sensors' band) does not count as a gap.
    pub band: (f64, f64),
    /// The measured channels limited to `band`.
    pub measured: Vec<Vec<f64>>,
}

impl Case {
    /// Prepares `run` for vehicle `stations`, scoring samples in `window`.
    pub fn new(
        run: Arc<MeasuredRun>,
        stations: &[f64; 5],
        window: Range<usize>,
        dt_max: f64,
        band: (f64, f64),
    ) -> Result<Self> {
        let road = run.profile(stations)?;
        let mut mean = Vec::new();
        let mut energy = Vec::new();
        let measured: Vec<Vec<f64>> = run
            .channels
            .iter()
            .map(|(_, c)| shaped(c, 0.0, run.fs, Some(band)))
            .collect();
        for ((name, _), c) in run.channels.iter().zip(&measured) {
            let w = &c[window.clone()];
            let m = w.iter().sum::<f64>() / w.len() as f64;
            let e: f64 = w.iter().map(|v| (v - m) * (v - m)).sum();
            if !(e > 0.0) {
                return Err(Error::MeasuredData {
                    run: run.label.clone(),
                    reason: format!("channel `{name}` is constant over the scored window"),
                    hint: "drop a dead channel from the file".into(),
                });
            }
            mean.push(m);
            energy.push(e);
        }
        Ok(Case {
            run,
            road,
            window,
            mean,
            energy,
            dt_max,
            band,
            measured,
        })
    }

    /// Simulates scenario `sc` on this run's road and speed, sampled as the run is.
    pub fn simulate(&self, sc: &Scenario) -> Result<Channels> {
        let run = &self.run;
        let mut sc = sc.clone();
        let sub = (1.0 / (run.fs * self.dt_max)).ceil().max(1.0);
        sc.run.speed = run.speed;
        sc.run.output_rate = run.fs;
        sc.run.dt = 1.0 / (run.fs * sub);
        sc.run.duration = run.duration();
        let mut sim = Simulation::on_road(&sc, self.road.clone())?;
        // rear station over x = 0 at the first sample (see MeasuredRun::profile)
        sim.x0 = -sc.vehicle.stations[4];
        sim.run_collect()
    }
}

/// `x` delayed by `tau` seconds at sample rate `fs` and, with `band` = (f_lo, f_hi) in
/// Hz, limited to that band: a phase shift and a mask of its spectrum (exact for a
/// band-limited signal; the first and last few samples wrap around, which the scored
/// window leaves out).
pub fn shaped(x: &[f64], tau: f64, fs: f64, band: Option<(f64, f64)>) -> Vec<f64> {
    if tau == 0.0 && band.is_none() {
        return x.to_vec();
    }
    let n = x.len();
    let (forward, inverse) = PLANNER.with(|p| {
        let mut p = p.borrow_mut();
        (p.plan_fft_forward(n), p.plan_fft_inverse(n))
    });
    let mut buf: Vec<Complex64> = x.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    forward.process(&mut buf);
    // e^{−i·2π·f_k·τ} for k = 0..=n/2 by recurrence (one sincos, not one per bin)
    let step = Complex64::from_polar(1.0, -2.0 * std::f64::consts::PI * fs / n as f64 * tau);
    let mut rot = Vec::with_capacity(n / 2 + 1);
    let mut r = Complex64::new(1.0, 0.0);
    for _ in 0..=n / 2 {
        rot.push(r);
        r *= step;
    }
    for (k, b) in buf.iter_mut().enumerate() {
        // signed frequency index; negative frequencies get the conjugate factor, and the
        // Nyquist bin of an even length a real one
        let (kk, neg) = if k <= n / 2 {
            (k, false)
        } else {
            (n - k, true)
        };
        let f = kk as f64 * fs / n as f64;
        if let Some((lo, hi)) = band
            && !(f >= lo && f <= hi)
        {
            *b = Complex64::new(0.0, 0.0);
            continue;
        }
        *b *= if n.is_multiple_of(2) && k == n / 2 {
            Complex64::new(rot[kk].re, 0.0)
        } else if neg {
            rot[kk].conj()
        } else {
            rot[kk]
        };
    }
    inverse.process(&mut buf);
    buf.iter().map(|c| c.re / n as f64).collect()
}

thread_local! {
    /// FFT plans per thread: the fits shape signals of one length thousands of times.
    static PLANNER: std::cell::RefCell<rustfft::FftPlanner<f64>> =
        std::cell::RefCell::new(rustfft::FftPlanner::new());
}

/// `x` delayed by `tau` seconds (see [`shaped`]).
pub fn delayed(x: &[f64], tau: f64, fs: f64) -> Vec<f64> {
    shaped(x, tau, fs, None)
}

/// The delay (s, within ±[`MAX_DELAY`]) that best lines `s` up with `m` over `w`: the peak
/// of their cross-correlation, refined by a parabola through the best lag and its
/// neighbours.
pub fn estimate_delay(m: &[f64], s: &[f64], w: &Range<usize>, fs: f64) -> f64 {
    let lmax = (MAX_DELAY * fs).ceil() as isize;
    let corr = |lag: isize| -> f64 {
        w.clone()
            .map(|k| {
                let j = k as isize - lag;
                if j < 0 || j as usize >= s.len() {
                    0.0
                } else {
                    m[k] * s[j as usize]
                }
            })
            .sum()
    };
    let c: Vec<f64> = (-lmax - 1..=lmax + 1).map(corr).collect();
    let (best, _) = (1..c.len() - 1).fold((1, f64::NEG_INFINITY), |(b, v), i| {
        if c[i] > v { (i, c[i]) } else { (b, v) }
    });
    let (a, b, d) = (c[best - 1], c[best], c[best + 1]);
    let denom = a - 2.0 * b + d;
    let frac = if denom < 0.0 {
        0.5 * (a - d) / denom
    } else {
        0.0
    };
    ((best as isize - lmax - 1) as f64 + frac.clamp(-0.5, 0.5)) / fs
}

/// How a model's simulation compares with one run.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// The sensor model used per channel.
    pub sensors: Vec<Sensor>,
    /// Prediction of each measured channel (full run length).
    pub predicted: Vec<Vec<f64>>,
    /// NMSE per channel over the window.
    pub nmse: Vec<f64>,
}

impl Comparison {
    /// The cost: mean NMSE over channels.
    pub fn cost(&self) -> f64 {
        self.nmse.iter().sum::<f64>() / self.nmse.len() as f64
    }

    /// Residuals over the window scaled so that their sum of squares is the cost: what
    /// the least-squares fit minimises.
    pub fn scaled_residuals(&self, case: &Case) -> Vec<f64> {
        let nc = self.nmse.len() as f64;
        let mut out = Vec::with_capacity(case.window.len() * self.nmse.len());
        for (c, m) in case.measured.iter().enumerate() {
            let s = 1.0 / (case.energy[c] * nc).sqrt();
            out.extend(
                case.window
                    .clone()
                    .map(|k| (m[k] - self.predicted[c][k]) * s),
            );
        }
        out
    }
}

/// Compares simulation `sim` with `case` in its band. With `sensors` given (from the fit run) their
/// delays and gains are kept; without, delays are estimated unless `delays` says them,
/// and gains fitted by least squares within [`GAIN_RANGE`].
pub fn compare(
    case: &Case,
    sim: &Channels,
    sensors: Option<&[Sensor]>,
    delays: Option<&[f64]>,
) -> Comparison {
    let run = &case.run;
    let w = &case.window;
    let mut out = Comparison {
        sensors: vec![],
        predicted: vec![],
        nmse: vec![],
    };
    for (c, (name, _)) in run.channels.iter().enumerate() {
        let m = &case.measured[c];
        let s = sim
            .get(name)
            .expect("measured channels are dictionary channels");
        let delay = match (sensors, delays) {
            (Some(sn), _) => sn[c].delay,
            (None, Some(d)) => d[c],
            (None, None) => estimate_delay(m, s, w, run.fs),
        };
        let sd = shaped(s, delay, run.fs, Some(case.band));
        let nw = w.len() as f64;
        let sm = sd[w.clone()].iter().sum::<f64>() / nw;
        let gain = match sensors {
            Some(sn) => sn[c].gain,
            None => {
                let (mut sxy, mut sxx) = (0.0, 0.0);
                for k in w.clone() {
                    sxy += (sd[k] - sm) * (m[k] - case.mean[c]);
                    sxx += (sd[k] - sm) * (sd[k] - sm);
                }
                if sxx > 0.0 {
                    (sxy / sxx).clamp(GAIN_RANGE.0, GAIN_RANGE.1)
                } else {
                    1.0
                }
            }
        };
        let offset = case.mean[c] - gain * sm;
        let p: Vec<f64> = sd.iter().map(|v| gain * v + offset).collect();
        let rss: f64 = w.clone().map(|k| (m[k] - p[k]).powi(2)).sum();
        out.nmse.push(rss / case.energy[c]);
        out.predicted.push(p);
        out.sensors.push(Sensor {
            delay,
            gain,
            offset,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_delayed_sine_lines_up_again() {
        let fs = 200.0;
        let x: Vec<f64> = (0..2000)
            .map(|k| (2.0 * std::f64::consts::PI * 3.0 * k as f64 / fs).sin())
            .collect();
        let tau = 0.0037;
        let y = delayed(&x, tau, fs);
        // y(t) = x(t − tau)
        for k in 100..1900 {
            let t = k as f64 / fs - tau;
            let expect = (2.0 * std::f64::consts::PI * 3.0 * t).sin();
            assert!((y[k] - expect).abs() < 1e-3, "{k}: {} vs {expect}", y[k]);
        }
        let est = estimate_delay(&y, &x, &(100..1900), fs);
        assert!((est - tau).abs() < 5e-4, "{est}");
    }
}
