//! The spectral-line test ([`super`]): narrowband peaks of a residual's Welch PSD over
//! their local background, and whether a line is an order of the distance travelled.

use serde::Serialize;

use frw_core::spectra::welch;

/// Family-wise false-alarm rate of the line test over the bins of one channel's band.
pub const LINE_ALPHA: f64 = 1e-3;
/// Family-wise false-alarm rate a line the fit run does not replicate
/// ([`HELD_OUT_ONLY`]) must still pass to count: one run's phenomenon must be
/// unmistakable. At [`LINE_ALPHA`] the fit run's silence says a line just past the
/// threshold is the residual's own scatter (a null's 3× line on two deflections at
/// 100 Hz); a tone that one run alone carries stands at hundreds of times its level.
pub const LINE_ALPHA_HELD_OUT_ONLY: f64 = 1e-6;
/// Widest half-power width of a line (bins).
pub const MAX_WIDTH: usize = 3;
/// Bins at either end of the band that are not judged (the band limit's roll-off).
pub const EDGE_BINS: usize = 3;
/// Least share of the residual's variance a line must carry.
pub const LINE_SHARE: f64 = 0.05;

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
    /// `fixed` (the same frequency at both speeds), `unknown` (the runs' speeds too
    /// close to tell, or the fit run's band does not reach it), or [`HELD_OUT_ONLY`]
    /// (the fit run's band holds both, and it shows neither).
    pub scaling: String,
    /// Spatial period v/f (m) at the held-out run's mean speed.
    pub spatial_period: f64,
}

/// Inverse of the standard normal CDF (Acklam's rational approximation, relative error
/// below 1.2e-9).
pub(crate) fn probit(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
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
    // a line is as narrow as the window makes it: its half-power width at most
    // MAX_WIDTH bins (Hann's is 1.44), where a resonance's spreads wider
    let narrow = |i: usize| {
        let half = 0.5 * p[i];
        let left = (0..i).rev().take_while(|&j| p[j] > half).count();
        let right = (i + 1..p.len()).take_while(|&j| p[j] > half).count();
        left + right < MAX_WIDTH
    };
    // a line is a local maximum with band on both sides: the band's edge bins sit on
    // the band limit's roll-off, where a residual's low end rises against nothing
    let mut out: Vec<(f64, f64, f64)> = (EDGE_BINS..p.len().saturating_sub(EDGE_BINS))
        .filter(|&i| {
            bg[i] > 0.0 && p[i] > q * bg[i] && p[i] >= p[i - 1] && p[i] >= p[i + 1] && narrow(i)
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

/// Whether residual `r` still has a line at `frequency` (Hz, within a bin) at the
/// stricter rate [`LINE_ALPHA_HELD_OUT_ONLY`].
pub(crate) fn strict_line_at(r: &[f64], fs: f64, band: (f64, f64), frequency: f64) -> bool {
    let bin = fs / line_nperseg(r.len(), fs) as f64;
    peaks(r, fs, band, LINE_ALPHA_HELD_OUT_ONLY)
        .iter()
        .any(|p| p.2 >= LINE_SHARE && (p.0 - frequency).abs() <= bin)
}

/// The fit run's lines for matching: a looser rate (the held-out run already found the
/// line; this only asks where it is on the other run).
pub(crate) fn spectral_lines_loose(r: &[f64], fs: f64, band: (f64, f64)) -> Vec<f64> {
    peaks(r, fs, band, 0.05)
        .into_iter()
        .filter(|p| p.2 >= 0.5 * LINE_SHARE)
        .map(|p| p.0)
        .collect()
}

/// Whether line `l` (held-out run at `v_hold` m/s) is an order of the distance (its
/// spatial frequency f/v the same on the fit run at `v_fit`) or a fixed frequency, from
/// `fit_lines`, the fit run's lines over its band `fit_band` (Hz). A line the fit run
/// would show in its band either way, as an order or at the same frequency, and shows
/// neither way, is [`HELD_OUT_ONLY`]: a mechanism the model lacks drives both runs.
pub(crate) fn scale_with_speed(
    l: &mut Line,
    fit_lines: &[f64],
    fit_band: (f64, f64),
    v_hold: f64,
    v_fit: f64,
) {
    let tol = 0.03;
    let distinct = (v_hold / v_fit - 1.0).abs() > 2.0 * tol;
    let order = l.frequency * v_fit / v_hold;
    let near = |target: f64| {
        fit_lines
            .iter()
            .copied()
            .filter(|f| (f / target - 1.0).abs() < tol)
            .min_by(|a, b| {
                (a / target - 1.0)
                    .abs()
                    .total_cmp(&(b / target - 1.0).abs())
            })
    };
    let seen = |f: f64| f >= fit_band.0 && f <= fit_band.1;
    if let Some(f) = near(order).filter(|_| distinct) {
        l.fit_frequency = Some(f);
        l.scaling = "order".into();
    } else if let Some(f) = near(l.frequency).filter(|_| distinct) {
        l.fit_frequency = Some(f);
        l.scaling = "fixed".into();
    } else if near(order).is_none()
        && near(l.frequency).is_none()
        && seen(order)
        && seen(l.frequency)
    {
        l.scaling = HELD_OUT_ONLY.into();
    }
}

/// The scaling of a line the fit run does not replicate ([`scale_with_speed`]).
pub const HELD_OUT_ONLY: &str = "held_out_only";
