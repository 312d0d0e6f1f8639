//! The classical fixed-step fourth-order Runge–Kutta method, and its stability bound.

use num_complex::Complex64;

/// The right-hand side f(t, y) of `dy/dt = f(t, y)` over a fixed-size state: any
/// `FnMut(t, y, dy)` that writes the derivative into `dy`, or a type whose `eval` is
/// `#[inline(always)]`, so that [`rk4_step`] compiles its four stages into one body.
pub trait Rhs<const N: usize> {
    /// Writes f(t, y) into `dy`.
    fn eval(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]);
}

impl<const N: usize, F: FnMut(f64, &[f64; N], &mut [f64; N])> Rhs<N> for F {
    #[inline(always)]
    fn eval(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]) {
        self(t, y, dy);
    }
}

/// One classical RK4 step of `dy/dt = f(t, y)` over a fixed-size state, in place.
///
/// No allocation: the four stages live on the stack.
#[inline(always)]
pub fn rk4_step<const N: usize>(f: &mut impl Rhs<N>, t: f64, y: &mut [f64; N], dt: f64) {
    let mut k1 = [0.0; N];
    f.eval(t, y, &mut k1);
    rk4_step_from(f, t, y, dt, &k1);
}

/// [`rk4_step`] given its first stage `k1` = f(t, y), already evaluated (for an output
/// sample, which needs the rates at the step's start): the same step, to the bit, with
/// one evaluation fewer.
#[inline(always)]
pub fn rk4_step_from<const N: usize>(
    f: &mut impl Rhs<N>,
    t: f64,
    y: &mut [f64; N],
    dt: f64,
    k1: &[f64; N],
) {
    let mut k2 = [0.0; N];
    let mut k3 = [0.0; N];
    let mut k4 = [0.0; N];
    let mut tmp = [0.0; N];
    for i in 0..N {
        tmp[i] = y[i] + 0.5 * dt * k1[i];
    }
    f.eval(t + 0.5 * dt, &tmp, &mut k2);
    for i in 0..N {
        tmp[i] = y[i] + 0.5 * dt * k2[i];
    }
    f.eval(t + 0.5 * dt, &tmp, &mut k3);
    for i in 0..N {
        tmp[i] = y[i] + dt * k3[i];
    }
    f.eval(t + dt, &tmp, &mut k4);
    for i in 0..N {
        y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

/// RK4's amplification factor R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 for z = λ·dt.
pub(crate) fn amplification(z: Complex64) -> Complex64 {
    1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))
}

/// The stride of the coarse pass of [`max_stable_step`]'s scan.
const COARSE: usize = 40;

/// The coefficients b₀…b₈ of |R(ρ·d)|² = Σ b_m ρ^m for a direction d (|d| = 1).
fn squared_amplification(d: Complex64) -> [f64; 9] {
    const C: [f64; 5] = [1.0, 1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0];
    let mut a = [Complex64::new(0.0, 0.0); 5];
    let mut dk = Complex64::new(1.0, 0.0);
    for k in 0..5 {
        a[k] = C[k] * dk;
        dk *= d;
    }
    let mut b = [0.0; 9];
    for j in 0..5 {
        for k in 0..5 {
            b[j + k] += (a[j] * a[k].conj()).re;
        }
    }
    b
}

/// The largest step for which RK4 is stable (|R(λ·dt)| ≤ 1) on every eigenvalue `lambdas`
/// of the linearised model, with the eigenvalue that sets it. Eigenvalues with Re λ > 0
/// (an unstable model) and λ = 0 do not limit the step.
pub(crate) fn max_stable_step(lambdas: &[Complex64]) -> (f64, Complex64) {
    // Most trials are far inside the region: |R|² settles them without the hypot of |R|,
    // which decides only near the boundary (the scan was most of a short run's start-up).
    let clearly_stable = (1.0 - 1e-9) * (1.0 + 1e-12) * (1.0 + 1e-12);
    let mut best = (f64::INFINITY, Complex64::new(0.0, 0.0));
    for &lam in lambdas {
        let r = lam.norm();
        // |R(z̄)| = |R(z)|: of a conjugate pair, the one with Im λ ≥ 0 decides for both.
        if r == 0.0 || lam.re > 1e-12 * r || (lam.im < 0.0 && lambdas.contains(&lam.conj())) {
            continue;
        }
        // |R| ≤ 1 holds on [0, h*] along the ray; find h* by scanning then bisecting.
        // Along the ray z = ρ·d (|d| = 1), |R(z)|² is a real polynomial in ρ, cheap to
        // evaluate: it settles the trials far inside the region.
        let b = squared_amplification(lam / r);
        let unstable = |h: f64| {
            let rho = h * r;
            b.iter().rev().fold(0.0, |acc, &c| acc * rho + c) > clearly_stable
                && amplification(lam * h).norm() > 1.0 + 1e-12
        };
        let mut lo = 0.0;
        let mut hi = 0.0;
        let n = 4000;
        let h_at = |j: usize| 3.0 * j as f64 / (n as f64 * r);
        // The region is entered once along the ray, so a coarse pass over every 40th trial
        // finds the stretch where the fine scan's first unstable trial lies.
        let first = (COARSE..=n)
            .step_by(COARSE)
            .find(|&j| unstable(h_at(j)))
            .map_or(n + 1, |j| j + 1 - COARSE);
        for j in first..=n {
            let h = h_at(j);
            if unstable(h) {
                hi = h;
                break;
            }
            lo = h;
        }
        if first > 1 && hi > 0.0 {
            lo = lo.max(h_at(first - 1));
        }
        if hi == 0.0 {
            continue;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if unstable(mid) { hi = mid } else { lo = mid }
        }
        if lo < best.0 {
            best = (lo, lam);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn oscillator_error(dt: f64) -> f64 {
        // x'' = −ω² x, x(0)=1: exact x = cos ωt; integrate to t = 2.
        let w = 3.0;
        let mut y = [1.0, 0.0];
        let steps = (2.0 / dt).round() as usize;
        let mut f = |_t: f64, y: &[f64; 2], d: &mut [f64; 2]| {
            d[0] = y[1];
            d[1] = -w * w * y[0];
        };
        for s in 0..steps {
            rk4_step(&mut f, s as f64 * dt, &mut y, dt);
        }
        (y[0] - (w * 2.0).cos()).abs()
    }

    #[test]
    fn converges_at_fourth_order() {
        let e1 = oscillator_error(0.02);
        let e2 = oscillator_error(0.01);
        let e3 = oscillator_error(0.005);
        let o1 = (e1 / e2).log2();
        let o2 = (e2 / e3).log2();
        assert!(
            (o1 - 4.0).abs() < 0.15 && (o2 - 4.0).abs() < 0.15,
            "orders {o1} {o2}"
        );
    }

    #[test]
    fn time_dependent_forcing_is_fourth_order() {
        // y' = cos t, y(0) = 0 → sin t: checks the stage times t + dt/2, t + dt.
        let run = |dt: f64| {
            let mut y = [0.0];
            let n = (PI / dt).round() as usize;
            let mut f = |t: f64, _y: &[f64; 1], d: &mut [f64; 1]| d[0] = (3.0 * t).cos();
            for s in 0..n {
                rk4_step(&mut f, s as f64 * dt, &mut y, dt);
            }
            (y[0] - (3.0 * n as f64 * dt).sin() / 3.0).abs()
        };
        let order = (run(0.04) / run(0.02)).log2();
        assert!(order > 3.8, "{order}");
    }

    #[test]
    fn stability_bounds_of_rk4() {
        let (h, _) = max_stable_step(&[Complex64::new(-1.0, 0.0)]);
        assert!((h - 2.785_293).abs() < 1e-5, "{h}");
        let (h, _) = max_stable_step(&[Complex64::new(0.0, 10.0)]);
        assert!((h - 2.0f64.sqrt() * 2.0 / 10.0).abs() < 1e-6, "{h}");
        let (h, lam) = max_stable_step(&[Complex64::new(-1.0, 0.0), Complex64::new(-100.0, 0.0)]);
        assert!((h - 0.027_852_93).abs() < 1e-6 && lam.re == -100.0);
    }

    /// The plain scan: |R| evaluated at every trial step.
    fn reference(lam: Complex64) -> f64 {
        let r = lam.norm();
        let unstable = |h: f64| amplification(lam * h).norm() > 1.0 + 1e-12;
        let (mut lo, mut hi) = (0.0, 0.0);
        for j in 1..=4000 {
            let h = 3.0 * j as f64 / (4000.0 * r);
            if unstable(h) {
                hi = h;
                break;
            }
            lo = h;
        }
        if hi == 0.0 {
            return f64::INFINITY;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if unstable(mid) { hi = mid } else { lo = mid }
        }
        lo
    }

    #[test]
    fn the_fast_scan_gives_the_plain_scans_bound_bit_for_bit() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha20Rng::seed_from_u64(5);
        for k in 0..400 {
            // every direction of the left half-plane, the imaginary axis included
            let angle = std::f64::consts::FRAC_PI_2 * (1.0 + k as f64 / 399.0);
            let r = 10f64.powf(rng.random_range(-1.0..4.0));
            let lam = Complex64::from_polar(r, angle);
            let (h, _) = max_stable_step(&[lam, lam.conj()]);
            assert_eq!(h, reference(lam), "λ = {lam}");
        }
    }
}
