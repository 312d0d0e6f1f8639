//! The road as an unknown: the profile under the vehicle estimated from the vehicle's own
//! channels, for a run that logged no road (or whose road channel is not trusted).
//!
//! Five stations pass over one profile at known delays, l_i/v apart, and every channel
//! responds to it through the model. Given the model's parameters, the road under the
//! front station u(t) (m, sampled at the run's rate, together with the stretch the rear
//! stations cover before the front one's first sample) is the unknown of a linear
//! inverse problem:
//!
//! - **The response.** Each channel's response to one road sample, g_c, is taken from the
//!   model itself: the scenario simulated on a road that is flat but for one sample, less
//!   the same scenario on the flat road, over the amplitude ([`IMPULSE`], small enough
//!   that the quadratic wheel stays on its tangent). It holds the stations' delays, the
//!   virtual sensors and the logger's filter, exactly as the diagnosis simulates them.
//! - **The prior.** ISO 8608's waviness: the road's one-sided temporal PSD S(f) = G(f/v)/v,
//!   G(n) = G(n0)·(n/n0)^−2, held flat below [`PRIOR_FLOOR`] Hz (where the channels see
//!   nothing and the road's level would be undetermined). G(n0) is fitted to the estimate
//!   in the band the channels resolve (an empirical-Bayes level), starting at class D.
//! - **The estimate** minimises Σ_c ‖y_c − g_c ∗ u‖²/σ_c² + uᵀΣ⁻¹u, the posterior mean
//!   under a Gaussian road and white sensor noise, solved by conjugate gradients on a
//!   circular grid long enough that the convolution does not wrap onto the record
//!   (preconditioned by its circulant part). Channels and responses are compared in the
//!   diagnosis's band (from half its lower edge: a wheel off the track shifts a channel's
//!   mean, which no road explains). [`PASSES`] linear passes each re-estimate every
//!   channel's noise σ_c² (its residual's mean square, never below [`NOISE_FLOOR`] of its
//!   variance: a channel the model fits badly counts for less), every sensor's own delay
//!   against the others (within ±[`FINE_DELAY`]; their median is held at zero, since a
//!   delay common to all cannot be told from the road's own timing) and the prior's level.
//! - **The nonlinear model.** The linear estimate is then corrected by steps on the full
//!   model (unilateral contact, the quadratic wheel), at most [`OUTER`], while each lowers
//!   the weighted residual by [`STEP_GAIN`]: [`SUBSPACE`] directions, each the linear
//!   solve of what the ones before it leave, combined by the model's own responses to them
//!   (J·d ≈ r(u) − r(u + d): where wheels are off the track the linear response is not
//!   the model's), with one set of coefficients for the run or one per [`BLOCK`] seconds,
//!   whichever leaves less. The first [`SETTLE`] seconds are left out of these steps (the
//!   model starts at rest where the vehicle was driving).
//!
//! The estimate's uncertainty is the posterior's, per frequency: E(f) = 2/(f_s·C(f)), C
//! the data's information Σ_c |G_c|²·(N/M)/σ_c² plus the prior's. A band is **resolved**
//! where the data carry at least as much information as the prior (E ≤ S/2); elsewhere
//! the estimate is the prior's zero, and the band is a blind spot of the layout: the
//! wavelengths at which the stations' responses cancel, or that the channels' rate cannot
//! carry. The road's band PSD is reported as the estimate's own plus E (the posterior
//! mean alone is shrunk towards zero by E).

use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::PI;
use std::sync::Arc;

use crate::diagnose::case::Case;
use crate::diagnose::compare::shaped;
use crate::diagnose::measured::{MeasuredRun, RoadInput};
use crate::error::{Error, Result};
use frw_core::road::RoadClass;
use frw_core::scenario::Scenario;
use frw_core::spectra::{Spectrum, welch};
use frw_core::travel::Travel;
use frw_core::vehicle::STATIONS;

/// Amplitude of the one-sample road the responses are taken from (m).
pub const IMPULSE: f64 = 1e-4;

/// Below this frequency (Hz) the prior's PSD is held at its value there.
pub const PRIOR_FLOOR: f64 = 0.25;

/// Least noise of a channel, as a share of its variance (a 1 % rms noise).
pub const NOISE_FLOOR: f64 = 1e-4;

/// Most steps on the nonlinear model after the linear estimate (module doc).
pub const OUTER: usize = 16;

/// Directions of each nonlinear step's subspace.
pub const SUBSPACE: usize = 2;

/// Stretch of the run (s) with step coefficients of its own.
pub const BLOCK: f64 = 5.0;

/// Least relative fall of the weighted residual a nonlinear step must bring.
pub const STEP_GAIN: f64 = 0.01;

/// Longest stretch of a response kept (s): the vehicle's modes have died out by then.
const RESPONSE: f64 = 8.0;

/// Seconds of a simulation's start left out of the nonlinear steps (the model starts at
/// rest).
pub const SETTLE: f64 = 3.0;

/// Linear passes, each re-estimating the channels' noise and delays and the road's level.
pub const PASSES: usize = 4;

/// Largest delay of one sensor against the others that the estimate takes up (s).
pub const FINE_DELAY: f64 = 0.02;

/// Welch segment of the band PSDs (s).
const SEGMENT: f64 = 8.0;

/// Conjugate-gradient iterations per solve, and the relative residual they stop at.
const CG_ITERATIONS: usize = 200;
const CG_TOLERANCE: f64 = 1e-3;

/// ISO 8608's reference wavenumber (cycles/m).
const N0: f64 = 0.1;

/// One 1/3-octave band of an estimated road (frequencies at the run's speed).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EstimateBand {
    /// Band centre (Hz).
    pub center: f64,
    /// The wavelength at the centre, v/f (m).
    pub wavelength: f64,
    /// The road's PSD in the band, the estimate's own plus its posterior error
    /// (one-sided, m²/Hz).
    pub psd: f64,
    /// The posterior error's PSD (m²/Hz): the estimate's uncertainty.
    pub error_psd: f64,
    /// The prior's PSD at the fitted level (m²/Hz).
    pub prior_psd: f64,
    /// Whether the channels resolve the band (error PSD at most half the prior's).
    pub resolved: bool,
}

/// A road estimated from a run's channels.
#[derive(Debug, Clone, Serialize)]
pub struct RoadEstimate {
    /// The run it was estimated on.
    pub run: String,
    /// Its speed (m/s).
    pub speed: f64,
    /// The wheelbase the stations span (m): the rear station's stretch before the front
    /// one's first sample.
    pub wheelbase: f64,
    /// The run's rate (Hz).
    pub fs: f64,
    /// The road under the front station at every sample (m).
    #[serde(skip)]
    pub front: Vec<f64>,
    /// The road under the rear station at every sample (m).
    #[serde(skip)]
    pub rear: Vec<f64>,
    /// The road's level G(n0) fitted to the resolved band (m³), and its ISO 8608 class.
    pub gd_n0: f64,
    /// The class the level falls in.
    pub class: RoadClass,
    /// Each 1/3-octave band between the diagnosis's lowest and highest.
    pub bands: Vec<EstimateBand>,
    /// The posterior error's rms over the resolved bands (m).
    pub error_rms: f64,
    /// The wavelength ranges (m) in the band that the layout does not resolve, `(longest,
    /// shortest)`, longest first: where the channels carry less information about the
    /// road than the prior does (the stations' responses cancelling, or the channels'
    /// noise above the road's response).
    pub blind_spots: Vec<(f64, f64)>,
    /// Each channel's noise as the fit left it (rms, SI), by name.
    pub noise: Vec<(String, f64)>,
    /// Share of each channel's variance the estimated road leaves after the start, the
    /// mean over channels.
    pub unexplained: f64,
    /// Steps taken on the nonlinear model.
    pub steps: usize,
}

impl RoadEstimate {
    /// The estimate as a course profile (x, z) in m, spaced v/f_s: x = 0 under the rear
    /// station at the run's first sample, x = W under the front one, then the front
    /// station's road as it travelled. `frw run` takes it back as `road.profile`.
    pub fn profile(&self) -> (Vec<f64>, Vec<f64>) {
        let dx = self.speed / self.fs;
        let before = ((self.wheelbase / dx).floor() as usize).min(self.rear.len());
        let z: Vec<f64> = self.rear[..before]
            .iter()
            .chain(&self.front)
            .copied()
            .collect();
        let x0 = self.wheelbase - before as f64 * dx;
        let x = (0..z.len()).map(|k| x0 + k as f64 * dx).collect();
        (x, z)
    }

    /// The run with this estimate as its road (sampled under the front and rear
    /// stations).
    pub fn applied(&self, run: &MeasuredRun) -> MeasuredRun {
        MeasuredRun {
            road: RoadInput::Sampled {
                front: self.front.clone(),
                rear: Some(self.rear.clone()),
            },
            road_error: None,
            ..run.clone()
        }
    }
}

/// A road the diagnosis estimated for one of its runs, with the run's measured road set
/// against it where the run has one.
#[derive(Debug, Clone, Serialize)]
pub struct EstimatedRoad {
    /// The estimate.
    #[serde(flatten)]
    pub estimate: RoadEstimate,
    /// The measured road compared with it (`road = "estimate"` on a run with a road).
    pub against_measured: Option<RoadComparison>,
}

/// A measured road (a road channel or a course under the front station) set against the
/// road the vehicle's channels imply: a profilometer with an offset, a delay, a gain or
/// noise of its own shows here.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoadComparison {
    /// Mean of measured less estimated over the window (m).
    pub offset: f64,
    /// How late the measured road is against the estimate (s), from their
    /// cross-correlation in the band.
    pub delay: f64,
    /// Measured over estimated, in the band, once delayed: the least-squares gain.
    pub gain: f64,
    /// Rms of what the measured road carries beyond gain × the estimate, in the band (m).
    pub extra_noise: f64,
    /// That rms as a share of the measured road's in the band.
    pub extra_share: f64,
    /// What it says about the measured road, when something is off (a data-quality note).
    pub finding: Option<String>,
}

/// Least gain error that [`compare_roads`] reports as a finding.
pub const GAIN_FINDING: f64 = 0.1;
/// Least delay (s) that [`compare_roads`] reports as a finding.
pub const DELAY_FINDING: f64 = 0.01;
/// Least share of extra noise that [`compare_roads`] reports as a finding.
pub const EXTRA_FINDING: f64 = 0.3;

/// `measured` (the run's road under the front station, m) against `estimated`, both at
/// `fs` (Hz), over samples `window`, in `band` (Hz).
pub fn compare_roads(
    measured: &[f64],
    estimated: &[f64],
    fs: f64,
    band: (f64, f64),
    window: std::ops::Range<usize>,
) -> RoadComparison {
    let w = window;
    let len = w.len() as f64;
    let offset = w.clone().map(|k| measured[k] - estimated[k]).sum::<f64>() / len;
    let m = shaped(measured, 0.0, fs, Some(band));
    let e = shaped(estimated, 0.0, fs, Some(band));
    // the delay: the cross-correlation's peak within ±0.25 s
    let reach = ((0.25 * fs) as usize).min(w.len() / 4);
    let delay = peak_delay(&m, &e, fs, reach, w.clone());
    let e = shaped(&e, delay, fs, None);
    let (me, ee, mm) = w.clone().fold((0.0, 0.0, 0.0), |(a, b, c), k| {
        (a + m[k] * e[k], b + e[k] * e[k], c + m[k] * m[k])
    });
    let gain = me / ee.max(f64::MIN_POSITIVE);
    let extra = (w.clone().map(|k| (m[k] - gain * e[k]).powi(2)).sum::<f64>() / len).sqrt();
    let extra_share = extra / (mm / len).sqrt().max(f64::MIN_POSITIVE);
    let mut notes = Vec::new();
    if (gain - 1.0).abs() > GAIN_FINDING {
        notes.push(format!(
            "reads {:.0} % of the road the vehicle felt",
            100.0 * gain
        ));
    }
    if delay.abs() > DELAY_FINDING {
        notes.push(format!("lags it by {:.0} ms", 1e3 * delay));
    }
    if extra_share > EXTRA_FINDING {
        notes.push(format!(
            "carries {:.2} mm rms ({:.0} % of its own) that the vehicle did not feel",
            1e3 * extra,
            100.0 * extra_share
        ));
    }
    RoadComparison {
        offset,
        delay,
        gain,
        extra_noise: extra,
        extra_share,
        finding: (!notes.is_empty()).then(|| format!("the measured road {}", notes.join(", "))),
    }
}

/// The circular grid the solve works on: M points at the run's rate, samples 0..N the
/// run's, M−P..M the stretch before its first sample.
struct Grid {
    n: usize,
    m: usize,
    fs: f64,
    forward: Arc<dyn realfft::RealToComplex<f64>>,
    inverse: Arc<dyn realfft::ComplexToReal<f64>>,
}

impl Grid {
    fn new(n: usize, extra: usize, fs: f64) -> Grid {
        let m = (n + extra).next_power_of_two();
        let mut planner = realfft::RealFftPlanner::<f64>::new();
        Grid {
            n,
            m,
            fs,
            forward: planner.plan_fft_forward(m),
            inverse: planner.plan_fft_inverse(m),
        }
    }

    fn spectrum(&self, x: &[f64]) -> Vec<Complex64> {
        let mut input = x.to_vec();
        let mut out = self.forward.make_output_vec();
        self.forward
            .process(&mut input, &mut out)
            .expect("lengths match the plan");
        out
    }

    /// The inverse of [`Grid::spectrum`] (normalised).
    fn signal(&self, mut spec: Vec<Complex64>) -> Vec<f64> {
        // a real signal's DC and Nyquist bins are real
        spec[0].im = 0.0;
        let last = spec.len() - 1;
        spec[last].im = 0.0;
        let mut out = self.inverse.make_output_vec();
        self.inverse
            .process(&mut spec, &mut out)
            .expect("lengths match the plan");
        let s = 1.0 / self.m as f64;
        out.iter_mut().for_each(|v| *v *= s);
        out
    }

    fn freq(&self, b: usize) -> f64 {
        b as f64 * self.fs / self.m as f64
    }
}

/// The linear problem: responses, noise, prior.
struct Problem<'a> {
    grid: &'a Grid,
    /// Each channel's response spectrum G_c.
    g: Vec<Vec<Complex64>>,
    /// Each channel's noise variance σ_c².
    sigma2: Vec<f64>,
    /// The prior's eigenvalue per bin, λ_b = f_s·S(f_b)/2.
    lambda: Vec<f64>,
}

impl Problem<'_> {
    /// A·u = Σ_c g_cᵀ P g_c u/σ_c² + Σ⁻¹u.
    fn apply(&self, u: &[f64]) -> Vec<f64> {
        let grid = self.grid;
        let us = grid.spectrum(u);
        let mut acc: Vec<Complex64> = us.iter().zip(&self.lambda).map(|(x, l)| x / l).collect();
        for (g, s2) in self.g.iter().zip(&self.sigma2) {
            let pred: Vec<Complex64> = us.iter().zip(g).map(|(a, b)| a * b).collect();
            let mut y = grid.signal(pred);
            y[grid.n..].iter_mut().for_each(|v| *v = 0.0);
            let ys = grid.spectrum(&y);
            for ((a, yb), gb) in acc.iter_mut().zip(&ys).zip(g) {
                *a += yb * gb.conj() / s2;
            }
        }
        grid.signal(acc)
    }

    /// Σ_c g_cᵀ P r_c/σ_c², the right-hand side for residuals `r` (one per channel,
    /// N samples each).
    fn project(&self, r: &[Vec<f64>]) -> Vec<f64> {
        let grid = self.grid;
        let mut acc = vec![Complex64::new(0.0, 0.0); grid.m / 2 + 1];
        for ((rc, g), s2) in r.iter().zip(&self.g).zip(&self.sigma2) {
            let mut y = vec![0.0; grid.m];
            y[..grid.n].copy_from_slice(rc);
            let ys = grid.spectrum(&y);
            for ((a, yb), gb) in acc.iter_mut().zip(&ys).zip(g) {
                *a += yb * gb.conj() / s2;
            }
        }
        grid.signal(acc)
    }

    /// The data's information per bin, Σ_c |G_c|²·(N/M)/σ_c².
    fn information(&self) -> Vec<f64> {
        let share = self.grid.n as f64 / self.grid.m as f64;
        (0..self.lambda.len())
            .map(|b| {
                self.g
                    .iter()
                    .zip(&self.sigma2)
                    .map(|(g, s2)| g[b].norm_sqr() * share / s2)
                    .sum()
            })
            .collect()
    }

    /// The data's information per bin under coloured noise, Σ_c |G_c|²·(N/M)/(N_c(f)·f_s/2),
    /// N_c each channel's one-sided noise PSD (m²/Hz, a function of frequency).
    fn information_coloured(&self, noise: &[Vec<(f64, f64)>]) -> Vec<f64> {
        let share = self.grid.n as f64 / self.grid.m as f64;
        let half = 0.5 * self.grid.fs;
        (0..self.lambda.len())
            .map(|b| {
                let f = self.grid.freq(b);
                self.g
                    .iter()
                    .zip(noise)
                    .map(|(g, nc)| g[b].norm_sqr() * share / (at(nc, f) * half))
                    .sum()
            })
            .collect()
    }

    /// Solves C·x = b for A's circulant part C (A without the record's ends): A's solve
    /// away from the ends, in one division per bin.
    fn circulant_solve(&self, b: &[f64], info: &[f64]) -> Vec<f64> {
        let s = self.grid.spectrum(b);
        self.grid.signal(
            s.iter()
                .enumerate()
                .map(|(k, v)| v / (info[k] + 1.0 / self.lambda[k]))
                .collect(),
        )
    }

    /// Solves A·x = b by conjugate gradients, preconditioned by A's circulant part.
    fn solve(&self, b: &[f64]) -> Vec<f64> {
        let info = self.information();
        let precondition = |r: &[f64]| -> Vec<f64> { self.circulant_solve(r, &info) };
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let mut x = vec![0.0; b.len()];
        let mut r = b.to_vec();
        let mut z = precondition(&r);
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        let b_norm = dot(b, b).sqrt().max(f64::MIN_POSITIVE);
        for _ in 0..CG_ITERATIONS {
            if dot(&r, &r).sqrt() <= CG_TOLERANCE * b_norm {
                break;
            }
            let ap = self.apply(&p);
            let alpha = rz / dot(&p, &ap);
            if !alpha.is_finite() {
                break;
            }
            x.iter_mut().zip(&p).for_each(|(xi, pi)| *xi += alpha * pi);
            r.iter_mut().zip(&ap).for_each(|(ri, ai)| *ri -= alpha * ai);
            z = precondition(&r);
            let rz_new = dot(&r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            p.iter_mut()
                .zip(&z)
                .for_each(|(pi, zi)| *pi = zi + beta * *pi);
        }
        x
    }
}

/// The one-sided temporal PSD of an ISO 8608 road of level `gd_n0` (m³) at speed `v`,
/// at `f` (Hz), held below [`PRIOR_FLOOR`].
fn prior_psd(gd_n0: f64, v: f64, f: f64) -> f64 {
    let n = f.max(PRIOR_FLOOR) / v;
    gd_n0 * (n / N0).powi(-2) / v
}

/// What `sc` makes each of `case`'s sensors read when driven over `road` (the road of
/// `case`'s run, under the front and rear stations, m), each less its mean.
fn responses(case: &Case, sc: &Scenario, front: Vec<f64>, rear: Vec<f64>) -> Result<Vec<Vec<f64>>> {
    let run = MeasuredRun {
        road: RoadInput::Sampled {
            front,
            rear: Some(rear),
        },
        road_error: None,
        ..(*case.run).clone()
    };
    let (profile, _) = run.profile(&sc.vehicle.stations)?;
    let sim = case.simulate_on(sc, profile)?;
    Ok(run
        .sensors
        .iter()
        .map(|s| centred(&s.si_over(&sim, &run.travel)))
        .collect())
}

fn centred(x: &[f64]) -> Vec<f64> {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    x.iter().map(|v| v - m).collect()
}

/// Estimates the road under `run` from its channels with the model `sc` (its
/// parameters held), at the run's rate. `band` (Hz) is the diagnosis's, for the report.
pub fn estimate(
    run: &MeasuredRun,
    sc: &Scenario,
    dt_max: f64,
    band: (f64, f64),
) -> Result<RoadEstimate> {
    let Travel::Constant(v) = run.travel else {
        return Err(Error::MeasuredData {
            run: run.label.clone(),
            reason: "the road can be estimated only on a run at constant speed".into(),
            hint: "give the road (a road channel or a course profile), or a run at one speed"
                .into(),
        });
    };
    let fs = run.fs;
    let n = run.len;
    let stations = sc.vehicle.stations;
    let lag = (stations[0] - stations[STATIONS - 1]) * fs / v;
    let pre = lag.ceil() as usize + 4;
    let keep = ((RESPONSE * fs) as usize).min(n.saturating_sub(pre + 1));
    if keep < (2.0 * fs) as usize {
        return Err(Error::MeasuredData {
            run: run.label.clone(),
            reason: format!(
                "{:.1} s is too short to estimate the road from",
                run.duration()
            ),
            hint: "give a run of at least 10 s".into(),
        });
    }
    let grid = Grid::new(n, keep + pre, fs);
    // the channels are compared in the band (from half its lower edge: a wheel off the
    // track shifts a channel's mean, which no road explains), as the diagnosis compares
    // them
    let (bottom, top) = (0.5 * band.0, band.1);
    let m = grid.m;
    // each channel's response to one road sample at `pre`, placed at lag 0 of the grid
    // (its precursor, from a zero-phase filter, at the grid's end)
    let flat = vec![0.0; n];
    let mut bump = flat.clone();
    bump[pre] = IMPULSE;
    let on_flat = Arc::new(MeasuredRun {
        road: RoadInput::Sampled {
            front: flat.clone(),
            rear: Some(flat.clone()),
        },
        road_error: None,
        ..run.clone()
    });
    let case = Case::new(on_flat, &stations, 0..n, dt_max, band)?;
    let base = responses(&case, sc, flat.clone(), flat.clone())?;
    let hit = responses(&case, sc, bump, flat.clone())?;
    let g0: Vec<Vec<Complex64>> = base
        .iter()
        .zip(&hit)
        .map(|(b, h)| {
            let mut resp = vec![0.0; m];
            for k in 0..pre + keep {
                // a raised-cosine taper over the last second of the kept stretch
                let from_end = (pre + keep - k) as f64 / fs;
                let taper = if from_end < 1.0 {
                    (0.5 * PI * from_end).sin().powi(2)
                } else {
                    1.0
                };
                let d = (h[k] - b[k]) / IMPULSE * taper;
                resp[(k + m - pre) % m] += d;
            }
            let mut g = grid.spectrum(&resp);
            for (b, x) in g.iter_mut().enumerate() {
                if grid.freq(b) > top || grid.freq(b) < bottom {
                    *x = Complex64::new(0.0, 0.0);
                }
            }
            g
        })
        .collect();
    let measured: Vec<Vec<f64>> = run
        .channels
        .iter()
        .map(|(_, c)| shaped(&centred(c), 0.0, fs, Some((bottom, top))))
        .collect();
    let variance: Vec<f64> = measured
        .iter()
        .map(|c| c.iter().map(|x| x * x).sum::<f64>() / n as f64)
        .collect();
    let mut gd_n0 = RoadClass::D.gd_n0();
    let lambda_of = |gd: f64| -> Vec<f64> {
        (0..m / 2 + 1)
            .map(|b| 0.5 * fs * prior_psd(gd, v, grid.freq(b)))
            .collect()
    };
    let mut problem = Problem {
        grid: &grid,
        g: g0.clone(),
        sigma2: variance.iter().map(|s| 0.03f64.powi(2) * s).collect(),
        lambda: lambda_of(gd_n0),
    };
    // the linear estimate: three passes, each re-estimating the noise and the level
    let predict = |p: &Problem, u: &[f64]| -> Vec<Vec<f64>> {
        let us = grid.spectrum(u);
        p.g.iter()
            .map(|g| {
                let s: Vec<Complex64> = us.iter().zip(g).map(|(a, b)| a * b).collect();
                grid.signal(s)[..n].to_vec()
            })
            .collect()
    };
    let mut u = vec![0.0; m];
    let mut delays = vec![0.0; measured.len()];
    for _ in 0..PASSES {
        u = problem.solve(&problem.project(&measured));
        let pred = predict(&problem, &u);
        problem.sigma2 = residual_power(&measured, &pred, &variance);
        gd_n0 = fitted_level(&problem, &u, v).unwrap_or(gd_n0);
        problem.lambda = lambda_of(gd_n0);
        // each sensor's own delay against the others' (their median held at zero: a
        // delay common to all is the road's, and cannot be told from it)
        let more: Vec<f64> = measured
            .iter()
            .zip(&pred)
            .map(|(y, p)| peak_delay(y, p, fs, (FINE_DELAY * fs).ceil() as usize, 0..n))
            .collect();
        delays.iter_mut().zip(&more).for_each(|(d, e)| *d += e);
        let mut sorted = delays.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        delays.iter_mut().for_each(|d| *d -= median);
        problem.g = g0
            .iter()
            .zip(&delays)
            .map(|(g, d)| {
                g.iter()
                    .enumerate()
                    .map(|(b, x)| x * Complex64::from_polar(1.0, -2.0 * PI * grid.freq(b) * d))
                    .collect()
            })
            .collect();
    }
    // Gauss–Newton on the nonlinear model
    let sampled = |u: &[f64]| -> (Vec<f64>, Vec<f64>) {
        let front = u[..n].to_vec();
        let at = |x: f64| -> f64 {
            // x in samples from the front's first, negative before it
            let i = x.floor();
            let f = x - i;
            let get = |j: i64| u[j.rem_euclid(m as i64) as usize];
            (1.0 - f) * get(i as i64) + f * get(i as i64 + 1)
        };
        let rear = (0..n).map(|k| at(k as f64 - lag)).collect();
        (front, rear)
    };
    // the model starts at rest where the vehicle was driving: its first seconds are
    // left out of the nonlinear steps' residual
    let settle = ((SETTLE * fs) as usize).max(pre).min(n / 2);
    let misfit = |r: &[Vec<f64>], s2: &[f64]| -> f64 {
        r.iter()
            .zip(s2)
            .map(|(c, s)| c[settle..].iter().map(|x| x * x).sum::<f64>() / s)
            .sum()
    };
    let nonlinear_residual = |u: &[f64]| -> Result<Vec<Vec<f64>>> {
        let (front, rear) = sampled(u);
        let sim = responses(&case, sc, front, rear)?;
        Ok(measured
            .iter()
            .zip(&sim)
            .zip(&base)
            .zip(&delays)
            .map(|(((y, s), b), d)| {
                let s: Vec<f64> = s.iter().zip(b).map(|(s, b)| s - b).collect();
                let s = shaped(&s, *d, fs, Some((bottom, top)));
                y.iter().zip(&s).map(|(y, s)| y - s).collect()
            })
            .collect())
    };
    let mut r = nonlinear_residual(&u)?;
    let mut best = misfit(&r, &problem.sigma2);
    let mut steps = 0;
    let zero_start = |x: &[Vec<f64>]| -> Vec<Vec<f64>> {
        x.iter()
            .map(|c| {
                let mut c = c.clone();
                c[..settle].iter_mut().for_each(|v| *v = 0.0);
                c
            })
            .collect()
    };
    for _ in 0..OUTER {
        // a step in the span of SUBSPACE directions, each the linear solve of what the
        // directions before it leave: the step's coefficients from the model's own
        // responses to the directions, J·d ≈ r(u) − r(u + d) (where wheels are off the
        // track, the linear response the directions come from is not the model's)
        let settled = zero_start(&r);
        let prior = {
            let us = grid.spectrum(&u);
            grid.signal(us.iter().zip(&problem.lambda).map(|(a, l)| a / l).collect())
        };
        let mut target = settled.clone();
        let info = problem.information();
        let mut dirs: Vec<Vec<f64>> = Vec::new();
        let mut jds: Vec<Vec<Vec<f64>>> = Vec::new();
        let mut first: Option<(Vec<f64>, Vec<Vec<f64>>, f64)> = None;
        let mut coef = Vec::new();
        for j in 0..SUBSPACE {
            let mut rhs = problem.project(&target);
            if j == 0 {
                rhs.iter_mut().zip(&prior).for_each(|(a, p)| *a -= p);
            }
            let d = problem.circulant_solve(&rhs, &info);
            let next: Vec<f64> = u.iter().zip(&d).map(|(a, b)| a + b).collect();
            let r_d = nonlinear_residual(&next)?;
            let jd: Vec<Vec<f64>> = zero_start(
                &r.iter()
                    .zip(&r_d)
                    .map(|(a, b)| a.iter().zip(b).map(|(x, y)| x - y).collect())
                    .collect::<Vec<Vec<f64>>>(),
            );
            if j == 0 {
                let cost = misfit(&r_d, &problem.sigma2);
                first = Some((next, r_d, cost));
            }
            dirs.push(d);
            jds.push(jd);
            coef = subspace_fit(&jds, &settled, &problem.sigma2);
            target = settled
                .iter()
                .enumerate()
                .map(|(ch, c)| {
                    c.iter()
                        .enumerate()
                        .map(|(k, v)| {
                            v - coef
                                .iter()
                                .zip(&jds)
                                .map(|(a, jd)| a * jd[ch][k])
                                .sum::<f64>()
                        })
                        .collect()
                })
                .collect();
        }
        let mut pick = first.expect("one direction at least");
        let mut combine = |coef_at: &dyn Fn(usize, usize) -> f64| -> Result<()> {
            let next: Vec<f64> = (0..m)
                .map(|k| {
                    // the grid's samples beyond the run are the stretch before its start
                    let t = if k < n { k } else { 0 };
                    u[k] + (0..dirs.len())
                        .map(|j| coef_at(j, t) * dirs[j][k])
                        .sum::<f64>()
                })
                .collect();
            if next.iter().all(|v| v.is_finite()) {
                let r_next = nonlinear_residual(&next)?;
                let cost = misfit(&r_next, &problem.sigma2);
                if cost < pick.2 {
                    pick = (next, r_next, cost);
                }
            }
            Ok(())
        };
        combine(&|j, _| coef[j])?;
        // and with coefficients of their own in each stretch of BLOCK seconds, linear
        // between the stretches' centres: a road the linear solve gets wrong in one
        // stretch (a wheel off the track there for long) is mended there alone
        let block = ((BLOCK * fs) as usize).max(1);
        let count = (n - settle).div_ceil(block);
        if count > 1 {
            let local: Vec<Vec<f64>> = (0..count)
                .map(|b| {
                    let span = settle + b * block..(settle + (b + 1) * block).min(n);
                    let cut = |x: &[Vec<f64>]| -> Vec<Vec<f64>> {
                        x.iter()
                            .map(|c| {
                                let mut c = c.clone();
                                for (k, v) in c.iter_mut().enumerate() {
                                    if !span.contains(&k) {
                                        *v = 0.0;
                                    }
                                }
                                c
                            })
                            .collect()
                    };
                    let jb: Vec<Vec<Vec<f64>>> = jds.iter().map(|jd| cut(jd)).collect();
                    subspace_fit(&jb, &cut(&settled), &problem.sigma2)
                })
                .collect();
            if local.iter().flatten().all(|c| c.is_finite()) {
                let centre = |b: usize| settle as f64 + (b as f64 + 0.5) * block as f64;
                combine(&|j, t| {
                    let x = (t as f64 - centre(0)) / block as f64;
                    if x <= 0.0 {
                        return local[0][j];
                    }
                    let b = x.floor() as usize;
                    if b + 1 >= count {
                        return local[count - 1][j];
                    }
                    let f = x - b as f64;
                    (1.0 - f) * local[b][j] + f * local[b + 1][j]
                })?;
            }
        }
        if pick.2 < best * (1.0 - STEP_GAIN) {
            (u, r, steps) = (pick.0, pick.1, steps + 1);
            // the channels reweighted by what the step left
            let left: Vec<Vec<f64>> = r.iter().map(|c| c[settle..].to_vec()).collect();
            let zero: Vec<Vec<f64>> = left.iter().map(|c| vec![0.0; c.len()]).collect();
            problem.sigma2 = residual_power(&left, &zero, &variance);
            best = misfit(&r, &problem.sigma2);
            continue;
        }
        break;
    }
    // what the estimate leaves, after the start: each channel's noise, as a level and
    // as a spectrum (the uncertainty's)
    let left: Vec<Vec<f64>> = r.iter().map(|c| c[settle..].to_vec()).collect();
    let zero: Vec<Vec<f64>> = left.iter().map(|c| vec![0.0; c.len()]).collect();
    problem.sigma2 = residual_power(&left, &zero, &variance);
    let segment = ((SEGMENT * fs) as usize).min(n - settle);
    let noise_psd = left
        .iter()
        .zip(&variance)
        .map(|(c, var)| {
            let w = welch(c, fs, segment)?;
            Ok(smoothed(&w, 2.0 * NOISE_FLOOR * var / fs))
        })
        .collect::<Result<Vec<_>>>()?;
    let info = problem.information_coloured(&noise_psd);
    let unexplained = {
        let e: f64 = left
            .iter()
            .zip(&variance)
            .map(|(c, v)| c.iter().map(|x| x * x).sum::<f64>() / (c.len() as f64 * v))
            .sum();
        e / left.len() as f64
    };
    let (front, rear) = sampled(&u);
    let own = welch(&front, fs, ((SEGMENT * fs) as usize).min(n))?;
    let bands = bands_of(&grid, &own, &info, gd_n0, v, band);
    let blind_spots = blind(&grid, &info, gd_n0, v, band);
    let error_rms = bands
        .iter()
        .filter(|b| b.resolved)
        .map(|b| b.error_psd * b.center * (2f64.powf(1.0 / 6.0) - 2f64.powf(-1.0 / 6.0)))
        .sum::<f64>()
        .sqrt();
    let class = RoadClass::ALL
        .iter()
        .copied()
        .min_by(|a, b| {
            let d = |c: RoadClass| (c.gd_n0() / gd_n0).ln().abs();
            d(*a).total_cmp(&d(*b))
        })
        .expect("classes");
    Ok(RoadEstimate {
        run: run.label.clone(),
        speed: v,
        wheelbase: stations[0] - stations[STATIONS - 1],
        fs,
        front,
        rear,
        gd_n0,
        class,
        bands,
        error_rms,
        blind_spots,
        noise: run
            .channels
            .iter()
            .zip(&problem.sigma2)
            .map(|((name, _), s2)| (name.clone(), s2.sqrt()))
            .collect(),
        unexplained,
        steps,
    })
}

/// A Welch spectrum averaged over ±1/6 octave about each of its bins, never below
/// `floor`: `(f, psd)` pairs, rising in f.
fn smoothed(w: &Spectrum, floor: f64) -> Vec<(f64, f64)> {
    let k = 2f64.powf(1.0 / 6.0);
    w.f.iter()
        .map(|&f| {
            let (mut s, mut c) = (0.0, 0usize);
            for (g, p) in w.f.iter().zip(&w.p) {
                if *g >= f / k && *g <= f * k {
                    s += p;
                    c += 1;
                }
            }
            (f, (s / c.max(1) as f64).max(floor))
        })
        .collect()
}

/// The value of `(f, psd)` pairs at `f`: the nearest pair's.
fn at(pairs: &[(f64, f64)], f: f64) -> f64 {
    let k = pairs.partition_point(|p| p.0 < f).min(pairs.len() - 1);
    let k = if k > 0 && (pairs[k].0 - f).abs() > (f - pairs[k - 1].0).abs() {
        k - 1
    } else {
        k
    };
    pairs[k].1
}

/// The coefficients c minimising Σ_ch ‖r_ch − Σ_j c_j·jd_j,ch‖²/σ²_ch: the step in a
/// subspace of directions whose responses are `jds`.
fn subspace_fit(jds: &[Vec<Vec<f64>>], r: &[Vec<f64>], sigma2: &[f64]) -> Vec<f64> {
    let k = jds.len();
    let mut a = nalgebra::DMatrix::<f64>::zeros(k, k);
    let mut b = nalgebra::DVector::<f64>::zeros(k);
    for (ch, s2) in sigma2.iter().enumerate() {
        for i in 0..k {
            b[i] += jds[i][ch]
                .iter()
                .zip(&r[ch])
                .map(|(x, y)| x * y)
                .sum::<f64>()
                / s2;
            for j in 0..=i {
                let v = jds[i][ch]
                    .iter()
                    .zip(&jds[j][ch])
                    .map(|(x, y)| x * y)
                    .sum::<f64>()
                    / s2;
                a[(i, j)] += v;
                if i != j {
                    a[(j, i)] += v;
                }
            }
        }
    }
    let ridge = 1e-9 * a.trace().max(f64::MIN_POSITIVE);
    for i in 0..k {
        a[(i, i)] += ridge;
    }
    a.cholesky().map_or_else(
        || vec![f64::NAN; k],
        |c| c.solve(&b).iter().copied().collect(),
    )
}

/// The delay (s) of `y` behind `p` (both at `fs` Hz) within ±`reach` samples, summed
/// over samples `over` (kept `reach` inside `p`'s ends): their cross-correlation's peak,
/// refined by a parabola through it and its neighbours.
fn peak_delay(y: &[f64], p: &[f64], fs: f64, reach: usize, over: std::ops::Range<usize>) -> f64 {
    let over = over.start.max(reach)..over.end.min(p.len().saturating_sub(reach));
    let corr = |lag: i64| -> f64 {
        over.clone()
            .map(|k| y[k] * p[(k as i64 - lag) as usize])
            .sum()
    };
    let r = reach as i64;
    let cs: Vec<f64> = (-r..=r).map(corr).collect();
    let (i, _) = cs
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .expect("lags");
    let frac = if i > 0 && i + 1 < cs.len() {
        let (a, b, c) = (cs[i - 1], cs[i], cs[i + 1]);
        let d = a - 2.0 * b + c;
        if d < 0.0 { 0.5 * (a - c) / d } else { 0.0 }
    } else {
        0.0
    };
    ((i as i64 - r) as f64 + frac) / fs
}

/// Each channel's residual mean square `measured − predicted`, floored at
/// [`NOISE_FLOOR`] of its `variance`.
fn residual_power(measured: &[Vec<f64>], predicted: &[Vec<f64>], variance: &[f64]) -> Vec<f64> {
    measured
        .iter()
        .zip(predicted)
        .zip(variance)
        .map(|((y, p), var)| {
            let e = y.iter().zip(p).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / y.len() as f64;
            e.max(NOISE_FLOOR * var)
        })
        .collect()
}

/// The prior's level G(n0) (m³) that the estimate `u` shows where the data resolve it:
/// the mean over those bins of (|U_b|²/N + the posterior variance)/(f_s·S₁(f_b)/2), S₁
/// at unit level. `None` when no bin is resolved.
fn fitted_level(p: &Problem, u: &[f64], v: f64) -> Option<f64> {
    let grid = p.grid;
    let us = grid.spectrum(u);
    let info = p.information();
    let (mut sum, mut count) = (0.0, 0usize);
    for b in 1..us.len() {
        let f = grid.freq(b);
        if f < PRIOR_FLOOR || info[b] * p.lambda[b] < 1.0 {
            continue;
        }
        let unit = 0.5 * grid.fs * prior_psd(1.0, v, f);
        let post = 1.0 / (info[b] + 1.0 / p.lambda[b]);
        sum += (us[b].norm_sqr() / grid.n as f64 + post) / unit;
        count += 1;
    }
    (count > 0).then(|| sum / count as f64)
}

/// The wavelength ranges (m, `(longest, shortest)`) of the bins in `band` (Hz) where the
/// data's information `info` falls below the prior's, neighbours a bin apart merged.
fn blind(grid: &Grid, info: &[f64], gd_n0: f64, v: f64, band: (f64, f64)) -> Vec<(f64, f64)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    for b in 1..info.len() {
        let f = grid.freq(b);
        if f < band.0 || f > band.1 {
            continue;
        }
        let lambda = 0.5 * grid.fs * prior_psd(gd_n0, v, f);
        if info[b] * lambda >= 1.0 {
            continue;
        }
        match out.last_mut() {
            Some(last) if b <= last.1 + 2 => last.1 = b,
            _ => out.push((b, b)),
        }
    }
    out.into_iter()
        .map(|(a, b)| (v / grid.freq(a), v / grid.freq(b)))
        .collect()
}

/// The estimate's 1/3-octave bands over `band` (Hz).
fn bands_of(
    grid: &Grid,
    own: &Spectrum,
    info: &[f64],
    gd_n0: f64,
    v: f64,
    band: (f64, f64),
) -> Vec<EstimateBand> {
    let mut out = Vec::new();
    let mut k = (10.0 * band.0.log10()).floor() as i32;
    loop {
        let center = 10f64.powf(k as f64 / 10.0);
        k += 1;
        if center < band.0 / 1.2 {
            continue;
        }
        if center > band.1 * 1.2 {
            break;
        }
        let (lo, hi) = (center * 10f64.powf(-0.05), center * 10f64.powf(0.05));
        let bins: Vec<usize> = (1..info.len())
            .filter(|&b| (lo..hi).contains(&grid.freq(b)))
            .collect();
        let welch_bins: Vec<f64> = own
            .f
            .iter()
            .zip(&own.p)
            .filter(|(f, _)| (lo..hi).contains(*f))
            .map(|(_, p)| *p)
            .collect();
        if bins.is_empty() || welch_bins.is_empty() {
            continue;
        }
        // the posterior's one-sided PSD per bin, 2/(f_s·C)
        let count = bins.len() as f64;
        let own = welch_bins.iter().sum::<f64>() / welch_bins.len() as f64;
        let error = bins
            .iter()
            .map(|&b| {
                let lambda = 0.5 * grid.fs * prior_psd(gd_n0, v, grid.freq(b));
                2.0 / (grid.fs * (info[b] + 1.0 / lambda))
            })
            .sum::<f64>()
            / count;
        let prior = bins
            .iter()
            .map(|&b| prior_psd(gd_n0, v, grid.freq(b)))
            .sum::<f64>()
            / count;
        out.push(EstimateBand {
            center: frw_core::spectra::nominal_center(center),
            wavelength: v / center,
            psd: own + error,
            error_psd: error,
            prior_psd: prior,
            resolved: error <= 0.5 * prior,
        });
    }
    out
}

#[cfg(test)]
mod tests;
