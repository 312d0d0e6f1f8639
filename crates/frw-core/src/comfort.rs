//! Whole-body vibration per ISO 2631-1:1997: the vertical frequency weighting Wk, the
//! weighted RMS a_w, VDV, MTVV, crest factor, and the comfort reactions of Annex C; and
//! the military ride criterion, absorbed power ([`AbsorbedPower`]).
//!
//! Wk is built from the standard's filter definition (Annex A, Table A.1): band limiting
//! (2-pole Butterworth high pass f1 = 0.4 Hz and low pass f2 = 100 Hz), the
//! acceleration–velocity transition (f3 = f4 = 12.5 Hz, Q4 = 0.63) and the upward step
//! (f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91). It is applied as a causal FIR: the
//! analogue filter's impulse response sampled from its exact H(j2πf) (no bilinear
//! warping, so the 100 Hz band limit is right even at fs = 200 Hz), 20 s long, by
//! overlap-save FFT blocks, so a run of any length is weighted in bounded memory.

use std::f64::consts::{FRAC_1_SQRT_2, PI};
use std::sync::{Arc, Mutex};

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The Wk frequency weighting H(j2πf) (dimensionless).
pub fn wk(f: f64) -> Complex64 {
    let s = Complex64::new(0.0, 2.0 * PI * f);
    let w = |f: f64| 2.0 * PI * f;
    let (w1, w2, w3, w4, w5, w6) = (w(0.4), w(100.0), w(12.5), w(12.5), w(2.37), w(3.35));
    let (q1, q4, q5, q6) = (FRAC_1_SQRT_2, 0.63, 0.91, 0.91);
    let hh = s * s / (s * s + s * w1 / q1 + w1 * w1);
    let hl = w2 * w2 / (s * s + s * w2 / q1 + w2 * w2);
    let ht = (1.0 + s / w3) / (1.0 + s / (q4 * w4) + s * s / (w4 * w4));
    let hs = (1.0 + s / (q5 * w5) + s * s / (w5 * w5)) / (1.0 + s / (q6 * w6) + s * s / (w6 * w6))
        * (w5 * w5 / (w6 * w6));
    hh * hl * ht * hs
}

/// Length of the Wk impulse response kept (s): the 0.4 Hz band limit decays with a time
/// constant of 0.56 s, so after 20 s the truncated tail is below e^-35.
pub const WK_MEMORY: f64 = 20.0;

/// Streaming Wk weighting: a causal FIR of the standard's analogue filter (its impulse
/// response sampled over [`WK_MEMORY`] seconds, from the exact H(j2πf)), applied by
/// overlap-save FFT blocks. Memory is O(fs·20 s), whatever the record length.
#[derive(Clone)]
pub struct WkFilter {
    design: Arc<WkDesign>,
    history: Vec<f64>,
    block: Vec<f64>,
    buf: Vec<Complex64>,
    /// The FFT's work space, made at the first block and kept: rustfft's `process`
    /// allocates (and the kernel zeroes) a fresh one on every call, which cost more than
    /// the transform itself.
    scratch: Vec<Complex64>,
}

/// The filter's design at one sample rate: the FIR's spectrum and the FFT plan, the same
/// for every filter at that rate.
///
/// One plan serves both ways: the inverse transform is taken as conj(F(conj(x))), which
/// rustfft computes bit for bit as its inverse plan does (the twiddles are conjugates),
/// and the filter keeps only real parts, which conjugation leaves alone. Planning the
/// inverse as well took the first design at 200 Hz from 0.88 to 1.04 ms.
struct WkDesign {
    taps: usize,
    spectrum: Vec<Complex64>,
    forward: Arc<dyn rustfft::Fft<f64>>,
}

impl std::fmt::Debug for WkFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WkFilter")
            .field("taps", &self.design.taps)
            .finish()
    }
}

/// How many sample rates' Wk designs [`WK_DESIGNS`] keeps.
const WK_KEPT: usize = 8;

/// Designs made so far, by sample rate: a sweep or a diagnosis makes thousands of filters
/// at a few rates, and the design (an FFT plan, the transfer function on taps + 1
/// frequencies, two transforms) costs more than a short run. At most [`WK_KEPT`] rates
/// are kept, the oldest dropped first, so that a sweep over the output rate does not grow
/// the cache without bound.
static WK_DESIGNS: Mutex<Vec<(u64, Arc<WkDesign>)>> = Mutex::new(Vec::new());

impl WkDesign {
    /// The design at `fs` Hz, made once per rate.
    fn at(fs: f64) -> Arc<WkDesign> {
        let key = fs.to_bits();
        let mut cache = WK_DESIGNS
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some((_, d)) = cache.iter().find(|(k, _)| *k == key) {
            return Arc::clone(d);
        }
        let d = Arc::new(WkDesign::new(fs));
        if cache.len() >= WK_KEPT {
            cache.remove(0);
        }
        cache.push((key, Arc::clone(&d)));
        d
    }

    fn new(fs: f64) -> WkDesign {
        let taps = ((WK_MEMORY * fs).ceil() as usize)
            .next_power_of_two()
            .max(16);
        let m = 2 * taps;
        let forward = rustfft::FftPlanner::<f64>::new().plan_fft_forward(m);
        // Impulse response: inverse FFT of H on the m-point grid, truncated to `taps`. H is
        // evaluated up to fs/2; the negative frequencies are its conjugates. The inverse
        // is conj(F(conj(H))), and only real parts are kept.
        let half: Vec<Complex64> = (0..=m / 2).map(|k| wk(k as f64 * fs / m as f64)).collect();
        let mut h: Vec<Complex64> = (0..m)
            .map(|k| {
                if k <= m / 2 {
                    half[k].conj()
                } else {
                    half[m - k]
                }
            })
            .collect();
        let mut scratch = vec![Complex64::new(0.0, 0.0); forward.get_inplace_scratch_len()];
        forward.process_with_scratch(&mut h, &mut scratch);
        let mut spectrum: Vec<Complex64> = h
            .iter()
            .enumerate()
            .map(|(i, c)| {
                if i < taps {
                    Complex64::new(c.re / m as f64, 0.0)
                } else {
                    Complex64::new(0.0, 0.0)
                }
            })
            .collect();
        forward.process_with_scratch(&mut spectrum, &mut scratch);
        for c in &mut spectrum {
            *c /= m as f64;
        }
        WkDesign {
            taps,
            spectrum,
            forward,
        }
    }
}

impl WkFilter {
    /// A filter for sample rate `fs` (Hz).
    pub fn new(fs: f64) -> Result<Self> {
        if !(fs.is_finite() && fs > 0.0) {
            return Err(Error::InvalidInput(format!(
                "comfort needs a sample rate fs > 0, got {fs}"
            )));
        }
        let design = WkDesign::at(fs);
        let taps = design.taps;
        Ok(WkFilter {
            history: vec![0.0; taps],
            block: Vec::with_capacity(taps),
            buf: vec![Complex64::new(0.0, 0.0); 2 * taps],
            scratch: Vec::new(),
            design,
        })
    }

    /// Feeds one sample; weighted samples come out in blocks through `out`, in order.
    pub fn push(&mut self, x: f64, out: &mut impl FnMut(f64)) {
        self.block.push(x);
        if self.block.len() == self.design.taps {
            self.flush_block(self.design.taps, out);
        }
    }

    /// Emits the weighted samples still buffered (the record is taken as zero after its end
    /// only for the filter's memory, never as extra output).
    pub fn finish(&mut self, out: &mut impl FnMut(f64)) {
        let n = self.block.len();
        if n > 0 {
            self.block.resize(self.design.taps, 0.0);
            self.flush_block(n, out);
        }
    }

    fn flush_block(&mut self, emit: usize, out: &mut impl FnMut(f64)) {
        let d = &*self.design;
        let taps = d.taps;
        self.scratch.resize(
            d.forward.get_inplace_scratch_len(),
            Complex64::new(0.0, 0.0),
        );
        for (b, v) in self
            .buf
            .iter_mut()
            .zip(self.history.iter().chain(&self.block))
        {
            *b = Complex64::new(*v, 0.0);
        }
        d.forward
            .process_with_scratch(&mut self.buf, &mut self.scratch);
        // the inverse as conj(F(conj(B·H))): the real parts kept are the inverse's
        for (b, h) in self.buf.iter_mut().zip(&d.spectrum) {
            *b = (*b * h).conj();
        }
        d.forward
            .process_with_scratch(&mut self.buf, &mut self.scratch);
        for c in &self.buf[taps..taps + emit] {
            out(c.re);
        }
        self.history.copy_from_slice(&self.block);
        self.block.clear();
    }
}

/// Applies Wk to an acceleration record `acc` (m/s²) sampled at `fs` (Hz).
pub fn weight(acc: &[f64], fs: f64) -> Result<Vec<f64>> {
    check_record(acc, fs)?;
    let mut f = WkFilter::new(fs)?;
    let mut out = Vec::with_capacity(acc.len());
    for &a in acc {
        f.push(a, &mut |y| out.push(y));
    }
    f.finish(&mut |y| out.push(y));
    Ok(out)
}

fn check_record(acc: &[f64], fs: f64) -> Result<()> {
    if acc.len() < 2 || !(fs > 0.0) {
        return Err(Error::InvalidInput(format!(
            "comfort needs at least 2 samples and fs > 0 (got {} samples, fs = {fs})",
            acc.len()
        )));
    }
    if let Some(i) = acc.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidInput(format!(
            "acceleration sample {i} is not finite"
        )));
    }
    Ok(())
}

/// Running ISO 2631-1 figures of a weighted record: Σa², Σa⁴, peak, and the 1 s running
/// mean square (ring buffer) for MTVV.
#[derive(Debug, Clone)]
struct Dose {
    fs: f64,
    n: u64,
    sum2: f64,
    sum4: f64,
    peak: f64,
    ring: Vec<f64>,
    window: f64,
    best: f64,
}

impl Dose {
    fn new(fs: f64) -> Self {
        let win = (fs.round() as usize).max(1);
        Dose {
            fs,
            n: 0,
            sum2: 0.0,
            sum4: 0.0,
            peak: 0.0,
            ring: vec![0.0; win],
            window: 0.0,
            best: 0.0,
        }
    }

    fn add(&mut self, a: f64) {
        let a2 = a * a;
        let slot = (self.n % self.ring.len() as u64) as usize;
        self.window += a2 - self.ring[slot];
        self.ring[slot] = a2;
        self.n += 1;
        self.sum2 += a2;
        self.sum4 += a2 * a2;
        self.peak = self.peak.max(a.abs());
        if self.n >= self.ring.len() as u64 {
            self.best = self.best.max(self.window);
        }
    }

    /// The figures, with the record's absorbed power `absorbed_power` (W).
    fn comfort(&self, absorbed_power: f64) -> Comfort {
        let n = self.n.max(1) as f64;
        let dt = 1.0 / self.fs;
        let a_w = (self.sum2 / n).sqrt();
        let vdv = (self.sum4 * dt).powf(0.25);
        let win = self.ring.len().min(self.n.max(1) as usize) as f64;
        let best = if self.n >= self.ring.len() as u64 {
            self.best
        } else {
            self.window
        };
        let mtvv = (best.max(0.0) / win).sqrt();
        let ratio = |x: f64| if a_w > 0.0 { x / a_w } else { 0.0 };
        Comfort {
            a_w,
            vdv,
            mtvv,
            crest_factor: ratio(self.peak),
            mtvv_ratio: ratio(mtvv),
            vdv_ratio: ratio(vdv / (n * dt).powf(0.25)),
            reaction: reaction(a_w),
            absorbed_power,
        }
    }
}

/// Streaming ISO 2631-1 evaluation of one acceleration signal: memory independent of the
/// record's length.
#[derive(Debug)]
pub struct Meter {
    filter: WkFilter,
    dose: Dose,
    power: AbsorbedPower,
    samples: u64,
}

impl Meter {
    /// A meter for sample rate `fs` (Hz).
    pub fn new(fs: f64) -> Result<Self> {
        Ok(Meter {
            filter: WkFilter::new(fs)?,
            dose: Dose::new(fs),
            power: AbsorbedPower::new(fs)?,
            samples: 0,
        })
    }

    /// Adds one acceleration sample (m/s²).
    pub fn push(&mut self, a: f64) {
        self.samples += 1;
        self.power.push(a);
        let dose = &mut self.dose;
        self.filter.push(a, &mut |y| dose.add(y));
    }

    /// The figures of everything pushed.
    pub fn finish(mut self) -> Result<Comfort> {
        if self.samples < 2 {
            return Err(Error::InvalidInput(format!(
                "comfort needs at least 2 samples, got {}",
                self.samples
            )));
        }
        let dose = &mut self.dose;
        self.filter.finish(&mut |y| dose.add(y));
        Ok(self.dose.comfort(self.power.power()))
    }
}

/// Vertical acceleration (m/s²) of the hull at `x` m ahead of the centre of mass:
/// z̈_b + x·θ̈ (small angles).
pub fn point_acceleration(body_acc: &[f64], pitch_acc: &[f64], x: f64) -> Vec<f64> {
    body_acc
        .iter()
        .zip(pitch_acc)
        .map(|(a, p)| a + x * p)
        .collect()
}

/// ISO 2631-1 figures of one acceleration record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comfort {
    /// Frequency-weighted RMS a_w (m/s²).
    pub a_w: f64,
    /// Vibration dose value (∫a_w⁴ dt)^(1/4) (m/s^1.75).
    pub vdv: f64,
    /// Maximum transient vibration value: the largest 1 s running RMS (m/s²).
    pub mtvv: f64,
    /// Peak |a_w| / a_w.
    pub crest_factor: f64,
    /// MTVV / a_w (the standard's basic method suffices while below 1.5).
    pub mtvv_ratio: f64,
    /// VDV / (a_w·T^(1/4)) (the standard's basic method suffices while below 1.75).
    pub vdv_ratio: f64,
    /// Annex C reaction, e.g. "a little uncomfortable".
    pub reaction: String,
    /// Absorbed power (W), the military ride criterion ([`AbsorbedPower`]; 6 W is the
    /// usual limit at the driver's seat).
    pub absorbed_power: f64,
}

/// The comfort reactions of ISO 2631-1 Annex C for a weighted RMS (m/s²); the standard's
/// ranges overlap, and so may the answer ("a / b").
pub fn reaction(a_w: f64) -> String {
    const BANDS: [(f64, f64, &str); 6] = [
        (0.0, 0.315, "not uncomfortable"),
        (0.315, 0.63, "a little uncomfortable"),
        (0.5, 1.0, "fairly uncomfortable"),
        (0.8, 1.6, "uncomfortable"),
        (1.25, 2.5, "very uncomfortable"),
        (2.0, f64::INFINITY, "extremely uncomfortable"),
    ];
    BANDS
        .iter()
        .filter(|(lo, hi, _)| a_w >= *lo && a_w < *hi)
        .map(|b| b.2)
        .collect::<Vec<_>>()
        .join(" / ")
}

/// Feet per metre: the absorbed-power filter takes ft/s².
pub const FT_PER_M: f64 = 3.280_839_895;

/// The absorbed-power filter's transfer function,
/// `H(s) = 14.5·s·(s + 44) / ((s + 63)·(s² + 24·s + 750))` with s in rad/s, from vertical
/// acceleration in ft/s² to a signal whose mean square is the absorbed power in W.
///
/// Provenance: the absorbed-power method of Pradko & Lee (SAE 660139, 1966) and Lins
/// (1972), as used by NRMM and the US Army WES/TACOM ride tests; none of those texts is
/// reachable here. This is the one complete public definition found, Project Chrono's
/// `ChAbsorbedPowerVertical` (`src/chrono/utils/ChFilters.cpp`, "WES Ride- and Shock
/// Performance"), which cites no source itself (`docs/ride-criteria.md`).
pub fn absorbed_power_h(f: f64) -> Complex64 {
    let s = Complex64::new(0.0, 2.0 * PI * f);
    14.5 * s * (s + 44.0) / ((s + 63.0) * (s * s + 24.0 * s + 750.0))
}

/// Streaming absorbed power of a vertical acceleration (m/s²): the record in ft/s²
/// through [`absorbed_power_h`] discretised by the bilinear (Tustin) transform without
/// prewarping, as Chrono does, and P (W) the mean square of the output.
///
/// The filter has a zero at s = 0, so a constant offset (1 g) does not count: the first
/// sample is taken as the level the input held before the record (the filter starts in
/// its steady state there) instead of a step from zero. Chrono instead ramps the input
/// in over 0.2–0.5 s, which reads 0.6–0.8 % lower on a 60 s sine. The bilinear
/// transform's frequency warping is below 0.2 % in frequency up to 10 Hz at 1 kHz and
/// below 0.9 % at 200 Hz; Chrono asks for ≥ 250 Hz.
#[derive(Debug, Clone)]
pub struct AbsorbedPower {
    b: [f64; 4],
    a: [f64; 4],
    z: [f64; 3],
    x0: Option<f64>,
    sum: f64,
    n: u64,
}

impl AbsorbedPower {
    /// A filter for sample rate `fs` (Hz).
    pub fn new(fs: f64) -> Result<Self> {
        if !(fs > 0.0 && fs.is_finite()) {
            return Err(Error::InvalidInput(format!(
                "absorbed power needs a sample rate > 0 Hz, got {fs}"
            )));
        }
        // N(s) and D(s), ascending powers of s
        let num = [0.0, 14.5 * 44.0, 14.5, 0.0];
        let den = [63.0 * 750.0, 63.0 * 24.0 + 750.0, 63.0 + 24.0, 1.0];
        let (b, a) = (bilinear(&num, fs), bilinear(&den, fs));
        Ok(AbsorbedPower {
            b: b.map(|v| v / a[0]),
            a: a.map(|v| v / a[0]),
            z: [0.0; 3],
            x0: None,
            sum: 0.0,
            n: 0,
        })
    }

    /// Adds one acceleration sample (m/s²); returns the filter's output (W^½).
    pub fn push(&mut self, acc: f64) -> f64 {
        let x0 = *self.x0.get_or_insert(acc);
        let x = (acc - x0) * FT_PER_M;
        // transposed direct form II
        let y = self.b[0] * x + self.z[0];
        self.z[0] = self.b[1] * x - self.a[1] * y + self.z[1];
        self.z[1] = self.b[2] * x - self.a[2] * y + self.z[2];
        self.z[2] = self.b[3] * x - self.a[3] * y;
        self.sum += y * y;
        self.n += 1;
        y
    }

    /// Absorbed power of everything pushed (W).
    pub fn power(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.sum / self.n as f64
        }
    }
}

/// The bilinear transform s = c·(1 − z⁻¹)/(1 + z⁻¹), c = 2·fs, of a cubic in s given by
/// ascending coefficients `p`: the coefficients of z⁻⁰…z⁻³ of p(s)·(1 + z⁻¹)³.
fn bilinear(p: &[f64; 4], fs: f64) -> [f64; 4] {
    let c = 2.0 * fs;
    let mul = |x: &[f64; 4], y: [f64; 2]| -> [f64; 4] {
        let mut out = [0.0; 4];
        for i in 0..4 {
            out[i] += x[i] * y[0];
            if i + 1 < 4 {
                out[i + 1] += x[i] * y[1];
            }
        }
        out
    };
    let mut out = [0.0; 4];
    for (k, &pk) in p.iter().enumerate() {
        let mut term = [pk * c.powi(k as i32), 0.0, 0.0, 0.0];
        for _ in 0..k {
            term = mul(&term, [1.0, -1.0]);
        }
        for _ in k..3 {
            term = mul(&term, [1.0, 1.0]);
        }
        for i in 0..4 {
            out[i] += term[i];
        }
    }
    out
}

/// Absorbed power (W) of a vertical acceleration record (m/s²) at `fs` Hz
/// ([`AbsorbedPower`]).
pub fn absorbed_power(acc: &[f64], fs: f64) -> Result<f64> {
    check_record(acc, fs)?;
    let mut p = AbsorbedPower::new(fs)?;
    for &a in acc {
        p.push(a);
    }
    Ok(p.power())
}

/// Standard gravity (m/s²), for accelerations in g.
pub const G0: f64 = 9.806_65;

/// A Butterworth low-pass of even order as biquads, by the bilinear transform without
/// prewarping (Chrono's `ChButterworth_Lowpass`): section k of n has
/// `H(s) = ω_c² / (s² + q_k·ω_c·s + ω_c²)`, `q_k = −2·cos(π·(2k + n − 1)/(2n))`.
#[derive(Debug, Clone)]
struct Butterworth {
    /// b0, b1, b2, a1, a2 of each section.
    coef: Vec<[f64; 5]>,
    /// u[n−1], u[n−2], y[n−1], y[n−2] of each section.
    hist: Vec<[f64; 4]>,
}

impl Butterworth {
    fn new(poles: usize, fs: f64, fc: f64) -> Self {
        let (t, wc) = (1.0 / fs, 2.0 * PI * fc);
        let w2 = wc * wc * t * t;
        let coef = (1..=poles / 2)
            .map(|k| {
                let q = -2.0 * (PI * (2 * k + poles - 1) as f64 / (2 * poles) as f64).cos();
                let a0 = w2 + 2.0 * q * wc * t + 4.0;
                [
                    w2 / a0,
                    2.0 * w2 / a0,
                    w2 / a0,
                    (2.0 * w2 - 8.0) / a0,
                    (w2 - 2.0 * q * wc * t + 4.0) / a0,
                ]
            })
            .collect::<Vec<_>>();
        Butterworth {
            hist: vec![[0.0; 4]; coef.len()],
            coef,
        }
    }

    fn filter(&mut self, mut u: f64) -> f64 {
        for (c, h) in self.coef.iter().zip(&mut self.hist) {
            let y = c[0] * u + c[1] * h[0] + c[2] * h[1] - c[3] * h[2] - c[4] * h[3];
            *h = [u, h[0], y, h[2]];
            u = y;
        }
        u
    }
}

/// The NRMM shock criterion's seat acceleration, as Project Chrono's shock demos compute
/// it (`ChISO2631_Shock_SeatCushionLogger::GetLegacyAz`, `src/chrono/utils/ChFilters.cpp`,
/// reported there as "Traditional NRMM Method: Maximum Vertical Seat Acceleration"
/// against 2.5 g): the vertical seat acceleration through a 4-pole Butterworth low-pass
/// at 75 Hz (Chrono's anti-alias stage) and a 4-pole one at 30 Hz, in g; the criterion
/// is its largest (upward) value. Both filters are bilinear without prewarping, so a
/// rate of 500 Hz or more keeps their corners within 10 % (Chrono logs at its
/// integration step).
#[derive(Debug, Clone)]
pub struct ShockFilter {
    anti_alias: Butterworth,
    legacy: Butterworth,
}

impl ShockFilter {
    /// A filter for sample rate `fs` (Hz).
    pub fn new(fs: f64) -> Result<Self> {
        if !(fs > 0.0 && fs.is_finite()) {
            return Err(Error::InvalidInput(format!(
                "the shock filter needs a sample rate > 0 Hz, got {fs}"
            )));
        }
        Ok(ShockFilter {
            anti_alias: Butterworth::new(4, fs, 75.0),
            legacy: Butterworth::new(4, fs, 30.0),
        })
    }

    /// Filters one vertical acceleration sample (m/s²) → g.
    pub fn push(&mut self, acc: f64) -> f64 {
        self.legacy.filter(self.anti_alias.filter(acc)) / G0
    }
}

/// The shock criterion of a vertical seat acceleration record (m/s²) at `fs` Hz: the
/// largest value of [`ShockFilter`]'s output (g) and its sample index.
pub fn shock_peak(acc: &[f64], fs: f64) -> Result<(f64, usize)> {
    check_record(acc, fs)?;
    let mut f = ShockFilter::new(fs)?;
    Ok(acc
        .iter()
        .map(|&a| f.push(a))
        .enumerate()
        .fold(
            (f64::NEG_INFINITY, 0),
            |(m, k), (i, y)| if y > m { (y, i) } else { (m, k) },
        ))
}

/// Evaluates a vertical acceleration record (m/s²) at `fs` Hz (the same arithmetic as a
/// [`Meter`] fed sample by sample).
pub fn evaluate(acc: &[f64], fs: f64) -> Result<Comfort> {
    check_record(acc, fs)?;
    let mut m = Meter::new(fs)?;
    for &a in acc {
        m.push(a);
    }
    m.finish()
}

/// Where a comfort limit is first reached along the swept speeds.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Crossing {
    /// Already reached at the slowest swept speed: the ride-limited speed is below the range.
    BelowRange,
    /// Reached at this speed (m/s), by linear interpolation between swept speeds.
    At(f64),
    /// Not reached at the fastest swept speed.
    NotReached,
}

/// The speed (m/s) at which `a_w(speed)` first reaches `limit` (speeds ascending).
pub fn crossing(speeds: &[f64], a_w: &[f64], limit: f64) -> Crossing {
    if a_w.first().is_some_and(|&a| a >= limit) {
        return Crossing::BelowRange;
    }
    speeds
        .windows(2)
        .zip(a_w.windows(2))
        .find_map(|(s, a)| {
            (a[0] < limit && a[1] >= limit)
                .then(|| s[0] + (limit - a[0]) / (a[1] - a[0]) * (s[1] - s[0]))
        })
        .map_or(Crossing::NotReached, Crossing::At)
}

#[cfg(test)]
mod tests;
