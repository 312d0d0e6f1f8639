//! Residual tests: before the diagnosis may say that a model fits a channel, what the
//! model leaves on it must look like sensor noise, whatever its coherence with the
//! prediction (a response not linear in the road, or not driven by the measured road at
//! all, is incoherent with every road-driven prediction and would otherwise pass as
//! noise). In the spirit of the whiteness and independence tests of system
//! identification, made for a simulated nonlinear vehicle, each channel's held-out
//! residual `r = m − p` (measured less predicted, in the analysed band, over the scored
//! window) is put to three tests:
//!
//! - **Spectral lines.** Welch PSD of r (Hann, 50 % overlap, about 8 s segments) against
//!   its local background, the running median over ±1 Hz of in-band bins (the peak's own
//!   ±2 bins left out) corrected to a mean for ν ≈ 2K/1.056 degrees of freedom of K
//!   segments. A bin is a line when it exceeds the χ²_ν/ν quantile at
//!   [`LINE_ALPHA`]/(bins tested) (Wilson–Hilferty), a family-wise false-alarm rate over
//!   the band, and the line carries at least [`LINE_SHARE`] of the residual's variance.
//!   Its frequency on the fit run, where the fit run shows it too, says whether it is an
//!   order of the distance travelled (f/v the same: a spatial period v/f, as track
//!   shoes, sprocket teeth and wheel out-of-roundness give) or a fixed frequency.
//! - **Dependence on state.** The residual's conditional mean and variance over
//!   [`BINS`] quantile bins of each of the model's states (each station's deflection, its
//!   rate, the wheel's rubber compression rate) and of the channel's own predicted level:
//!   the correlation ratio η² (the share of the variance that the bin means carry) of
//!   r less its least-squares line in the state, and of that remainder's square. What is
//!   linear in a state is the recalibration's to fix, and a linear filter of the states
//!   leaves a conditional mean linear in them and a constant conditional variance: the
//!   test is for a departure from that. Its null spread is measured, not assumed: [`SURROGATES`] circular shifts of r
//!   against the states keep both autocorrelations and break any dependence. A
//!   dependence is found when η² is at least [`ETA_MIN`] and [`STATE_Z`] null standard
//!   deviations above the shifts' mean. Hysteresis shows on the sign of a rate, clipping
//!   and stops on the level.
//! - **Nonstationarity.** The residual's mean square in [`SEGMENTS`] equal stretches of
//!   the window. For a stationary Gaussian residual with autocorrelation ρ each
//!   stretch's log mean square has variance about CV² = (2/n)·Σ_τ(1 − |τ|/n)ρ(τ)², so
//!   `(K − 1)·var(ln e)/CV²` is about χ²_{K−1}; a drift is found above its quantile at
//!   [`DRIFT_ALPHA`] when the loudest stretch is also at least [`DRIFT_RATIO`] times the
//!   median one.
//!
//! What a test finds counts when it also carries at least [`STRUCTURE_MIN`] of the
//! channel's variance: a structure that is significant and tiny is reported, not
//! called a gap.
//!
//! Every threshold's false-alarm rate is measured on null cases (twins and independent
//! NumPy truths at 1–6 % coloured noise, 100 Hz – 2 kHz) by `benches/independent.py
//! --nulls` and written to `docs/benchmarks.md`.
//!
//! The channel's **noise floor** is then one that does not come from the model judged:
//! the sensor noise given in the measurement description where there is one
//! ([`FloorSource::Description`]); otherwise the part of the measured channel incoherent
//! with the prediction less what these tests found structured in the residual
//! ([`FloorSource::Residual`]), which leaves the residual's broadband, noise-like level.

use serde::Serialize;

use crate::channels::Channels;
use crate::diagnose::compare::{Case, Comparison};
use crate::spectra::welch;
use crate::vehicle::STATIONS;

/// Family-wise false-alarm rate of the line test over the bins of one channel's band.
pub const LINE_ALPHA: f64 = 1e-3;
/// Least share of the residual's variance a line must carry.
pub const LINE_SHARE: f64 = 0.05;
/// Quantile bins of the state test.
pub const BINS: usize = 8;
/// Circular shifts that measure the state test's null spread.
pub const SURROGATES: usize = 24;
/// Least correlation ratio (share of the residual's variance) a state dependence must
/// carry.
pub const ETA_MIN: f64 = 0.05;
/// Null standard deviations above the shifts' mean a state dependence must stand.
pub const STATE_Z: f64 = 8.0;
/// Stretches of the nonstationarity test.
pub const SEGMENTS: usize = 8;
/// False-alarm rate of the nonstationarity test, per channel.
pub const DRIFT_ALPHA: f64 = 1e-4;
/// Least ratio of the loudest stretch's mean square over the median stretch's.
pub const DRIFT_RATIO: f64 = 5.0;

/// Least power (a share of the channel's variance, NMSE units: NRMSE 1.7 %) that what a
/// test finds must carry for it to count: a significant structure below it is reported
/// and does not make a channel unfit.
pub const STRUCTURE_MIN: f64 = 3e-4;

/// Where a channel's noise floor comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FloorSource {
    /// The sensor noise given in the measurement description (`noise` or
    /// `noise_density`).
    Description,
    /// The residual's noise-like part: the measured channel's part incoherent with the
    /// prediction, less the structure the residual tests found.
    Residual,
}

/// A narrowband line in a residual.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Line {
    /// Frequency on the held-out run (Hz).
    pub frequency: f64,
    /// Its PSD over the local background.
    pub ratio: f64,
    /// Share of the residual's variance it carries.
    pub share: f64,
    /// The same line's frequency on the fit run (Hz), where the fit run's residual has it.
    pub fit_frequency: Option<f64>,
    /// `order` (f/v the same on both runs: an order of the distance travelled),
    /// `fixed` (the same frequency at both speeds), or `unknown` (one run only, or the
    /// runs' speeds too close to tell).
    pub scaling: String,
    /// Spatial period v/f (m) at the held-out run's mean speed.
    pub spatial_period: f64,
}

/// A residual whose conditional mean or variance depends on a state.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StateDependence {
    /// The state it depends on (`defl_2 rate`, `level`, …).
    pub variable: String,
    /// `mean` or `variance`.
    pub moment: String,
    /// Correlation ratio: share of the residual's variance (or of its square's) that
    /// the bin means carry.
    pub eta2: f64,
    /// Null standard deviations above the circular shifts' mean.
    pub z: f64,
    /// Where it concentrates, in words.
    pub condition: String,
}

/// A residual level that drifts along the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Nonstationarity {
    /// Mean square of the loudest stretch over the median stretch's.
    pub ratio: f64,
    /// The loudest stretch `[start, end]` (s, the run's clock).
    pub loudest: [f64; 2],
    /// The χ² statistic over its quantile at [`DRIFT_ALPHA`].
    pub excess: f64,
}

/// One channel's residual tests on the held-out run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResidualCheck {
    /// Channel.
    pub channel: String,
    /// The noise floor the channel is judged against (NMSE units).
    pub floor: f64,
    /// Where it comes from.
    pub floor_source: FloorSource,
    /// The measured channel's part incoherent with the prediction (NMSE units): kept as
    /// information, no longer a licence to call a gap noise.
    pub floor_incoherent: f64,
    /// Lines found, strongest first.
    pub lines: Vec<Line>,
    /// The strongest state dependence found.
    pub state: Option<StateDependence>,
    /// A drift of the residual's level.
    pub nonstationarity: Option<Nonstationarity>,
    /// Share of the residual's variance the lines and the conditional mean carry.
    pub structured: f64,
    /// Whether every test passed: the residual looks like noise.
    pub passed: bool,
    /// What failed, in words (empty when every test passed).
    pub finding: String,
    /// The nearest library form of what was found, if any.
    pub nearest: Option<String>,
}

/// The channel's residual over the case's window, samples the data-quality checks
/// masked set to zero.
fn residual(case: &Case, cmp: &Comparison, c: usize) -> Vec<f64> {
    let m = &case.measured[c];
    let p = &cmp.predicted[c];
    case.window
        .clone()
        .map(|k| if case.kept(c, k) { m[k] - p[k] } else { 0.0 })
        .collect()
}

/// The residual tests of every channel of held-out `case` compared by `cmp` (the
/// simulation `sim`), with the same model's comparison on the fit run `fit` for the
/// lines' scaling with speed. `incoherent` is each channel's incoherent part (NMSE
/// units) and `described` each channel's described noise floor, if any.
pub(crate) fn check(
    case: &Case,
    cmp: &Comparison,
    sim: &Channels,
    fit: Option<(&Case, &Comparison)>,
    incoherent: &[f64],
    described: &[Option<f64>],
) -> Vec<ResidualCheck> {
    let fs = case.run.fs;
    let w = case.window.clone();
    let states = state_variables(sim, &w, fs);
    let v_hold = case.run.speed_range();
    let v_hold = 0.5 * (v_hold.0 + v_hold.1);
    (0..case.measured.len())
        .map(|c| {
            let r = residual(case, cmp, c);
            let var = r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64;
            let mut lines = if var > 0.0 {
                spectral_lines(&r, fs, case.band)
            } else {
                vec![]
            };
            if let Some((fc, fcmp)) = fit {
                let rf = residual(fc, fcmp, c);
                let v_fit = fc.run.speed_range();
                let v_fit = 0.5 * (v_fit.0 + v_fit.1);
                let fit_lines = spectral_lines_loose(&rf, fc.run.fs, fc.band);
                for l in &mut lines {
                    scale_with_speed(l, &fit_lines, v_hold, v_fit);
                }
            }
            for l in &mut lines {
                l.spatial_period = v_hold / l.frequency;
            }
            let level: Vec<f64> = w.clone().map(|k| cmp.predicted[c][k]).collect();
            let mut vars: Vec<(&str, &[f64])> =
                states.iter().map(|(n, v)| (n.as_str(), v.as_slice())).collect();
            vars.push(("level", &level));
            let state = if var > 0.0 {
                state_dependence(&r, &vars)
            } else {
                None
            };
            let nonstationarity = if var > 0.0 {
                drift(&r, fs, case.run.t0 + w.start as f64 / fs)
            } else {
                None
            };
            let nmse = cmp.nmse[c];
            // what each test found, in NMSE units: below STRUCTURE_MIN it does not count
            let matters = |share: f64| share * nmse >= STRUCTURE_MIN;
            lines.retain(|l| matters(l.share));
            let state = state.filter(|s| matters(s.eta2));
            let nonstationarity = nonstationarity
                .filter(|d| matters((d.ratio - 1.0) / (SEGMENTS as f64 - 1.0 + d.ratio)));
            let passed = lines.is_empty() && state.is_none() && nonstationarity.is_none();
            let structured = (lines.iter().map(|l| l.share).sum::<f64>()
                + state
                    .as_ref()
                    .filter(|s| s.moment == "mean")
                    .map_or(0.0, |s| s.eta2))
            .min(1.0);
            let (floor, floor_source) = match described[c] {
                Some(f) => (f, FloorSource::Description),
                None => (
                    (incoherent[c] - structured * nmse).max(0.0),
                    FloorSource::Residual,
                ),
            };
            let (finding, nearest) = words(&lines, state.as_ref(), nonstationarity.as_ref());
            ResidualCheck {
                channel: case.run.channels[c].0.clone(),
                floor,
                floor_source,
                floor_incoherent: incoherent[c],
                lines,
                state,
                nonstationarity,
                structured,
                passed,
                finding,
                nearest,
            }
        })
        .collect()
}

/// What the tests found, in words, and the nearest library form.
fn words(
    lines: &[Line],
    state: Option<&StateDependence>,
    drift: Option<&Nonstationarity>,
) -> (String, Option<String>) {
    let mut parts = vec![];
    let mut nearest = None;
    if let Some(l) = lines.first() {
        let scaling = match l.scaling.as_str() {
            "order" => format!(
                ", an order of the distance travelled (spatial period {:.3} m; {:.2} Hz on the fit run): a track-shoe, sprocket or wheel out-of-round order, which no library form has",
                l.spatial_period,
                l.fit_frequency.unwrap_or(f64::NAN)
            ),
            "fixed" => " at the same frequency at both speeds: an excitation or a resonance not driven by the road".to_string(),
            _ => format!(
                " (spatial period {:.3} m if it is an order of the distance travelled; the fit run does not show it)",
                l.spatial_period
            ),
        };
        parts.push(format!(
            "a spectral line at {:.2} Hz carrying {:.0} % of the residual ({:.0}× its local level){scaling}",
            l.frequency,
            100.0 * l.share,
            l.ratio
        ));
    }
    if let Some(s) = state {
        parts.push(format!(
            "the residual's {} depends on {} (η² = {:.2}, {:.0} null σ): {}",
            s.moment, s.variable, s.eta2, s.z, s.condition
        ));
        nearest = Some(if s.variable.ends_with("rate") {
            "friction (a hysteresis or friction with internal state is its nearest form)".into()
        } else if s.variable == "level" {
            "bump_stop, or a sensor that clips or saturates".into()
        } else {
            "bump_stop (a stiffness that changes with deflection)".into()
        });
    }
    if let Some(d) = drift {
        parts.push(format!(
            "the residual's level is not stationary: {:.1}× the median stretch's in {:.1}–{:.1} s",
            d.ratio, d.loudest[0], d.loudest[1]
        ));
    }
    (parts.join("; "), nearest)
}

/// The states the residual is conditioned on, over window `w`: each station's
/// deflection, its rate and the wheel's rubber compression rate.
fn state_variables(sim: &Channels, w: &std::ops::Range<usize>, fs: f64) -> Vec<(String, Vec<f64>)> {
    let col = |n: &str| &sim.get(n).expect("dictionary channel")[w.clone()];
    let rate = |x: &[f64]| -> Vec<f64> {
        (0..x.len())
            .map(|k| {
                let (a, b) = (k.saturating_sub(1), (k + 1).min(x.len() - 1));
                (x[b] - x[a]) * fs / (b - a).max(1) as f64
            })
            .collect()
    };
    let mut out = vec![];
    for i in 1..=STATIONS {
        let d = col(&format!("defl_{i}"));
        out.push((format!("defl_{i}"), d.to_vec()));
        out.push((format!("defl_{i} rate"), rate(d)));
        let tyre: Vec<f64> = col(&format!("road_{i}"))
            .iter()
            .zip(col(&format!("wheel_z_{i}")))
            .map(|(a, b)| a - b)
            .collect();
        out.push((format!("wheel_{i} rubber compression rate"), rate(&tyre)));
    }
    out
}

/// Inverse of the standard normal CDF (Acklam's rational approximation, relative error
/// below 1.2e-9).
fn probit(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383577518672690e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let tail = |q: f64| {
        let q = (-2.0 * q.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail(p)
    } else if p > 1.0 - 0.02425 {
        -tail(1.0 - p)
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// The upper-`alpha` quantile of χ²_ν/ν (Wilson–Hilferty).
pub(crate) fn chi2_over_nu_quantile(nu: f64, alpha: f64) -> f64 {
    let z = probit(1.0 - alpha);
    let a = 2.0 / (9.0 * nu);
    (1.0 - a + z * a.sqrt()).powi(3).max(0.0)
}

/// Welch segment length of the line test: about 8 s, at least four segments.
fn line_nperseg(n: usize, fs: f64) -> usize {
    ((8.0 * fs).round() as usize).min(n / 4).max(16)
}

/// A line's candidates on `r`: (frequency, ratio, share) of each bin above `q`·background
/// that is a local maximum, strongest first, `q` from the family-wise rate `alpha`.
fn peaks(r: &[f64], fs: f64, band: (f64, f64), alpha: f64) -> Vec<(f64, f64, f64)> {
    let n = r.len();
    let nperseg = line_nperseg(n, fs);
    let Ok(psd) = welch(r, fs, nperseg) else {
        return vec![];
    };
    let var = r.iter().map(|v| v * v).sum::<f64>() / n as f64;
    let df = psd.f[1] - psd.f[0];
    let ks: Vec<usize> = (0..psd.f.len())
        .filter(|&k| psd.f[k] >= band.0 && psd.f[k] <= band.1)
        .collect();
    if ks.len() < 16 || !(var > 0.0) {
        return vec![];
    }
    let k_seg = ((n - nperseg / 2) / (nperseg - nperseg / 2)).max(1) as f64;
    let nu = 2.0 * k_seg / 1.056;
    let med = (1.0 - 2.0 / (9.0 * nu)).powi(3);
    let q = chi2_over_nu_quantile(nu, alpha / ks.len() as f64);
    let half = ((1.0 / df).round() as usize).max(10);
    let p: Vec<f64> = ks.iter().map(|&k| psd.p[k]).collect();
    let bg: Vec<f64> = (0..p.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(p.len()));
            let mut around: Vec<f64> = (a..b)
                .filter(|&j| j.abs_diff(i) > 2)
                .map(|j| p[j])
                .collect();
            around.sort_by(f64::total_cmp);
            around[around.len() / 2] / med
        })
        .collect();
    let mut out: Vec<(f64, f64, f64)> = (0..p.len())
        .filter(|&i| {
            bg[i] > 0.0
                && p[i] > q * bg[i]
                && (i == 0 || p[i] >= p[i - 1])
                && (i + 1 == p.len() || p[i] >= p[i + 1])
        })
        .map(|i| {
            let (a, b) = (i.saturating_sub(2), (i + 3).min(p.len()));
            let power: f64 = (a..b).map(|j| (p[j] - bg[j]).max(0.0) * df).sum();
            (psd.f[ks[i]], p[i] / bg[i], power / var)
        })
        .collect();
    out.sort_by(|a, b| b.2.total_cmp(&a.2));
    // one line per peak: drop weaker ones within 3 bins of a stronger one
    let mut kept: Vec<(f64, f64, f64)> = vec![];
    for l in out {
        if kept.iter().all(|k| (k.0 - l.0).abs() > 3.0 * df) {
            kept.push(l);
        }
    }
    kept
}

/// The lines of residual `r` (sampled at `fs`, limited to `band`), strongest first, at
/// most three.
pub(crate) fn spectral_lines(r: &[f64], fs: f64, band: (f64, f64)) -> Vec<Line> {
    peaks(r, fs, band, LINE_ALPHA)
        .into_iter()
        .filter(|p| p.2 >= LINE_SHARE)
        .take(3)
        .map(|(frequency, ratio, share)| Line {
            frequency,
            ratio,
            share,
            fit_frequency: None,
            scaling: "unknown".into(),
            spatial_period: f64::NAN,
        })
        .collect()
}

/// The fit run's lines for matching: a looser rate (the held-out run already found the
/// line; this only asks where it is on the other run).
fn spectral_lines_loose(r: &[f64], fs: f64, band: (f64, f64)) -> Vec<f64> {
    peaks(r, fs, band, 0.05)
        .into_iter()
        .filter(|p| p.2 >= 0.5 * LINE_SHARE)
        .map(|p| p.0)
        .collect()
}

/// Whether line `l` (held-out run at `v_hold` m/s) is an order of the distance (its
/// spatial frequency f/v the same on the fit run at `v_fit`) or a fixed frequency.
fn scale_with_speed(l: &mut Line, fit_lines: &[f64], v_hold: f64, v_fit: f64) {
    let tol = 0.03;
    let distinct = (v_hold / v_fit - 1.0).abs() > 2.0 * tol;
    let order = l.frequency * v_fit / v_hold;
    let near = |target: f64| {
        fit_lines
            .iter()
            .copied()
            .filter(|f| (f / target - 1.0).abs() < tol)
            .min_by(|a, b| (a / target - 1.0).abs().total_cmp(&(b / target - 1.0).abs()))
    };
    if let Some(f) = near(order).filter(|_| distinct) {
        l.fit_frequency = Some(f);
        l.scaling = "order".into();
    } else if let Some(f) = near(l.frequency).filter(|_| distinct) {
        l.fit_frequency = Some(f);
        l.scaling = "fixed".into();
    }
}

/// The correlation ratio of `x` over bins `bin` (each sample's bin, `nb` bins): the share
/// of x's variance that the bin means carry; and the bin means.
fn eta2(x: &[f64], bin: &[u8], nb: usize) -> (f64, Vec<f64>) {
    let mut sum = vec![0.0; nb];
    let mut count = vec![0usize; nb];
    for (&v, &b) in x.iter().zip(bin) {
        sum[b as usize] += v;
        count[b as usize] += 1;
    }
    let n = x.len() as f64;
    let mean = sum.iter().sum::<f64>() / n;
    let total: f64 = x.iter().map(|v| (v - mean) * (v - mean)).sum();
    let means: Vec<f64> = sum
        .iter()
        .zip(&count)
        .map(|(s, &c)| if c > 0 { s / c as f64 } else { mean })
        .collect();
    let between: f64 = means
        .iter()
        .zip(&count)
        .map(|(m, &c)| c as f64 * (m - mean) * (m - mean))
        .sum();
    (if total > 0.0 { between / total } else { 0.0 }, means)
}

/// The strongest dependence of residual `r`'s conditional mean or variance on one of
/// `vars` that stands clear of its circular-shift null (see the module docs).
pub(crate) fn state_dependence(r: &[f64], vars: &[(&str, &[f64])]) -> Option<StateDependence> {
    let n = r.len();
    if n < 20 * BINS {
        return None;
    }
    let lags: Vec<usize> = (0..SURROGATES)
        .map(|j| n / 10 + j * (8 * n / 10) / (SURROGATES - 1))
        .collect();
    let shifted = |x: &[f64], lag: usize| -> Vec<f64> {
        x[lag..].iter().chain(&x[..lag]).copied().collect()
    };
    let r_shifts: Vec<Vec<f64>> = lags.iter().map(|&l| shifted(r, l)).collect();
    let mut best: Option<StateDependence> = None;
    for (name, v) in vars {
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
        let mut bin = vec![0u8; n];
        for (rank, &k) in order.iter().enumerate() {
            bin[k] = (rank * BINS / n) as u8;
        }
        // what is linear in the state is left to the recalibration: the test is for the
        // residual's departure from joint Gaussianity with the state (a linear filter
        // of the states leaves a conditional mean linear in them and a constant
        // conditional variance)
        let remainder = |x: &[f64]| -> (Vec<f64>, Vec<f64>) {
            let e = less_line(x, v);
            let sq = e.iter().map(|a| a * a).collect();
            (e, sq)
        };
        let (e0, sq0) = remainder(r);
        let nulls: Vec<(Vec<f64>, Vec<f64>)> = r_shifts.iter().map(|s| remainder(s)).collect();
        for (k, moment) in ["mean", "variance"].into_iter().enumerate() {
            let pick = |p: &(Vec<f64>, Vec<f64>)| -> Vec<f64> {
                if k == 0 { p.0.clone() } else { p.1.clone() }
            };
            let x = if k == 0 { &e0 } else { &sq0 };
            let (t0, means) = eta2(x, &bin, BINS);
            if t0 < ETA_MIN {
                continue;
            }
            let null: Vec<f64> = nulls.iter().map(|p| eta2(&pick(p), &bin, BINS).0).collect();
            let mu = null.iter().sum::<f64>() / null.len() as f64;
            let sd = (null.iter().map(|t| (t - mu) * (t - mu)).sum::<f64>()
                / (null.len() - 1) as f64)
                .sqrt()
                .max(1e-12);
            let z = (t0 - mu) / sd;
            if z < STATE_Z || best.as_ref().is_some_and(|b| b.eta2 >= t0) {
                continue;
            }
            best = Some(StateDependence {
                variable: name.to_string(),
                moment: moment.into(),
                eta2: t0,
                z,
                condition: if k == 0 {
                    // said of the residual itself: its conditional mean, line and all
                    where_it_concentrates(name, moment, &eta2(r, &bin, BINS).1, r)
                } else {
                    where_it_concentrates(name, moment, &means, x)
                },
            });
        }
    }
    best
}

/// `x` less its least-squares line in `v`.
fn less_line(x: &[f64], v: &[f64]) -> Vec<f64> {
    let n = x.len() as f64;
    let (mx, mv) = (x.iter().sum::<f64>() / n, v.iter().sum::<f64>() / n);
    let (mut sxv, mut svv) = (0.0, 0.0);
    for (a, b) in x.iter().zip(v) {
        sxv += (a - mx) * (b - mv);
        svv += (b - mv) * (b - mv);
    }
    let slope = if svv > 0.0 { sxv / svv } else { 0.0 };
    x.iter()
        .zip(v)
        .map(|(a, b)| a - mx - slope * (b - mv))
        .collect()
}

/// Where a conditional mean or variance concentrates, in words.
fn where_it_concentrates(name: &str, moment: &str, means: &[f64], x: &[f64]) -> String {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let part = |b: usize| match b {
        0 => format!("the lowest eighth of {name}"),
        b if b + 1 == BINS => format!("the highest eighth of {name}"),
        b => format!("eighth {} of {BINS} of {name}", b + 1),
    };
    let (b, m) = means
        .iter()
        .enumerate()
        .max_by(|a, b| (a.1 - mean).abs().total_cmp(&(b.1 - mean).abs()))
        .expect("bins");
    if moment == "mean" {
        let sd = (x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n).sqrt();
        let lower: f64 = means[..BINS / 2].iter().sum::<f64>() / (BINS / 2) as f64;
        let upper: f64 = means[BINS / 2..].iter().sum::<f64>() / (BINS / 2) as f64;
        let step = (upper - lower) / sd;
        if name.ends_with("rate") && step.abs() > 0.3 {
            format!(
                "its mean steps by {step:+.2} σ between {name} below and above its median (a force that follows the sign of the rate: hysteresis or friction)"
            )
        } else {
            format!("its mean is {:+.2} σ in {}", (m - mean) / sd, part(b))
        }
    } else {
        format!("its variance is {:.1}× the mean in {}", m / mean.max(1e-300), part(b))
    }
}

/// A drift of residual `r`'s level along the window (which starts at `t0` s), if the
/// nonstationarity test finds one.
pub(crate) fn drift(r: &[f64], fs: f64, t0: f64) -> Option<Nonstationarity> {
    let n = r.len();
    let len = n / SEGMENTS;
    if len < 32 {
        return None;
    }
    let var = r.iter().map(|v| v * v).sum::<f64>() / n as f64;
    if !(var > 0.0) {
        return None;
    }
    // the residual's autocorrelation up to the stretch length
    let lmax = len.min((4.0 * fs) as usize).min(n - 1);
    let mut cv2 = 1.0;
    for tau in 1..lmax {
        let s: f64 = (0..n - tau).map(|k| r[k] * r[k + tau]).sum::<f64>() / n as f64;
        let rho = s / var;
        cv2 += 2.0 * (1.0 - tau as f64 / len as f64) * rho * rho;
    }
    let cv2 = 2.0 * cv2 / len as f64;
    let e: Vec<f64> = (0..SEGMENTS)
        .map(|s| r[s * len..(s + 1) * len].iter().map(|v| v * v).sum::<f64>() / len as f64)
        .collect();
    let logs: Vec<f64> = e.iter().map(|v| v.max(1e-300).ln()).collect();
    let lm = logs.iter().sum::<f64>() / SEGMENTS as f64;
    let t = logs.iter().map(|l| (l - lm) * (l - lm)).sum::<f64>() / cv2;
    let dof = (SEGMENTS - 1) as f64;
    let q = dof * chi2_over_nu_quantile(dof, DRIFT_ALPHA);
    let mut sorted = e.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[SEGMENTS / 2];
    let (loud, top) = e
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .expect("segments");
    let ratio = top / median.max(1e-300);
    (t > q && ratio >= DRIFT_RATIO).then(|| Nonstationarity {
        ratio,
        loudest: [
            t0 + (loud * len) as f64 / fs,
            t0 + ((loud + 1) * len) as f64 / fs,
        ],
        excess: t / q,
    })
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha20Rng;
    use rand_distr::{Distribution, StandardNormal};

    use super::*;

    /// White noise through a first-order low-pass at `fc` Hz: coloured sensor noise.
    fn coloured(n: usize, fs: f64, fc: f64, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        let a = (-2.0 * std::f64::consts::PI * fc / fs).exp();
        let mut y = 0.0;
        (0..n)
            .map(|_| {
                let e: f64 = StandardNormal.sample(&mut rng);
                y = a * y + (1.0 - a) * e;
                y
            })
            .collect()
    }

    #[test]
    fn chi2_quantile_matches_tables() {
        // χ²_10 upper 1 % point 23.209; χ²_20 upper 0.1 % point 45.315
        assert!((10.0 * chi2_over_nu_quantile(10.0, 0.01) - 23.209).abs() < 0.15);
        assert!((20.0 * chi2_over_nu_quantile(20.0, 0.001) - 45.315).abs() < 0.3);
        assert!((probit(0.975) - 1.959964).abs() < 1e-6);
    }

    #[test]
    fn a_line_in_coloured_noise_is_found_and_noise_alone_is_not() {
        let (fs, n) = (200.0, 12_000);
        let band = (0.45, 56.0);
        let mut false_alarms = 0;
        for seed in 0..40 {
            let x = coloured(n, fs, 20.0, seed);
            false_alarms += usize::from(!spectral_lines(&x, fs, band).is_empty());
        }
        // family-wise 0.1 %: none in 40 null records
        assert_eq!(false_alarms, 0);
        let x = coloured(n, fs, 20.0, 99);
        let sd = (x.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(k, v)| v + 0.5 * sd * (2.0 * std::f64::consts::PI * 44.0 * k as f64 / fs).sin())
            .collect();
        let lines = spectral_lines(&y, fs, band);
        assert!(!lines.is_empty());
        assert!((lines[0].frequency - 44.0).abs() < 0.2, "{lines:?}");
        // a sine of amplitude 0.5 sd carries 0.125/(1 + 0.125) of the variance
        assert!((lines[0].share - 0.111).abs() < 0.03, "{lines:?}");
    }

    #[test]
    fn a_sign_of_rate_force_is_found_and_independent_noise_is_not() {
        let (fs, n) = (200.0, 12_000);
        let v: Vec<f64> = coloured(n, fs, 2.0, 7);
        let noise = coloured(n, fs, 20.0, 8);
        let sd = |x: &[f64]| (x.iter().map(|a| a * a).sum::<f64>() / x.len() as f64).sqrt();
        let (sv, sn) = (sd(&v), sd(&noise));
        let vars: Vec<(&str, &[f64])> = vec![("defl_2 rate", &v)];
        assert!(state_dependence(&noise, &vars).is_none());
        let r: Vec<f64> = noise
            .iter()
            .zip(&v)
            .map(|(e, x)| e / sn + 0.6 * (x / (0.1 * sv)).tanh())
            .collect();
        let found = state_dependence(&r, &vars).expect("a friction-like residual");
        assert_eq!(found.moment, "mean");
        assert!(found.condition.contains("steps"), "{found:?}");
    }

    #[test]
    fn a_burst_is_nonstationary_and_stationary_noise_is_not() {
        let (fs, n) = (200.0, 12_000);
        for seed in 0..20 {
            assert!(drift(&coloured(n, fs, 20.0, 100 + seed), fs, 0.0).is_none());
        }
        // a stuck-like burst: one stretch (of eight) at three times the amplitude
        let mut x = coloured(n, fs, 20.0, 3);
        for v in &mut x[4500..6000] {
            *v *= 3.0;
        }
        let d = drift(&x, fs, 0.0).expect("a burst");
        assert!(d.loudest == [22.5, 30.0], "{d:?}");
        // twice the amplitude (4x the mean square) is below DRIFT_RATIO
        let mut y = coloured(n, fs, 20.0, 3);
        for v in &mut y[4500..6000] {
            *v *= 2.0;
        }
        assert!(drift(&y, fs, 0.0).is_none());
    }
}
