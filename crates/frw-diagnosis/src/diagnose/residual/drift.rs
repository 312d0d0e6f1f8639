//! The nonstationarity test ([`super`]): a residual level that drifts along the run.

use serde::Serialize;

use super::lines::chi2_over_nu_quantile;

/// Stretches of the nonstationarity test.
pub const SEGMENTS: usize = 8;
/// False-alarm rate of the nonstationarity test, per channel.
pub const DRIFT_ALPHA: f64 = 1e-4;
/// Least ratio of the loudest stretch's mean square over the median stretch's.
pub const DRIFT_RATIO: f64 = 5.0;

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

/// Mean squares of `x` over [`SEGMENTS`] stretches of `len` samples.
fn energies(x: &[f64], len: usize) -> Vec<f64> {
    (0..SEGMENTS)
        .map(|s| x[s * len..(s + 1) * len].iter().map(|v| v * v).sum::<f64>() / len as f64)
        .collect()
}

/// The χ² statistic of the log stretch energies `e` (their variance over `cv2`, the
/// variance of one log energy under a stationary level), and the loudest stretch's
/// energy over the median stretch's, with its index.
fn spread(e: &[f64], cv2: f64) -> (f64, f64, usize) {
    let logs: Vec<f64> = e.iter().map(|v| v.max(1e-300).ln()).collect();
    let lm = logs.iter().sum::<f64>() / SEGMENTS as f64;
    let t = logs.iter().map(|l| (l - lm) * (l - lm)).sum::<f64>() / cv2;
    let mut sorted = e.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[SEGMENTS / 2];
    let (loud, top) = e
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .expect("segments");
    (t, top / median.max(1e-300), loud)
}

/// A drift of residual `r`'s level along the window (which starts at `t0` s), if the
/// nonstationarity test finds one. The level must drift both on its own and against
/// the prediction `level`'s: a residual that only follows the response's own level
/// along the course (a gain error over a rougher stretch) does not drift.
pub(crate) fn drift(r: &[f64], level: &[f64], fs: f64, t0: f64) -> Option<Nonstationarity> {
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
    let dof = (SEGMENTS - 1) as f64;
    let q = dof * chi2_over_nu_quantile(dof, DRIFT_ALPHA);
    let e = energies(r, len);
    let (t, ratio, loud) = spread(&e, cv2);
    let p = energies(level, len);
    let floor = 1e-12 * p.iter().sum::<f64>() / SEGMENTS as f64;
    let relative: Vec<f64> = e
        .iter()
        .zip(&p)
        .map(|(e, p)| e / (p + floor).max(1e-300))
        .collect();
    let (t_rel, ratio_rel, _) = spread(&relative, cv2);
    (t > q && ratio >= DRIFT_RATIO && t_rel > q && ratio_rel >= DRIFT_RATIO).then(|| {
        Nonstationarity {
            ratio,
            loudest: [
                t0 + (loud * len) as f64 / fs,
                t0 + ((loud + 1) * len) as f64 / fs,
            ],
            excess: t / q,
        }
    })
}
