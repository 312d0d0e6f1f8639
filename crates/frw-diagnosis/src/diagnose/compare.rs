//! Measured against simulated: the sensor model (polarity, delay, gain, offset and drift
//! per channel) and the cost every candidate is fitted and ranked by.
//!
//! The prediction of a measured channel m from a simulated one s is
//! `p(t) = gain·s(t − delay) + offset`, on both sides after a least-squares line
//! through the scored window is taken out (a sensor's slow drift; the simulation's start
//! blended into the measurement, [`Case::prepared`]) and both are limited to the
//! analysed band. Sensor artefacts are fitted here, apart from the physics, so that a
//! sensor delay is never blamed on a damper:
//! - **polarity and coarse delay** once per channel, from the nominal model: the peak of
//!   the normalised cross-correlation over ±[`MAX_DELAY`] (FFT), kept near zero delay
//!   and positive polarity unless the far peak explains clearly more of the channel
//!   ([`coarse`]);
//! - **fine delay** within ±[`FINE_DELAY`] of the coarse one, and the gain's magnitude
//!   within [`GAIN_RANGE`] (its sign is the polarity), at every evaluation;
//! - the **offset** per run (sensors are zeroed per run). Delay, gain and polarity belong
//!   to the sensor and carry over from the fit run to the held-out one.
//!
//! The cost of a model on a run is a weighted mean of the channels' normalised
//! mean-square errors `NMSE_c = Σ (m − p)² / Σ (m − m̄)²` over the scored window. Each
//! physical group of channels (hull, suspension, wheel, load: [`Group`]) weighs the
//! same, shared equally among the group's channels, so that five load cells do not
//! outvote the one hull accelerometer and the answer does not depend on how many
//! channels of one kind were measured.
//!
//! The run prepared for comparison, with its simulations, is [`Case`] (`case.rs`); the
//! tests are in `compare/tests.rs`.

use std::ops::Range;
use std::sync::Arc;

use num_complex::Complex64;
use serde::Serialize;

pub use crate::diagnose::case::Case;
use crate::error::{Error, Result};
use frw_core::channels::Channels;

/// Widest sensor delay looked for, either way (s).
pub const MAX_DELAY: f64 = 0.5;
/// Fine delay search around the coarse delay, either way (s); also the spread of delays
/// between channels of one data logger taken as normal.
pub const FINE_DELAY: f64 = 0.01;
/// Range the magnitude of the sensor gain is kept in.
pub const GAIN_RANGE: (f64, f64) = (0.8, 1.25);

/// Physical group of a channel, for the cost's weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    /// Hull motion: bounce, pitch, and sensors on the hull.
    Hull,
    /// Suspension deflections.
    Suspension,
    /// Road-wheel motion.
    Wheel,
    /// Wheel loads.
    Load,
}

impl Group {
    /// Every group.
    pub const ALL: [Group; 4] = [Group::Hull, Group::Suspension, Group::Wheel, Group::Load];

    /// The group of channel `name`.
    pub fn of(name: &str) -> Group {
        if name.starts_with("defl_") {
            Group::Suspension
        } else if name.starts_with("wheel_") {
            Group::Wheel
        } else if name.starts_with("load_") || name.starts_with("dyn_load_") {
            Group::Load
        } else {
            Group::Hull
        }
    }
}

/// Each channel's weight in the cost (they add up to one): groups weigh the same, and a
/// group's weight is shared equally among its channels.
pub(crate) fn weights(names: &[&str]) -> Vec<f64> {
    let groups: Vec<Group> = names.iter().map(|n| Group::of(n)).collect();
    let count = |g: Group| groups.iter().filter(|&&h| h == g).count();
    let present = Group::ALL.iter().filter(|&&g| count(g) > 0).count();
    groups
        .iter()
        .map(|&g| 1.0 / (present * count(g)) as f64)
        .collect()
}

/// One sensor's artefacts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sensor {
    /// Delay of the measurement behind the motion (s).
    pub delay: f64,
    /// Gain (measured over true); negative for a sensor mounted or wired the wrong way
    /// round.
    pub gain: f64,
    /// Offset (channel unit), per run.
    pub offset: f64,
    /// Drift of the measured channel beyond the model's (channel unit per s), taken out
    /// before comparing.
    pub drift: f64,
    /// Whether the fine delay ended at the edge of its search around the coarse one.
    pub delay_at_bound: bool,
}

impl Default for Sensor {
    fn default() -> Self {
        Sensor {
            delay: 0.0,
            gain: 1.0,
            offset: 0.0,
            drift: 0.0,
            delay_at_bound: false,
        }
    }
}

impl Sensor {
    /// One sensor per channel from the comparisons of several runs: delay and gain
    /// averaged (a sensor's own, the same in every run), offset and drift the first
    /// run's (they are per run), at a bound if it was on any run.
    pub(crate) fn pooled(cmps: &[Comparison]) -> Vec<Sensor> {
        let n = cmps.len() as f64;
        let mut out = cmps[0].sensors.clone();
        for (c, s) in out.iter_mut().enumerate() {
            s.delay = cmps.iter().map(|m| m.sensors[c].delay).sum::<f64>() / n;
            s.gain = cmps.iter().map(|m| m.sensors[c].gain).sum::<f64>() / n;
            s.delay_at_bound = cmps.iter().any(|m| m.sensors[c].delay_at_bound);
        }
        out
    }
}

/// A channel's polarity and coarse delay, found once from the nominal model (see
/// `fit_stages` for when every sensor is also tried as normal).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Prior {
    /// Coarse delay (s): the centre of the fine search; zero for a normal sensor.
    pub delay: f64,
    /// +1, or −1 for a flipped sensor.
    pub polarity: f64,
}

impl Default for Prior {
    fn default() -> Self {
        Prior {
            delay: 0.0,
            polarity: 1.0,
        }
    }
}

/// `x` less the least-squares line through its samples in `w` (the whole record's line
/// taken out, fitted over `w` alone), and the line's slope (unit/s at rate `fs`).
pub(crate) fn detrend_over(x: &[f64], fs: f64, w: &Range<usize>) -> (Vec<f64>, f64) {
    let w = w.start.min(x.len())..w.end.min(x.len());
    let n = w.len() as f64;
    if n < 1.0 {
        return (x.to_vec(), 0.0);
    }
    let mid = w.start as f64 + (n - 1.0) / 2.0;
    let mean = x[w.clone()].iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for k in w {
        let u = k as f64 - mid;
        sxy += u * (x[k] - mean);
        sxx += u * u;
    }
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let out = x
        .iter()
        .enumerate()
        .map(|(k, v)| v - mean - b * (k as f64 - mid))
        .collect();
    (out, b * fs)
}

/// `x` delayed by `tau` seconds at sample rate `fs` and, with `band` = (f_lo, f_hi) in
/// Hz, limited to that band: a phase shift and a mask of its spectrum (exact for a
/// band-limited signal; the first and last few samples wrap around, which the scored
/// window leaves out).
pub(crate) fn shaped(x: &[f64], tau: f64, fs: f64, band: Option<(f64, f64)>) -> Vec<f64> {
    if tau == 0.0 && band.is_none() {
        return x.to_vec();
    }
    from_spectrum(spectrum(x), x.len(), tau, fs, band)
}

/// The spectrum of real `x`: its discrete Fourier transform at bins 0..=n/2.
pub(crate) fn spectrum(x: &[f64]) -> Vec<Complex64> {
    let (forward, _) = real_plans(x.len());
    let mut input = x.to_vec();
    let mut spec = forward.make_output_vec();
    forward
        .process(&mut input, &mut spec)
        .expect("buffers made by the plan");
    spec
}

/// The `n` samples at rate `fs` whose [`spectrum`] is `spec`, delayed by `tau` seconds
/// and limited to `band` as [`shaped`] does.
fn from_spectrum(
    mut spec: Vec<Complex64>,
    n: usize,
    tau: f64,
    fs: f64,
    band: Option<(f64, f64)>,
) -> Vec<f64> {
    let (_, inverse) = real_plans(n);
    // e^{−i·2π·f_k·τ} for k = 0..=n/2 by recurrence (one sincos, not one per bin)
    let step = Complex64::from_polar(1.0, -2.0 * std::f64::consts::PI * fs / n as f64 * tau);
    let mut rot = Complex64::new(1.0, 0.0);
    for (k, b) in spec.iter_mut().enumerate() {
        let f = k as f64 * fs / n as f64;
        if let Some((lo, hi)) = band
            && !(f >= lo && f <= hi)
        {
            *b = Complex64::new(0.0, 0.0);
        } else if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
            // the zero and Nyquist bins of a real signal stay real
            *b = Complex64::new(b.re * rot.re, 0.0);
        } else {
            *b *= rot;
        }
        rot *= step;
    }
    let mut out = inverse.make_output_vec();
    inverse
        .process(&mut spec, &mut out)
        .expect("buffers made by the plan");
    out.iter().map(|v| v / n as f64).collect()
}

type RealPlans = (
    Arc<dyn realfft::RealToComplex<f64>>,
    Arc<dyn realfft::ComplexToReal<f64>>,
);

/// Real-to-complex and complex-to-real FFT plans of length `n`, cached per thread: the
/// fits shape signals of one length thousands of times.
fn real_plans(n: usize) -> RealPlans {
    thread_local! {
        static PLANNER: std::cell::RefCell<realfft::RealFftPlanner<f64>> =
            std::cell::RefCell::new(realfft::RealFftPlanner::new());
    }
    PLANNER.with(|p| {
        let mut p = p.borrow_mut();
        (p.plan_fft_forward(n), p.plan_fft_inverse(n))
    })
}

/// `x` delayed by `tau` seconds (see [`shaped`]).
pub fn delayed(x: &[f64], tau: f64, fs: f64) -> Vec<f64> {
    shaped(x, tau, fs, None)
}

/// `x` (sampled at `fs`) low-passed at `cutoff` Hz and decimated by `q`: an anti-alias
/// filter and a data logger's lower rate. The record is mirrored first, so the spectral
/// filter sees a continuous periodic signal and the ends do not wrap into each other.
pub fn decimate(x: &[f64], q: usize, fs: f64, cutoff: f64) -> Vec<f64> {
    let mirrored: Vec<f64> = x.iter().chain(x.iter().rev()).copied().collect();
    shaped(&mirrored, 0.0, fs, Some((0.0, cutoff)))
        .into_iter()
        .take(x.len())
        .step_by(q.max(1))
        .collect()
}

/// Reach of [`halved`]'s half-band filter (samples either side of the centre).
const HALF_BAND: usize = 25;

/// [`halved`]'s filter: its centre tap, and its odd taps at ±1, ±3, …, ±[`HALF_BAND`]
/// (a half-band filter's other taps are zero; it is symmetric).
fn half_band_taps() -> &'static (f64, [f64; HALF_BAND.div_ceil(2)]) {
    static TAPS: std::sync::OnceLock<(f64, [f64; HALF_BAND.div_ceil(2)])> =
        std::sync::OnceLock::new();
    TAPS.get_or_init(|| {
        // Kaiser-windowed sinc cut at a quarter of the rate, designed for 80 dB (β = 7.86)
        // over a transition from 0.2 to 0.3 of the rate: (80 − 8)/(2.285·2π·0.1) = 50
        // taps, which give a ripple of 1.2·10⁻⁴ (78 dB)
        const BETA: f64 = 7.857;
        // the zeroth-order modified Bessel function, by its series
        let i0 = |x: f64| {
            let (mut sum, mut term) = (1.0, 1.0);
            for k in 1..40 {
                term *= (0.5 * x / k as f64).powi(2);
                sum += term;
            }
            sum
        };
        let tap = |k: usize| {
            let r = k as f64 / HALF_BAND as f64;
            let window = i0(BETA * (1.0 - r * r).sqrt()) / i0(BETA);
            let sinc =
                (0.5 * std::f64::consts::PI * k as f64).sin() / (std::f64::consts::PI * k as f64);
            sinc * window
        };
        (0.5, std::array::from_fn(|j| tap(2 * j + 1)))
    })
}

/// `x` low-passed and decimated by 2, as [`decimate`] with q = 2 but by a zero-phase
/// half-band FIR filter: flat to 1.2·10⁻⁴ up to 0.4 of the output rate (the highest
/// band edge a run is analysed to) and 78 dB down from 0.6 of it (what would fold below
/// 0.4).
/// Between them the output holds aliased content, outside any analysed band. The ends
/// are mirrored, as `decimate`'s are.
pub(crate) fn halved(x: &[f64]) -> Vec<f64> {
    let (centre, odd) = half_band_taps();
    let n = x.len();
    // mirrored about the ends (without repeating them)
    let at = |i: isize| {
        let last = n as isize - 1;
        let i = if i < 0 {
            -i
        } else if i > last {
            2 * last - i
        } else {
            i
        };
        x[i.clamp(0, last) as usize]
    };
    let padded: Vec<f64> = (-(HALF_BAND as isize)..(n + HALF_BAND) as isize)
        .map(at)
        .collect();
    (0..n)
        .step_by(2)
        .map(|i| {
            // padded[i + HALF_BAND] is x[i]
            let w = &padded[i..=i + 2 * HALF_BAND];
            let mut sum = centre * w[HALF_BAND];
            for (j, t) in odd.iter().enumerate() {
                let k = 2 * j + 1;
                sum += t * (w[HALF_BAND - k] + w[HALF_BAND + k]);
            }
            sum
        })
        .collect()
}

/// Polarity and coarse delay of measured `m` against simulated `s` (both band-limited),
/// over window `w` at rate `fs`: the normalised cross-correlation ρ(τ) over
/// |τ| ≤ [`MAX_DELAY`] by FFT. The near answer is the best positive ρ within
/// ±[`FINE_DELAY`]; the far one the largest |ρ| anywhere. The far one is taken only when
/// it explains clearly more of the channel: ρ_far² − ρ_near² > max(0.05, (1 − ρ_near²)/4)
/// (so a narrow-band channel's next peak, one period away, is never mistaken for a
/// delay). Otherwise the sensor is a normal one: zero coarse delay, positive polarity.
pub fn coarse(m: &[f64], s: &[f64], w: &Range<usize>, fs: f64) -> Prior {
    let n = m.len();
    let lmax = ((MAX_DELAY * fs).ceil() as usize).min(n / 2);
    let len = (n + lmax + 1).next_power_of_two();
    let mut a = vec![0.0; len];
    for k in w.clone() {
        a[k] = m[k];
    }
    let mut b = vec![0.0; len];
    b[..n].copy_from_slice(&s[..n]);
    let mut spec = spectrum(&a);
    for (x, y) in spec.iter_mut().zip(spectrum(&b)) {
        *x *= y.conj();
    }
    // the zero and Nyquist bins of a real signal's spectrum are real
    for k in [0, len / 2] {
        spec[k].im = 0.0;
    }
    let (_, inverse) = real_plans(len);
    let mut a = inverse.make_output_vec();
    inverse
        .process(&mut spec, &mut a)
        .expect("buffers made by the plan");
    // a[lag] = Σ_k m[k]·s[k − lag] (negative lags wrap to the end)
    let em: f64 = w.clone().map(|k| m[k] * m[k]).sum();
    let es: f64 = w.clone().map(|k| s[k] * s[k]).sum();
    let norm = (em * es).sqrt().max(1e-300) * len as f64;
    let rho = |lag: isize| -> f64 {
        let i = if lag >= 0 {
            lag as usize
        } else {
            len - (-lag) as usize
        };
        a[i] / norm
    };
    let fine = ((FINE_DELAY * fs).round() as isize).max(1);
    let lm = lmax as isize;
    let near = (-fine..=fine)
        .max_by(|&x, &y| rho(x).total_cmp(&rho(y)))
        .unwrap_or(0);
    let far = (-lm..=lm)
        .max_by(|&x, &y| rho(x).abs().total_cmp(&rho(y).abs()))
        .unwrap_or(0);
    let e_near = rho(near).max(0.0).powi(2);
    let e_far = rho(far).powi(2);
    let far_wins = e_far - e_near > 0.05f64.max(0.25 * (1.0 - e_near));
    if !far_wins {
        // a normal sensor: the fine search covers ±FINE_DELAY around zero
        return Prior::default();
    }
    let lag = far;
    let polarity = if rho(lag) < 0.0 { -1.0 } else { 1.0 };
    // parabola through |ρ| at the best lag and its neighbours
    let (y0, y1, y2) = (
        polarity * rho(lag - 1),
        polarity * rho(lag),
        polarity * rho(lag + 1),
    );
    let denom = y0 - 2.0 * y1 + y2;
    let frac = if denom < 0.0 {
        (0.5 * (y0 - y2) / denom).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    Prior {
        delay: (lag as f64 + frac) / fs,
        polarity,
    }
}

/// The delay (s) within ±[`FINE_DELAY`] of `prior`'s that best lines `s` up with `m`
/// over `w` given the polarity: the best integer lag of their cross-correlation, a
/// parabola through it and its neighbours, then the peak of the band-limited
/// correlation from there ([`refine_delay`]); and whether the best lag sat at the edge of
/// the search.
#[cfg(test)]
pub(crate) fn estimate_delay(
    m: &[f64],
    s: &[f64],
    w: &Range<usize>,
    fs: f64,
    prior: Prior,
) -> (f64, bool) {
    estimate_delay_from(m, s, w, fs, prior, &windowed_spectrum(m, w), &spectrum(s))
}

/// The [`spectrum`] of `m` over window `w` (zero outside it).
pub(crate) fn windowed_spectrum(m: &[f64], w: &Range<usize>) -> Vec<Complex64> {
    let masked: Vec<f64> = (0..m.len())
        .map(|k| if w.contains(&k) { m[k] } else { 0.0 })
        .collect();
    spectrum(&masked)
}

/// [`estimate_delay`] with `m`'s [`windowed_spectrum`] and `s`'s [`spectrum`] given.
fn estimate_delay_from(
    m: &[f64],
    s: &[f64],
    w: &Range<usize>,
    fs: f64,
    prior: Prior,
    m_spec: &[Complex64],
    s_spec: &[Complex64],
) -> (f64, bool) {
    let center = (prior.delay * fs).round() as isize;
    let lmax = (FINE_DELAY * fs).ceil() as isize;
    let corr = |lag: isize| -> f64 {
        prior.polarity
            * w.clone()
                .map(|k| {
                    let j = k as isize - lag;
                    if j < 0 || j as usize >= s.len() {
                        0.0
                    } else {
                        m[k] * s[j as usize]
                    }
                })
                .sum::<f64>()
    };
    let lags: Vec<isize> = (center - lmax - 1..=center + lmax + 1).collect();
    let c: Vec<f64> = lags.iter().map(|&l| corr(l)).collect();
    let (best, _) = (1..c.len() - 1).fold((1, f64::NEG_INFINITY), |(b, v), i| {
        if c[i] > v { (i, c[i]) } else { (b, v) }
    });
    let (a, b, d) = (c[best - 1], c[best], c[best + 1]);
    let denom = a - 2.0 * b + d;
    let frac = if denom < 0.0 {
        0.5 * (a - d) / denom
    } else {
        0.0
    };
    let at_bound = best == 1 || best == c.len() - 2;
    let start = (lags[best] as f64 + frac.clamp(-0.5, 0.5)) / fs;
    let n = s.len();
    let refined = if m.len() == n {
        refine_delay(m_spec, s_spec, n, fs, start, prior.polarity)
    } else {
        start
    };
    (refined, at_bound)
}

/// The peak of `polarity`·c(τ), c(τ) = Σ_{k∈w} m[k]·s(t_k − τ) with s(t) the band-limited
/// interpolant of `s` (what [`shaped`] delays by), found by Newton's method from
/// `start` (s) and kept within one sample of it; `a` is m's [`windowed_spectrum`] and
/// `b` s's [`spectrum`], both of length-`n` records.
///
/// c and its derivatives are sums over the cross spectrum, so the delay is exact for a
/// band-limited signal at any fraction of a sample. The parabola through the integer
/// lags that gives `start` is not: for a wheel accelerometer's broadband signal at
/// 200 Hz its vertex sits 40–370 µs from the true delay, depending on the fraction, which
/// shifts the phase of every wheel channel on the held-out run and was taken up by
/// biased fitted parameters (k1 +4 % on a noise-free twin diagnosed at its own truth).
fn refine_delay(
    a: &[Complex64],
    b: &[Complex64],
    n: usize,
    fs: f64,
    start: f64,
    polarity: f64,
) -> f64 {
    if n < 4 {
        return start;
    }
    // c(τ) = (2/n)·Σ_{0<k<n/2} Re(P_k·e^{−iω_k τ}) + the DC term, P_k = conj(A_k)·B_k
    let p: Vec<Complex64> = (1..n.div_ceil(2)).map(|k| a[k].conj() * b[k]).collect();
    let dw = 2.0 * std::f64::consts::PI * fs / n as f64;
    // (c′, c″) at τ, by a recurrence for e^{−iω_k τ}
    let slopes = |tau: f64| -> (f64, f64) {
        let step = Complex64::from_polar(1.0, -dw * tau);
        let mut r = step;
        let (mut d1, mut d2) = (0.0, 0.0);
        for (j, pk) in p.iter().enumerate() {
            let om = dw * (j + 1) as f64;
            let z = pk * r;
            // d/dτ Re(P e^{−iωτ}) = ω·Im(P e^{−iωτ}); d²/dτ² = −ω²·Re(P e^{−iωτ})
            d1 += om * z.im;
            d2 -= om * om * z.re;
            r *= step;
        }
        (polarity * d1, polarity * d2)
    };
    let (lo, hi) = (start - 1.0 / fs, start + 1.0 / fs);
    let mut tau = start;
    for _ in 0..12 {
        let (d1, d2) = slopes(tau);
        if !(d2 < 0.0) {
            return start;
        }
        let step = (-d1 / d2).clamp(-0.5 / fs, 0.5 / fs);
        tau = (tau + step).clamp(lo, hi);
        if step.abs() < 1e-4 / fs {
            break;
        }
    }
    tau
}

/// How a model's simulation compares with one run.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// The sensor model used per channel.
    pub sensors: Vec<Sensor>,
    /// Prediction of each measured channel (full run length).
    pub predicted: Vec<Vec<f64>>,
    /// NMSE per channel over the window.
    pub nmse: Vec<f64>,
    /// Each channel's weight in the cost.
    pub weights: Vec<f64>,
}

impl Comparison {
    /// The cost: the weighted mean of the channels' NMSE ([`weights`]).
    pub fn cost(&self) -> f64 {
        self.nmse
            .iter()
            .zip(&self.weights)
            .map(|(a, w)| a * w)
            .sum()
    }

    /// Residuals over the window scaled so that their sum of squares is the cost: what
    /// the least-squares fit minimises.
    pub(crate) fn scaled_residuals(&self, case: &Case) -> Vec<f64> {
        let mut out = Vec::with_capacity(case.window.len() * self.nmse.len());
        for (c, m) in case.measured.iter().enumerate() {
            let s = (self.weights[c] / case.energy[c]).sqrt();
            out.extend(case.window.clone().map(|k| {
                if case.kept(c, k) {
                    (m[k] - self.predicted[c][k]) * s
                } else {
                    0.0
                }
            }));
        }
        out
    }
}

/// The median of `v` (the upper of the middle two of an even count); 0 for none.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// What [`compare`] keeps from earlier comparisons instead of fitting it.
#[derive(Debug, Clone, Copy)]
pub enum Held<'a> {
    /// Nothing: each channel's delay is fitted near its prior's, its gain by least
    /// squares.
    Nothing,
    /// Each channel's delay (s); the gains are fitted.
    Delays(&'a [f64]),
    /// Each channel's delay and gain (from the fit run).
    Sensors(&'a [Sensor]),
}

/// [`compare`] with `held`'s delays all shifted by one delay common to every channel,
/// fitted: the median over the channels of each one's own best delay less its held
/// one. For a run placed on its course by a start found from the data, a delay that
/// every channel shares cannot be told from the placement (a start off by δ delays all
/// channels by about δ/v̄), so it is the run's, not the sensors'.
pub(crate) fn compare_shifted(case: &Case, sim: &Channels, held: Held) -> Comparison {
    let free = compare(case, sim, Held::Nothing);
    let common = |delays: &mut dyn Iterator<Item = f64>| {
        median(
            free.sensors
                .iter()
                .zip(delays)
                .map(|(s, d)| s.delay - d)
                .collect(),
        )
    };
    match held {
        Held::Nothing => free,
        Held::Delays(d) => {
            let c = common(&mut d.iter().copied());
            let shifted: Vec<f64> = d.iter().map(|x| x + c).collect();
            compare(case, sim, Held::Delays(&shifted))
        }
        Held::Sensors(sn) => {
            let c = common(&mut sn.iter().map(|s| s.delay));
            let shifted: Vec<Sensor> = sn
                .iter()
                .map(|s| Sensor {
                    delay: s.delay + c,
                    ..*s
                })
                .collect();
            compare(case, sim, Held::Sensors(&shifted))
        }
    }
}

/// Compares simulation `sim` with `case` in its band. What is not `held`, is fitted:
/// each channel's delay near its prior's, its gain by least squares, its magnitude
/// within [`GAIN_RANGE`] and its sign the prior's polarity.
pub fn compare(case: &Case, sim: &Channels, held: Held) -> Comparison {
    let run = &case.run;
    let w = &case.window;
    let mut out = Comparison {
        sensors: vec![],
        predicted: vec![],
        nmse: vec![],
        weights: case.weights.clone(),
    };
    for c in 0..run.channels.len() {
        let m = &case.measured[c];
        let (s, slope) = case.prepared(sim, c);
        let prior = case.priors[c];
        // m is band-limited, so its correlation with s is that with s's in-band part
        // one transform of s serves the delay's search and the shaping
        let s_spec = spectrum(&s);
        let (delay, delay_at_bound) = match held {
            Held::Sensors(sn) => (sn[c].delay, sn[c].delay_at_bound),
            Held::Delays(d) => (d[c], false),
            Held::Nothing => {
                estimate_delay_from(m, &s, w, run.fs, prior, &case.spectra[c], &s_spec)
            }
        };
        let sd = from_spectrum(s_spec, s.len(), delay, run.fs, Some(case.band));
        let (ssum, nk) = w
            .clone()
            .filter(|&k| case.kept(c, k))
            .fold((0.0, 0usize), |(s, n), k| (s + sd[k], n + 1));
        let sm = ssum / nk.max(1) as f64;
        let gain = match held {
            Held::Sensors(sn) => sn[c].gain,
            Held::Delays(_) | Held::Nothing => {
                let (mut sxy, mut sxx) = (0.0, 0.0);
                for k in w.clone().filter(|&k| case.kept(c, k)) {
                    sxy += (sd[k] - sm) * (m[k] - case.mean[c]);
                    sxx += (sd[k] - sm) * (sd[k] - sm);
                }
                let g = if sxx > 0.0 { sxy / sxx } else { 1.0 };
                prior.polarity * (prior.polarity * g).clamp(GAIN_RANGE.0, GAIN_RANGE.1)
            }
        };
        let offset = case.mean[c] - gain * sm;
        let p: Vec<f64> = sd.iter().map(|v| gain * v + offset).collect();
        let rss: f64 = w
            .clone()
            .filter(|&k| case.kept(c, k))
            .map(|k| (m[k] - p[k]).powi(2))
            .sum();
        out.nmse.push(rss / case.energy[c]);
        out.predicted.push(p);
        out.sensors.push(Sensor {
            delay,
            gain,
            offset,
            drift: case.slope[c] - gain * slope,
            delay_at_bound,
        });
    }
    out
}
/// The range of a channel's RMS over the nominal model's that can be physics. Below, the
/// commonest unit error: g for m/s² (×0.102). Above, nothing a unit gives under degrees
/// for rad (×57) or cm for m (×100), while physics reaches well past 8: a hull bending
/// mode makes the hull accelerometer read up to about 4.5× the rigid model, and a
/// velocity-squared wheel damper read a wheel load 8.3× the nominal model's, through
/// point samples of a 5-mm road at 200 Hz (`benches/independent.py --inputs measured`,
/// refused as a unit error at the earlier bound of 8).
pub const UNIT_RANGE: (f64, f64) = (0.125, 25.0);

/// Refuses a channel whose RMS in the compared band is far from the nominal model's
/// (outside ×[`UNIT_RANGE`]): most likely a unit error (g for m/s², mm for m, degrees
/// for rad), which the diagnosis must not read as physics.
pub(crate) fn check_units(case: &Case, sim: &Channels) -> Result<()> {
    for (c, (name, _)) in case.run.channels.iter().enumerate() {
        let (full, _) = case.simulated(sim, c);
        let s = &full[case.window.clone()];
        let sm = s.iter().sum::<f64>() / s.len() as f64;
        let ss = (s.iter().map(|v| (v - sm).powi(2)).sum::<f64>() / s.len() as f64).sqrt();
        let ms = (case.energy[c] / case.window.len() as f64).sqrt();
        let ratio = ms / ss;
        if !(UNIT_RANGE.0..=UNIT_RANGE.1).contains(&ratio) {
            let guess = [
                (1.0 / 9.81, "in g rather than m/s² (multiply by 9.81)"),
                (1000.0, "in mm rather than m (divide by 1000)"),
                (180.0 / std::f64::consts::PI, "in degrees rather than rad"),
                (0.001, "in km or kN rather than m or N"),
            ]
            .iter()
            .min_by(|a, b| {
                (ratio / a.0)
                    .ln()
                    .abs()
                    .total_cmp(&(ratio / b.0).ln().abs())
            })
            .filter(|g| (ratio / g.0).ln().abs() < 0.7)
            .map_or("in another unit or from another channel".to_string(), |g| {
                g.1.to_string()
            });
            return Err(Error::MeasuredData {
                run: case.run.label.clone(),
                reason: format!(
                    "channel `{name}` has an RMS {ratio:.3} times the nominal model's; it looks {guess}"
                ),
                hint: "give every channel in SI units as docs/model.md's dictionary says, or its unit in the measurement description".into(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;

/// Each channel's sensor delay (s) and gain with their [`intervals::LEVEL`] intervals, from
/// comparison `cmp` of `case`: the [`intervals::sandwich`] of the two-column Jacobian of the
/// prediction (its time derivative for the delay, the prediction less its offset over
/// the gain for the gain) at the residual, over the fit's blocks of
/// [`intervals::BLOCK_SECONDS`], with Student's t at their degrees of freedom.
pub(crate) fn sensor_intervals(case: &Case, cmp: &Comparison) -> Vec<([f64; 2], [f64; 2])> {
    use crate::diagnose::intervals;
    use nalgebra::DMatrix;
    let fs = case.run.fs;
    let len = ((intervals::BLOCK_SECONDS * fs).round() as usize).max(1);
    cmp.sensors
        .iter()
        .enumerate()
        .map(|(c, s)| {
            let p = &cmp.predicted[c];
            let m = &case.measured[c];
            let ks: Vec<usize> = case
                .window
                .clone()
                .filter(|&k| k > 0 && k + 1 < p.len() && case.kept(c, k))
                .collect();
            let wide = (
                [f64::NEG_INFINITY, f64::INFINITY],
                [f64::NEG_INFINITY, f64::INFINITY],
            );
            if ks.len() < 2 * len || s.gain == 0.0 {
                return wide;
            }
            let jac = DMatrix::from_fn(ks.len(), 2, |i, j| {
                let k = ks[i];
                if j == 0 {
                    // a later delay moves the prediction later: d p(t − τ)/dτ = −ṗ
                    -(p[k + 1] - p[k - 1]) * fs / 2.0
                } else {
                    (p[k] - s.offset) / s.gain
                }
            });
            let r: Vec<f64> = ks.iter().map(|&k| m[k] - p[k]).collect();
            let first = ks[0];
            let block: Vec<usize> = ks.iter().map(|&k| (k - first) / len).collect();
            let Some((cov, nb)) = intervals::sandwich(&jac, &r, &block) else {
                return wide;
            };
            let t = intervals::t_quantile(nb);
            let (hd, hg) = (
                t * cov[(0, 0)].max(0.0).sqrt(),
                t * cov[(1, 1)].max(0.0).sqrt(),
            );
            ([s.delay - hd, s.delay + hd], [s.gain - hg, s.gain + hg])
        })
        .collect()
}
