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
