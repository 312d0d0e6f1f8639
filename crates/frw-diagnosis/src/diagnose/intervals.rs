//! The statistics of the diagnosis's intervals: the level, the block sandwich
//! covariance of a least-squares fit with coloured, correlated residuals, Student's t at
//! its degrees of freedom, and the widening by a value's spread between runs. Used by the
//! fit's parameters ([`super::fit`]) and the sensors' delays and gains
//! ([`super::compare`]).

use nalgebra::DMatrix;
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
    let n = jac.ncols();
    let m = block.iter().max().map_or(0, |b| b + 1);
    let mut g = DMatrix::<f64>::zeros(n, m);
    for (i, (&b, &r)) in block.iter().zip(residuals).enumerate() {
        for j in 0..n {
            g[(j, b)] += jac[(i, j)] * r;
        }
    }
    let s = &g * g.transpose();
    let mut a = jac.transpose() * jac;
    for k in 0..n {
        a[(k, k)] += 1e-12 * a[(k, k)].max(1e-12);
    }
    let ai = a.try_inverse()?;
    Some((&ai * s * &ai, m))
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
