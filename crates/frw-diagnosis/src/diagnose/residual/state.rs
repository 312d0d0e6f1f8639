//! The tests of a residual's dependence on the model's states ([`super`]): its
//! conditional mean and variance over quantile bins of each state, and how far the
//! states and their recent history predict it out of sample.

use nalgebra::{Cholesky, DMatrix, DVector, Dyn};
use num_complex::Complex64;
use serde::Serialize;

use frw_core::spectra::{csd, welch};

/// Quantile bins of the state test.
pub const BINS: usize = 8;
/// Circular shifts that measure the state test's null spread.
pub const SURROGATES: usize = 24;
/// Least correlation ratio (share of the residual's variance) a state dependence must
/// carry.
pub const ETA_MIN: f64 = 0.05;
/// Null standard deviations above the shifts' mean a state dependence must stand.
pub const STATE_Z: f64 = 8.0;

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
    let shifted =
        |x: &[f64], lag: usize| -> Vec<f64> { x[lag..].iter().chain(&x[..lag]).copied().collect() };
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
        format!(
            "its variance is {:.1}× the mean in {}",
            m / mean.max(1e-300),
            part(b)
        )
    }
}

/// A residual that the model's own states, or the other channels' residuals, predict:
/// out of sample, so independent sensor noise cannot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Predictability {
    /// Share of the residual's variance predicted out of sample (the mean over the two
    /// halves of the window, each predicted from a regression fitted on the other).
    pub r2: f64,
    /// The state (or other channel) whose features carry most of the prediction.
    pub state: String,
}

/// Lags of the predictability test's features (s).
pub const LAGS: [f64; 3] = [0.0, 0.04, 0.12];
/// Least out-of-sample share of the residual's variance the states must predict.
pub const PREDICT_MIN: f64 = 0.05;

/// The predictability test's regressors, built once per held-out run and shared by its
/// channels: standardised transforms of each state at [`LAGS`], with the state each
/// belongs to.
pub(crate) struct Features {
    x: Vec<Vec<f64>>,
    group: Vec<usize>,
    /// Whether each feature is linear in a model state: what the recalibration's own
    /// error leaves, which the test credits before the rest ([`predictability`]).
    linear: Vec<bool>,
    names: Vec<String>,
}

impl Features {
    /// From `states` (name, samples) at rate `fs`: each standardised state z gives z (the
    /// linear features) and z·|z|, a rate also tanh(3z) (a smoothed sign), each at every
    /// lag.
    pub(crate) fn new(states: &[(String, Vec<f64>)], fs: f64) -> Features {
        let mut x = vec![];
        let mut group = vec![];
        let mut linear = vec![];
        for (g, (name, s)) in states.iter().enumerate() {
            let n = s.len() as f64;
            let m = s.iter().sum::<f64>() / n;
            let sd = (s.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n).sqrt();
            if !(sd > 0.0) {
                continue;
            }
            let z: Vec<f64> = s.iter().map(|v| (v - m) / sd).collect();
            let mut forms: Vec<Vec<f64>> = vec![z.clone(), z.iter().map(|v| v * v.abs()).collect()];
            if name.ends_with("rate") {
                forms.push(z.iter().map(|v| (3.0 * v).tanh()).collect());
            }
            for (form, f) in forms.into_iter().enumerate() {
                for lag in LAGS {
                    let l = (lag * fs).round() as usize;
                    let col: Vec<f64> = (0..f.len()).map(|k| f[k.saturating_sub(l)]).collect();
                    let cm = col.iter().sum::<f64>() / n;
                    let cs = (col.iter().map(|v| (v - cm) * (v - cm)).sum::<f64>() / n).sqrt();
                    if cs > 0.0 {
                        x.push(col.iter().map(|v| (v - cm) / cs).collect());
                        group.push(g);
                        linear.push(form == 0);
                    }
                }
            }
        }
        Features {
            x,
            group,
            linear,
            names: states.iter().map(|s| s.0.clone()).collect(),
        }
    }

    /// Linear features of `series` (name, samples) at `lags` (samples; negative: ahead),
    /// standardised: the residuals of the other channels, for a channel's.
    pub(crate) fn lagged(series: &[(String, Vec<f64>)], lags: &[isize]) -> Features {
        let mut x = vec![];
        let mut group = vec![];
        for (g, (_, s)) in series.iter().enumerate() {
            let n = s.len();
            for &l in lags {
                let col: Vec<f64> = (0..n)
                    .map(|k| s[(k as isize - l).clamp(0, n as isize - 1) as usize])
                    .collect();
                let m = col.iter().sum::<f64>() / n as f64;
                let sd = (col.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n as f64).sqrt();
                if sd > 0.0 {
                    x.push(col.iter().map(|v| (v - m) / sd).collect());
                    group.push(g);
                }
            }
        }
        Features {
            linear: vec![false; x.len()],
            x,
            group,
            names: series.iter().map(|s| s.0.clone()).collect(),
        }
    }

    /// The Gram matrix of the features over samples `r`, ridge `lambda` on its diagonal.
    fn gram(&self, r: std::ops::Range<usize>, lambda: f64) -> DMatrix<f64> {
        let p = self.x.len();
        let mut g = DMatrix::zeros(p, p);
        for i in 0..p {
            for j in 0..=i {
                let v: f64 = r.clone().map(|k| self.x[i][k] * self.x[j][k]).sum();
                g[(i, j)] = v;
                g[(j, i)] = v;
            }
            g[(i, i)] += lambda;
        }
        g
    }
}

/// How far residual `r` is predicted by `features` (with their two halves' Gram
/// matrices `grams`, [`grams`]) out of sample: fitted on each half of the window by ridge
/// least squares, judged on the other half. Features of group `exclude` are left out (a
/// channel's own residual, when the others' predict it). The share is what the features
/// predict beyond what their linear ones alone do: a residual linear in the states and
/// their recent history is what a recalibration that fits one run better than the
/// other leaves (an independent null on a class E road at 200 Hz had 64 % of a
/// deflection's residual predicted by its states, every part of it linear), not a
/// mechanism's form.
pub(crate) fn predictability(
    r: &[f64],
    features: &Features,
    grams: &[DMatrix<f64>; 2],
    exclude: Option<usize>,
) -> Option<Predictability> {
    let cols: Vec<usize> = (0..features.x.len())
        .filter(|&j| Some(features.group[j]) != exclude)
        .collect();
    let (r2, contribution) = out_of_sample(r, features, grams, &cols)?;
    let linear: Vec<usize> = cols
        .iter()
        .copied()
        .filter(|&j| features.linear[j])
        .collect();
    let base = if linear.is_empty() || linear.len() == cols.len() {
        0.0
    } else {
        out_of_sample(r, features, grams, &linear).map_or(0.0, |(b, _)| b)
    };
    let top = contribution
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |t| t.0);
    Some(Predictability {
        r2: (r2 - base.max(0.0)).max(0.0),
        state: features.names[top].clone(),
    })
}

/// The out-of-sample share of `r`'s variance that features `cols` predict (the mean over
/// the two halves, each predicted by a ridge regression fitted on the other), and each
/// group's summed |coefficient|.
fn out_of_sample(
    r: &[f64],
    features: &Features,
    grams: &[DMatrix<f64>; 2],
    cols: &[usize],
) -> Option<(f64, Vec<f64>)> {
    let n = r.len();
    let p = cols.len();
    if p == 0 || n < 4 * p {
        return None;
    }
    let half = [0..n / 2, n / 2..n];
    let mut r2 = 0.0;
    let mut contribution = vec![0.0; features.names.len()];
    for (a, b) in [(0, 1), (1, 0)] {
        let g = DMatrix::from_fn(p, p, |i, j| grams[a][(cols[i], cols[j])]);
        let chol: Cholesky<f64, Dyn> = g.cholesky()?;
        let fit = half[a].clone();
        let mean = fit.clone().map(|k| r[k]).sum::<f64>() / fit.len() as f64;
        let rhs = DVector::from_iterator(
            p,
            cols.iter().map(|&j| {
                fit.clone()
                    .map(|k| features.x[j][k] * (r[k] - mean))
                    .sum::<f64>()
            }),
        );
        let beta = chol.solve(&rhs);
        let test = half[b].clone();
        let tm = test.clone().map(|k| r[k]).sum::<f64>() / test.len() as f64;
        let (mut sse, mut sst) = (0.0, 0.0);
        for k in test {
            let pred: f64 = cols
                .iter()
                .enumerate()
                .map(|(i, &j)| beta[i] * features.x[j][k])
                .sum();
            sse += (r[k] - tm - pred) * (r[k] - tm - pred);
            sst += (r[k] - tm) * (r[k] - tm);
        }
        r2 += 0.5 * (1.0 - sse / sst.max(1e-300));
        for (i, &j) in cols.iter().enumerate() {
            contribution[features.group[j]] += beta[i].abs();
        }
    }
    Some((r2, contribution))
}

/// The two halves' Gram matrices of `features` over a window of `n` samples, a ridge of
/// 10⁻³ per sample on the diagonal (the features are standardised).
pub(crate) fn grams(features: &Features, n: usize) -> [DMatrix<f64>; 2] {
    let lambda = 1e-3 * (n / 2) as f64;
    [
        features.gram(0..n / 2, lambda),
        features.gram(n / 2..n, lambda),
    ]
}

/// `r` less its part coherent with `p` (both sampled at `fs`): the residual less the
/// linear filter of the channel's own prediction that best predicts it, H(f) =
/// S_pr(f)/S_pp(f) from Welch spectra of `nperseg`-sample segments, applied over the
/// whole record by FFT. What is left is what no linear correction of the prediction (a
/// filter or delay error, a road error seen through the channel's own response) explains.
pub(crate) fn less_coherent(r: &[f64], p: &[f64], fs: f64, nperseg: usize) -> Vec<f64> {
    let n = r.len();
    let (Ok(spp), Ok(spr)) = (welch(p, fs, nperseg), csd(p, r, fs, nperseg)) else {
        return r.to_vec();
    };
    let df = spp.f[1] - spp.f[0];
    let h = |f: f64| -> Complex64 {
        let u = (f / df).min((spp.f.len() - 1) as f64);
        let k = (u.floor() as usize).min(spp.f.len() - 2);
        let t = u - k as f64;
        let at = |k: usize| {
            if spp.p[k] > 0.0 {
                spr.p[k] / spp.p[k]
            } else {
                Complex64::new(0.0, 0.0)
            }
        };
        at(k) * (1.0 - t) + at(k + 1) * t
    };
    let mut planner = rustfft::FftPlanner::<f64>::new();
    let (fwd, inv) = (planner.plan_fft_forward(n), planner.plan_fft_inverse(n));
    let mut rr: Vec<Complex64> = r.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    let mut pp: Vec<Complex64> = p.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    fwd.process(&mut rr);
    fwd.process(&mut pp);
    for k in 0..n {
        let (kk, neg) = if k <= n / 2 {
            (k, false)
        } else {
            (n - k, true)
        };
        let hk = h(kk as f64 * fs / n as f64);
        let hk = if neg { hk.conj() } else { hk };
        rr[k] -= hk * pp[k];
    }
    inv.process(&mut rr);
    rr.iter().map(|c| c.re / n as f64).collect()
}
