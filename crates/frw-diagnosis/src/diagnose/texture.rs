//! The floor the measured road's resolution leaves: what road texture finer than the
//! measured road resolves would do to each channel.
//!
//! A measured road is known up to about 0.4 of the rate it was recorded at (in
//! wavenumber, n_c = 0.4·f_s/v). The vehicle drives over the road's finer texture all the
//! same, and through the wheels' nonlinear stiffness and the suspension that texture
//! also reaches the analysed band: a response no road-driven prediction can carry, that
//! follows the model's states and is shared by the channels the wheels drive. It is
//! neither sensor noise nor a mechanism the model lacks. Its size is estimated with the
//! model itself: the road is extended above n_c with random-phase texture continuing the
//! measured road's own spectrum at the ISO 8608 slope G(n) ∝ n⁻², up to the run's
//! Nyquist frequency (the model's outputs are sampled at the run's rate: finer texture
//! would alias into the band, as no logger lets it), the
//! model is driven over [`REALISATIONS`] such roads, and each channel's band-limited
//! difference from the plain run, over its measured energy, is its texture floor (NMSE
//! units). What the residual tests find on a channel counts only above a multiple of it.

use std::sync::Arc;

use num_complex::Complex64;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;

use crate::diagnose::candidates::Structure;
use crate::diagnose::compare::{Case, Held, compare};
use crate::diagnose::fit::{Fitted, shifted};
use crate::diagnose::measured::RoadInput;
use crate::error::Result;
use frw_core::channels::Channels;
use frw_core::road::Profile;
use frw_core::scenario::Scenario;
use frw_core::spectra::welch;

/// Texture roads the floor is averaged over.
pub const REALISATIONS: usize = 2;

/// ISO 8608's waviness w of the texture (G(n) ∝ n^−w): the standard road's.
pub const WAVINESS: f64 = 2.0;

/// The waviness measured roads span (1.7–3.3, by road design), taken as a 90 % range:
/// the texture's slope beyond the measured road is not measured, and a road with less
/// short-wave texture (a larger w) moves the values less.
pub const WAVINESS_RANGE: (f64, f64) = (1.7, 3.3);

/// Standard deviations from the middle to either end of a 90 % range (normal quantile).
const RANGE_Z: f64 = 1.645;

/// `road` with random-phase texture (seeded by `seed`) added between wavenumbers `n_c`
/// and `n_max` (cycles/m), its level continuing the road's own spectrum just below n_c
/// (referred to n_c at slope n⁻²) at slope n^−`w`.
pub(crate) fn textured(road: &Profile, n_c: f64, n_max: f64, w: f64, seed: u64) -> Result<Profile> {
    let dx = road.dx();
    let psd = welch(road.z(), 1.0 / dx, (road.z().len() / 8).clamp(16, 8192))?;
    // the road's level just below n_c, referred to n_c at slope n^-2
    let (lo, hi) = (0.5 * n_c, 0.9 * n_c);
    let picked: Vec<f64> = psd
        .f
        .iter()
        .zip(&psd.p)
        .filter(|(f, _)| **f >= lo && **f <= hi)
        .map(|(f, p)| p * (f / n_c).powi(2))
        .collect();
    if picked.is_empty() || n_c >= 0.5 / dx {
        return Ok(road.clone());
    }
    let g_c = picked.iter().sum::<f64>() / picked.len() as f64;
    with_random(road, seed, |f| {
        if f < n_c || f > n_max {
            0.0
        } else {
            g_c * (n_c / f).powf(w)
        }
    })
}

/// `road` with a random-phase realisation (seeded by `seed`) of the one-sided spatial
/// PSD `g(n)` (m²/(cycles/m), n in cycles/m) added, up to the road's Nyquist wavenumber.
pub(crate) fn with_random(road: &Profile, seed: u64, g: impl Fn(f64) -> f64) -> Result<Profile> {
    let (dx, z) = (road.dx(), road.z());
    let n = z.len();
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    let dn = 1.0 / (n as f64 * dx);
    let mut spec = vec![Complex64::new(0.0, 0.0); n];
    for k in 1..n.div_ceil(2) {
        let level = g(k as f64 * dn);
        if !(level > 0.0) {
            continue;
        }
        // one-sided G(n): amplitude of a bin sqrt(2 G dn), split over ±k
        let amp = (2.0 * level * dn).sqrt() * n as f64 / 2.0;
        let phase = 2.0 * std::f64::consts::PI * rng.random::<f64>();
        let c = Complex64::from_polar(amp, phase);
        spec[k] = c;
        spec[n - k] = c.conj();
    }
    rustfft::FftPlanner::<f64>::new()
        .plan_fft_inverse(n)
        .process(&mut spec);
    let zt: Vec<f64> = z
        .iter()
        .zip(&spec)
        .map(|(a, b)| a + b.re / n as f64)
        .collect();
    Ok(Profile::new(road.x_start(), dx, zt)?)
}

/// One draw (seeded by `seed`) of what the vehicle drove over and `case`'s measured road
/// does not hold: texture beyond the road's resolution `n_c` up to `n_max` (cycles/m),
/// and, where the road channel's error was found ([`crate::diagnose::inputs`]), what its
/// Wiener estimate misses below n_c. With an error found, the texture continues the
/// channel's fitted road spectrum (not the estimate's, which the Wiener gain lowers
/// towards n_c) from n_c at waviness `w`, by default the fitted one; without, the road's
/// spectrum just below n_c at `w`, by default the standard one.
fn unmeasured(case: &Case, n_c: f64, n_max: f64, w: Option<f64>, seed: u64) -> Result<Profile> {
    let Some(e) = case.run.road_error else {
        return textured(&case.road, n_c, n_max, w.unwrap_or(WAVINESS), seed);
    };
    // temporal PSDs at the run's mean speed, as spatial ones: G(n) = v·S(n·v)
    let (lo, hi) = case.run.speed_range();
    let v = (0.5 * (lo + hi)).max(0.1);
    let w = w.unwrap_or(e.waviness);
    let at_c = e.signal(n_c * v);
    with_random(&case.road, seed, |n| {
        if n < n_c {
            v * e.error_psd(n * v)
        } else if n <= n_max {
            v * at_c * (n / n_c).powf(-w)
        } else {
            0.0
        }
    })
}

/// Each channel's texture floor on `case` under scenario `sc`, whose plain simulation on
/// the case is `plain` (NMSE units; zeros when a simulation fails), with what a road
/// estimated from the channels leaves when the model is right ([`Case::road_floor`]).
pub(crate) fn floor(case: &Case, sc: &Scenario, plain: &Channels) -> Vec<f64> {
    let m = case.measured.len();
    let zeros = vec![0.0; m];
    let (n_c, hi) = resolved(case);
    // up to the run's Nyquist frequency at its fastest: the model's outputs are sampled at
    // the run's rate, and texture beyond would alias into the band, as no logger's
    // anti-alias filter lets it
    let n_max = 0.5 * case.run.fs / hi.max(0.1);
    let w = case.window.clone();
    let mut out = vec![0.0; m];
    for seed in 0..REALISATIONS as u64 {
        let Ok(road) = unmeasured(case, n_c, n_max, None, 1000 + seed) else {
            return zeros;
        };
        let Ok(sim) = case.simulate_on(sc, Arc::new(road)) else {
            return zeros;
        };
        for (c, o) in out.iter_mut().enumerate() {
            let (a, _) = case.simulated(plain, c);
            let (b, _) = case.simulated(&sim, c);
            let e: f64 = w.clone().map(|k| (a[k] - b[k]).powi(2)).sum();
            *o += e / case.energy[c] / REALISATIONS as f64;
        }
    }
    // a road estimated from the channels misses what the estimate leaves
    for (o, r) in out.iter_mut().zip(&case.road_floor) {
        *o += r;
    }
    out
}

/// The wavenumber up to which `case`'s road is measured (cycles/m: 0.4 of its rate at
/// its mean speed, or a course's own resolution where that is coarser: its spacing's,
/// or its profilometer's footprint's), and its fastest speed (m/s).
fn resolved(case: &Case) -> (f64, f64) {
    let (lo, hi) = case.run.speed_range();
    let sampled = 0.4 * case.run.fs / (0.5 * (lo + hi)).max(0.1);
    let n_c = match &case.run.road {
        RoadInput::Course { course, .. } => sampled.min(course.resolution()),
        RoadInput::Sampled { .. } | RoadInput::Unknown => sampled,
    };
    (n_c, hi)
}

/// Finest road wavenumber the texture is taken to reach (cycles/m): the nominal
/// scenario's own road resolution, 1/(2·`road.dx`), the finest its synthetic roads carry
/// (20 cycles/m at the default 25 mm).
fn finest(nominal: &Scenario) -> f64 {
    0.5 / nominal.road.dx.max(1e-6)
}

/// Fit `f` of `st` (from `nominal`) on `cases` with the share of its values that the
/// road's unmeasured texture explains taken out, and the simulations it took.
///
/// A fit on the measured road finds the values that reproduce the runs without the
/// texture beyond the road's resolution n_c; through a nonlinear wheel law the texture
/// moves the static deflection and the mean stiffness (a quadratic wheel's k1 came out
/// 4–7 % high on twins driven over a 25 mm road and logged at 200 Hz, and 0.1 % once
/// their roads held nothing beyond n_c). The vehicle's values, which the corrected
/// scenario drives its own synthetic roads with, are those fitted on the measured road
/// with that texture added. To first order they are the fitted values moved by
/// `(JᵀJ)⁻¹Jᵀ·Δ`, Δ the prediction's change when what the measured road does not hold
/// ([`unmeasured`]) is added: texture continuing the road's spectrum from n_c up to
/// [`finest`] (at the standard slope [`WAVINESS`], or at the road channel's fitted one
/// where its error was found) and, below n_c, the error the channel's Wiener estimate
/// still carries (the model's outputs taken at a rate that resolves it and
/// anti-aliased, as the logger's were), averaged over [`REALISATIONS`] draws. The runs
/// drove over one unknown texture and one channel error, so the spread of one draw's
/// shift widens the intervals (that is how the road channel's noise reaches them: it
/// moves the values at random, not on average), and so does the shift between the ends
/// of [`WAVINESS_RANGE`] (the texture's slope beyond n_c is extrapolated, not
/// measured), as one more σ over 2·1.645 of it. A linear model moves on average by
/// nothing: texture beyond the band reaches the band only through a nonlinearity. `f`
/// itself when a simulation fails.
pub(crate) fn corrected(
    st: &Structure,
    nominal: &Scenario,
    cases: &[Case],
    f: &Fitted,
) -> (Fitted, usize) {
    let sc = st.scenario(nominal, &f.values);
    let n_max = finest(nominal);
    let w = 1.0 / (cases.len() as f64).sqrt();
    // the realisations at the road's waviness (the channel's fitted one where its error
    // was found, else the standard), and the first one's phases at each end of the
    // waviness range
    let standard: Vec<(Option<f64>, u64)> =
        (0..REALISATIONS as u64).map(|k| (None, 2000 + k)).collect();
    let ends = [
        (Some(WAVINESS_RANGE.0), 2000),
        (Some(WAVINESS_RANGE.1), 2000),
    ];
    let mut deltas = vec![Vec::new(); REALISATIONS];
    let mut range: [Vec<f64>; 2] = Default::default();
    let mut sims = 0;
    for case in cases {
        let (n_c, hi) = resolved(case);
        if n_c >= n_max {
            return (f.clone(), sims);
        }
        // the outputs' rate that resolves the texture at the run's fastest
        let q = ((n_max * hi / (0.4 * case.run.fs)).ceil() as usize).clamp(1, 8);
        let residuals = |sim: &Channels| {
            compare(case, sim, Held::Nothing)
                .scaled_residuals(case)
                .into_iter()
                .map(|r| r * w)
                .collect::<Vec<f64>>()
        };
        let Ok(plain) = case.simulate_filtered(&sc, case.road.clone(), q) else {
            return (f.clone(), sims);
        };
        sims += 1;
        let base = residuals(&plain);
        let textures = standard.iter().chain(&ends);
        for (d, &(wav, seed)) in deltas.iter_mut().chain(range.iter_mut()).zip(textures) {
            let Ok(road) = unmeasured(case, n_c, n_max, wav, seed) else {
                return (f.clone(), sims);
            };
            let Ok(sim) = case.simulate_filtered(&sc, Arc::new(road), q) else {
                return (f.clone(), sims);
            };
            sims += 1;
            // the textured model's prediction less the plain one's: r_plain − r_textured
            d.extend(base.iter().zip(residuals(&sim)).map(|(a, b)| a - b));
        }
    }
    // the range is a 90 % one: the shift's σ is its span over 2·1.645
    let systematic = (&range, 1.0 / (2.0 * RANGE_Z));
    match shifted(st, nominal, cases, f, &deltas, systematic) {
        Some((g, n)) => (g, sims + n),
        None => (f.clone(), sims),
    }
}
