//! Tests of the intervals' statistics.

use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, StandardNormal};
use statrs::distribution::{ContinuousCDF, StudentsT};

use super::{LEVEL, between_groups, between_runs, sandwich, widened};
use crate::diagnose::candidates::Param;

/// A straight-line fit y = a + b·x to data with AR(1) noise (φ = 0.9: correlated over
/// about ten samples, as a band-limited residual is): the sandwich over blocks of 100
/// samples gives 90 % intervals that hold the true slope 85–95 % of the time, where the
/// textbook s²(XᵀX)⁻¹ — the white-residual assumption — covers far less.
#[test]
fn the_block_sandwich_covers_at_its_level_under_correlated_residuals() {
    let (n, reps, phi) = (2000, 400, 0.9);
    let mut rng = ChaCha20Rng::seed_from_u64(3);
    let x: Vec<f64> = (0..n).map(|i| (i as f64 / n as f64 * 37.0).sin()).collect();
    let jac = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { x[i] });
    let block: Vec<usize> = (0..n).map(|i| i / 100).collect();
    let blocks = 20;
    let t = StudentsT::new(0.0, 1.0, (blocks - 1) as f64)
        .unwrap()
        .inverse_cdf(0.5 + LEVEL / 2.0);
    let (mut covered, mut naive) = (0, 0);
    for _ in 0..reps {
        let mut e = 0.0;
        let y: Vec<f64> = (0..n)
            .map(|i| {
                let z: f64 = StandardNormal.sample(&mut rng);
                e = phi * e + z;
                1.0 + 0.5 * x[i] + 0.1 * e
            })
            .collect();
        // least squares, then the residuals and the sandwich
        let xtx = jac.transpose() * &jac;
        let beta = xtx.clone().try_inverse().unwrap()
            * jac.transpose()
            * nalgebra::DVector::from_vec(y.clone());
        let r: Vec<f64> = (0..n).map(|i| y[i] - beta[0] - beta[1] * x[i]).collect();
        let (cov, m) = sandwich(&jac, &r, &block).unwrap();
        assert_eq!(m, blocks);
        let s = cov[(1, 1)].sqrt();
        covered += usize::from((beta[1] - 0.5).abs() <= t * s);
        let s2 = r.iter().map(|v| v * v).sum::<f64>() / (n - 2) as f64;
        let s_naive = (s2 * xtx.try_inverse().unwrap()[(1, 1)]).sqrt();
        naive += usize::from((beta[1] - 0.5).abs() <= 1.645 * s_naive);
    }
    let share = covered as f64 / reps as f64;
    let share_naive = naive as f64 / reps as f64;
    eprintln!("coverage: block sandwich {share}, white-residual {share_naive}");
    assert!(
        (0.85..=0.95).contains(&share),
        "block sandwich covers {share}"
    );
    assert!(
        share_naive < 0.6,
        "the white-residual interval covers {share_naive}"
    );
}

#[test]
fn the_spread_between_runs_is_what_their_own_uncertainty_does_not_explain() {
    // within their uncertainty: no spread
    assert_eq!(between_runs(0.1, 0.1, 0.1), 0.0);
    // d² = sa² + sb² + 2τ²
    let tau = between_runs(5.0, 1.0, 2.0);
    assert!((25.0 - 1.0 - 4.0 - 2.0 * tau * tau).abs() < 1e-12, "{tau}");
}

/// A between-run spread widens both sides in quadrature within the bounds; a value stays
/// identified only while neither it nor its refit on the other runs sits at a bound.
#[test]
fn a_value_whose_refit_stops_at_a_bound_is_not_identified() {
    let p = Param {
        key: "wheel.k1",
        unit: "factor",
        lo: 0.8,
        hi: 1.25,
        starts: vec![1.0],
        log: true,
    };
    let z = statrs::distribution::Normal::standard().inverse_cdf(0.5 + LEVEL / 2.0);
    let ([lo, hi], id) = widened(&p, 1.0, [0.99, 1.01], false, 0.02, Some(1.02));
    assert!((hi - 1.0 - 0.01f64.hypot(z * 0.02)).abs() < 1e-12, "{hi}");
    assert!((1.0 - lo - 0.01f64.hypot(z * 0.02)).abs() < 1e-12, "{lo}");
    assert!(id);
    // the same fit, its refit held by the lower bound (or within 0.5 % of the range of it)
    assert!(!widened(&p, 1.0, [0.99, 1.01], false, 0.0, Some(0.8)).1);
    assert!(!widened(&p, 1.0, [0.99, 1.01], false, 0.0, Some(0.801)).1);
    assert!(widened(&p, 1.0, [0.99, 1.01], false, 0.0, Some(0.81)).1);
    assert!(widened(&p, 1.0, [0.99, 1.01], false, 0.0, None).1);
    // held by the fit's own bound, or too wide
    assert!(!widened(&p, 0.8, [0.8, 0.81], true, 0.0, None).1);
    assert!(!widened(&p, 1.0, [0.85, 1.2], false, 0.0, None).1);
    // never past the bounds
    assert_eq!(widened(&p, 1.2, [1.19, 1.21], false, 0.1, None).0[1], 1.25);
}

/// Three groups of channels see one straight line y = a + b·x with AR(1) noise. Where
/// they agree (the model right), the intervals widened by the groups' spread cover at
/// their level (the spread of three groups' noisy estimates widens them 1.4× on average,
/// and the sandwich alone covers 84 % here: fifteen blocks estimate its own spread
/// loosely); where each group sees its own slope error (a
/// model error that the sandwich, blind to a bias the whole window shares, cannot see),
/// the block sandwich alone covers the true slope far less often, and widened by the
/// groups' spread it covers at least at its level again.
#[test]
fn the_spread_between_channel_groups_restores_coverage_under_a_model_error() {
    let (per, reps, phi) = (1500, 300, 0.9);
    let n = 3 * per;
    let mut rng = ChaCha20Rng::seed_from_u64(5);
    let x: Vec<f64> = (0..n)
        .map(|i| ((i % per) as f64 / per as f64 * 29.0 + (i / per) as f64).sin())
        .collect();
    let jac = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { x[i] });
    // a block is one stretch of time across every group, as the fit's blocks are
    let block: Vec<usize> = (0..n).map(|i| (i % per) / 100).collect();
    let group: Vec<usize> = (0..n).map(|i| i / per).collect();
    let t = StudentsT::new(0.0, 1.0, (per / 100 - 1) as f64)
        .unwrap()
        .inverse_cdf(0.5 + LEVEL / 2.0);
    let xtx_inv = (jac.transpose() * &jac).try_inverse().unwrap();
    let mut run = |bias: f64| {
        let (mut plain, mut wide, mut widening, mut flagged) = (0, 0, 0.0, 0);
        for _ in 0..reps {
            let slopes: Vec<f64> = (0..3)
                .map(|_| {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    0.5 + bias * z
                })
                .collect();
            let mut e = 0.0;
            let y: Vec<f64> = (0..n)
                .map(|i| {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    e = phi * e + z;
                    1.0 + slopes[i / per] * x[i] + 0.1 * e
                })
                .collect();
            let beta = &xtx_inv * jac.transpose() * nalgebra::DVector::from_vec(y.clone());
            let r: Vec<f64> = (0..n).map(|i| y[i] - beta[0] - beta[1] * x[i]).collect();
            let (cov, _) = sandwich(&jac, &r, &block).unwrap();
            let tau = between_groups(&jac, &r, &block, &group);
            let s = cov[(1, 1)].sqrt();
            let sw = (cov[(1, 1)] + tau[1] * tau[1]).sqrt();
            plain += usize::from((beta[1] - 0.5).abs() <= t * s);
            wide += usize::from((beta[1] - 0.5).abs() <= t * sw);
            widening += sw / s / reps as f64;
            flagged += usize::from(tau[1] > 0.0);
        }
        let share = |k: usize| k as f64 / reps as f64;
        (share(plain), share(wide), widening, share(flagged))
    };
    let (plain, wide, widening, flagged) = run(0.0);
    eprintln!(
        "right model: covers {plain} alone, {wide} widened, mean widening {widening:.3}, widened {flagged} of the time"
    );
    assert!(
        (0.85..=0.95).contains(&wide),
        "right model, widened: {wide}"
    );
    let (plain, wide, widening, flagged) = run(0.1);
    eprintln!(
        "model error: covers {plain} alone, {wide} widened, mean widening {widening:.3}, widened {flagged} of the time"
    );
    assert!(
        plain < 0.6,
        "the sandwich alone covers {plain} under a model error"
    );
    assert!(
        wide >= 0.85,
        "widened by the groups' spread it covers {wide}"
    );
}
