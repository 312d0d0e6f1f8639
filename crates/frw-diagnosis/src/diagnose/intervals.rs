//! The statistics of the diagnosis's intervals: the level, the block sandwich
//! covariance of a least-squares fit with coloured, correlated residuals, Student's t at
//! its degrees of freedom, and the widening by a value's spread between runs and between
//! the physical groups of channels. Used by the fit's parameters ([`super::fit`]) and the
//! sensors' delays and gains ([`super::compare`]).

use nalgebra::{DMatrix, DVector};
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

use crate::diagnose::candidates::Param;

/// Nominal coverage of the reported parameter intervals.
pub const LEVEL: f64 = 0.90;
/// Length of the blocks over which the covariance sums the residuals' scores (s): long
/// beside the correlation time of a residual in a band from 0.5 Hz (≈ 1/(2·0.5) s),
/// short enough that a 36 s fit window holds nine.
pub const BLOCK_SECONDS: f64 = 4.0;
/// Widest interval, as a share of the parameter's range in fit coordinates, of a value
/// the data are said to fix: wider, the bounds say nearly as much as the data.
pub const IDENTIFIED_WIDTH: f64 = 0.5;

/// The two-sided [`LEVEL`] quantile of Student's t with `blocks − 1` degrees of freedom
/// (infinite for fewer than two blocks: one block says nothing of the spread).
pub fn t_quantile(blocks: usize) -> f64 {
    if blocks < 2 {
        return f64::INFINITY;
    }
    StudentsT::new(0.0, 1.0, (blocks - 1) as f64)
        .map(|d| d.inverse_cdf(0.5 + LEVEL / 2.0))
        .unwrap_or(f64::INFINITY)
}

/// The sandwich covariance `(JᵀJ)⁻¹ S (JᵀJ)⁻¹` of a least-squares fit with Jacobian
/// `jac` (residuals × parameters) at `residuals`, `S = Σ_b g_b g_bᵀ` over the blocks
/// `block[i]` (0-based, every block id below the count), `g_b = Σ_{i∈b} J_i r_i`: the
/// batch-means estimate of the scores' long-run covariance, right for any correlation of
/// the residuals shorter than a block. With the number of blocks; `None` for a singular
/// JᵀJ.
pub fn sandwich(
    jac: &DMatrix<f64>,
    residuals: &[f64],
    block: &[usize],
) -> Option<(DMatrix<f64>, usize)> {
    Some(sandwich_with(&normal_inverse(jac)?, jac, residuals, block))
}

/// [`sandwich`] with `(JᵀJ)⁻¹` given (`ai`, [`normal_inverse`] of `jac`).
fn sandwich_with(
    ai: &DMatrix<f64>,
    jac: &DMatrix<f64>,
    residuals: &[f64],
    block: &[usize],
) -> (DMatrix<f64>, usize) {
    let n = jac.ncols();
    let m = block.iter().max().map_or(0, |b| b + 1);
    let mut g = DMatrix::<f64>::zeros(n, m);
    for (i, (&b, &r)) in block.iter().zip(residuals).enumerate() {
        for j in 0..n {
            g[(j, b)] += jac[(i, j)] * r;
        }
    }
    let s = &g * g.transpose();
    (ai * s * ai, m)
}

/// `(JᵀJ)⁻¹` of Jacobian `jac`, its diagonal raised by 1e-12 of itself so that a
/// parameter the residuals do not see gives a huge variance instead of no inverse;
/// `None` when singular all the same.
pub fn normal_inverse(jac: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let mut a = jac.transpose() * jac;
    for k in 0..a.ncols() {
        a[(k, k)] += 1e-12 * a[(k, k)].max(1e-12);
    }
    a.try_inverse()
}

/// The 1-σ spread, beyond their own uncertainty, of the values each physical group of
/// channels would give alone (fit coordinates, one per column of `jac`): the
/// DerSimonian–Laird between-study τ of the groups' one-step estimates.
///
/// Group `g`'s rows (`group[i]` of row i) give the Gauss–Newton step from the joint fit
/// `δ_g = (J_gᵀJ_g)⁻¹ J_gᵀ r_g` and its [`sandwich`] covariance `V_g`. Where the model is
/// right, every group points at the same values and the steps differ by their noise
/// alone; a model error (an unmodelled road texture, a mechanism the structure lacks)
/// pulls the hull's channels one way and the wheels' another, and the joint fit lands
/// between them with an interval that only knows the noise. Per parameter, with
/// `w_g = 1/V_g,kk`: `Q = Σ w_g (δ_g,k − δ̄_k)²`, `τ² = max(0, (Q − (G − 1))/(Σw − Σw²/Σw))`
/// over the G groups that have a covariance; zero with fewer than two. Gated by Cochran's
/// test of homogeneity at 5 % instead, it covered 84 % rather than 85 % on the
/// uncertainty benchmark: three groups give the test little power.
pub fn between_groups(
    jac: &DMatrix<f64>,
    residuals: &[f64],
    block: &[usize],
    group: &[usize],
) -> Vec<f64> {
    let n = jac.ncols();
    let count = group.iter().max().map_or(0, |g| g + 1);
    let steps: Vec<(DVector<f64>, DVector<f64>)> = (0..count)
        .filter_map(|g| {
            let rows: Vec<usize> = (0..group.len()).filter(|&i| group[i] == g).collect();
            if rows.len() <= n {
                return None;
            }
            let j = jac.select_rows(&rows);
            let r: Vec<f64> = rows.iter().map(|&i| residuals[i]).collect();
            let b: Vec<usize> = rows.iter().map(|&i| block[i]).collect();
            let ai = normal_inverse(&j)?;
            let (cov, _) = sandwich_with(&ai, &j, &r, &b);
            let step = &ai * (j.transpose() * DVector::from_vec(r));
            Some((step, cov.diagonal()))
        })
        .collect();
    (0..n)
        .map(|k| {
            let est: Vec<(f64, f64)> = steps
                .iter()
                .filter(|(_, v)| v[k].is_finite() && v[k] > 0.0)
                .map(|(s, v)| (s[k], 1.0 / v[k]))
                .collect();
            if est.len() < 2 {
                return 0.0;
            }
            let sw: f64 = est.iter().map(|e| e.1).sum();
            let sw2: f64 = est.iter().map(|e| e.1 * e.1).sum();
            let mean = est.iter().map(|e| e.0 * e.1).sum::<f64>() / sw;
            let q: f64 = est.iter().map(|e| e.1 * (e.0 - mean).powi(2)).sum();
            ((q - (est.len() - 1) as f64) / (sw - sw2 / sw))
                .max(0.0)
                .sqrt()
        })
        .collect()
}

/// The 1-σ spread of a value between runs beyond their own uncertainty, from the
/// difference `d` of its fits on two sets of runs with 1-σ uncertainties `sa` and `sb`:
/// the random-effects estimate τ² = max(0, (d² − sa² − sb²)/2), as E[d²] = sa² + sb² +
/// 2τ² when each run's effective value is the vehicle's plus a run effect of variance
/// τ² (a texture the logger cannot resolve raises a wheel's effective stiffness more
/// at a higher speed).
pub fn between_runs(d: f64, sa: f64, sb: f64) -> f64 {
    (0.5 * (d * d - sa * sa - sb * sb)).max(0.0).sqrt()
}

/// Interval `interval` of value `v` widened by a between-run spread `tau` (1 σ, `p`'s
/// unit): each side of the fit's own interval combined in quadrature with the [`LEVEL`]
/// normal quantile of `tau`, within `p`'s bounds; and whether the value stays identified:
/// not `at_bound`, the interval narrower than [`IDENTIFIED_WIDTH`] of the range, and its
/// refit on the other runs (`refit`, when there is one) not at a bound either. A refit
/// held by a bound says that those runs would move the value past the range the fit
/// allows: the fit's own interval, however narrow, then says what the bound does, not
/// what the data do (contact-loss twins fitted a quadratic wheel's k1 to 0.81 ± 0.3 %
/// with its refit at the bound 0.80, where the truth was 0.96).
pub fn widened(
    p: &Param,
    v: f64,
    interval: [f64; 2],
    at_bound: bool,
    tau: f64,
    refit: Option<f64>,
) -> ([f64; 2], bool) {
    let z = Normal::standard().inverse_cdf(0.5 + LEVEL / 2.0) * tau;
    let lo = (v - (v - interval[0]).hypot(z)).max(p.lo);
    let hi = (v + (interval[1] - v).hypot(z)).min(p.hi);
    let width = p.to_unit(hi) - p.to_unit(lo);
    let held = at_bound || refit.is_some_and(|r| p.at_bound(r));
    ([lo, hi], !held && width < IDENTIFIED_WIDTH)
}

#[cfg(test)]
mod tests;
