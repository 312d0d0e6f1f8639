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
//! overlap-save FFT blocks, so a run of any length is weighted in bounded memory
//! ([`AnalogFir`]). Absorbed power is made digital the same way by default
//! ([`PowerFilter::Exact`]), or by Chrono's bilinear transform ([`PowerFilter::Bilinear`]).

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

/// Length of the absorbed-power impulse response kept (s): its slowest poles, the pair of
/// s² + 24·s + 750, decay as e^(−12·t), so after 2 s the truncated tail is below e^-24.
pub const POWER_MEMORY: f64 = 2.0;

/// An analogue filter of this module, applied by [`AnalogFir`] from its exact H(j2πf).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Response {
    /// The ISO 2631-1 Wk weighting ([`wk`]), dimensionless.
    Wk,
    /// The absorbed-power filter ([`absorbed_power_h`]), ft/s² → W^½.
    AbsorbedPower,
}

impl Response {
    /// The response the FIR is cut from at `f` Hz, sampled at `fs` Hz. Wk is band-limited
    /// by its own 100 Hz low pass. The absorbed-power filter falls only as 1/f, so its
    /// impulse response jumps at t = 0 and, band-limited to fs/2, rings before it; it is
    /// tapered by a raised cosine from fs/4 to fs/2 (above every ride frequency at the
    /// 250 Hz the criterion asks for) so that the ringing dies within the FIR's lead.
    fn h(self, f: f64, fs: f64) -> Complex64 {
        match self {
            Response::Wk => wk(f),
            Response::AbsorbedPower => {
                let u = ((f / (0.25 * fs)) - 1.0).clamp(0.0, 1.0);
                absorbed_power_h(f) * 0.5 * (1.0 + (PI * u).cos())
            }
        }
    }

    /// Samples of the impulse response kept before t = 0 (the FIR's lead; its output is
    /// delayed by as much and realigned).
    fn lead(self, fs: f64) -> usize {
        match self {
            Response::Wk => 0,
            Response::AbsorbedPower => ((0.1 * fs).ceil() as usize).max(16),
        }
    }

    /// How much of the impulse response is kept (s).
    fn memory(self) -> f64 {
        match self {
            Response::Wk => WK_MEMORY,
            Response::AbsorbedPower => POWER_MEMORY,
        }
    }
}

/// Streaming analogue filter: a causal FIR of the filter's impulse response sampled over
/// its [`Response::memory`] (from the exact H(j2πf), so without the bilinear transform's
/// frequency warping at any sample rate), applied by overlap-save FFT blocks. Memory is
/// O(fs·memory), whatever the record length.
#[derive(Clone)]
pub struct AnalogFir {
    design: Arc<FirDesign>,
    history: Vec<f64>,
    block: Vec<f64>,
    buf: Vec<Complex64>,
    /// Outputs still to drop: the first [`FirDesign::lead`] are of times before the record.
    skip: usize,
    /// The FFT's work space, made at the first block and kept: rustfft's `process`
    /// allocates (and the kernel zeroes) a fresh one on every call, which cost more than
    /// the transform itself.
    scratch: Vec<Complex64>,
}

/// The filter's design at one sample rate: the FIR's spectrum and the FFT plan, the same
/// for every filter of that response at that rate.
///
/// One plan serves both ways: the inverse transform is taken as conj(F(conj(x))), which
/// rustfft computes bit for bit as its inverse plan does (the twiddles are conjugates),
/// and the filter keeps only real parts, which conjugation leaves alone. Planning the
/// inverse as well took the first design at 200 Hz from 0.88 to 1.04 ms.
struct FirDesign {
    taps: usize,
    /// Taps before t = 0 ([`Response::lead`]).
    lead: usize,
    spectrum: Vec<Complex64>,
    forward: Arc<dyn rustfft::Fft<f64>>,
}

impl std::fmt::Debug for AnalogFir {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AnalogFir")
            .field("taps", &self.design.taps)
            .finish()
    }
}

/// How many (response, sample rate) designs [`FIR_DESIGNS`] keeps.
const FIR_KEPT: usize = 8;

/// Designs made so far, by response and sample rate: a sweep or a diagnosis makes
/// thousands of filters at a few rates, and the design (an FFT plan, the transfer function
/// on taps + 1 frequencies, two transforms) costs more than a short run. At most
/// [`FIR_KEPT`] are kept, the oldest dropped first, so that a sweep over the output rate
/// does not grow the cache without bound.
type DesignKey = (Response, u64);
static FIR_DESIGNS: Mutex<Vec<(DesignKey, Arc<FirDesign>)>> = Mutex::new(Vec::new());

impl FirDesign {
    /// The design of `response` at `fs` Hz, made once per response and rate.
    fn at(response: Response, fs: f64) -> Arc<FirDesign> {
        let key = (response, fs.to_bits());
        let mut cache = FIR_DESIGNS
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some((_, d)) = cache.iter().find(|(k, _)| *k == key) {
            return Arc::clone(d);
        }
        let d = Arc::new(FirDesign::new(response, fs));
        if cache.len() >= FIR_KEPT {
            cache.remove(0);
        }
        cache.push((key, Arc::clone(&d)));
        d
    }

    fn new(response: Response, fs: f64) -> FirDesign {
        let taps = ((response.memory() * fs).ceil() as usize)
            .next_power_of_two()
            .max(16);
        let m = 2 * taps;
        let forward = rustfft::FftPlanner::<f64>::new().plan_fft_forward(m);
        // Impulse response: inverse FFT of H on the m-point grid, truncated to `taps`. H is
        // evaluated up to fs/2; the negative frequencies are its conjugates. The inverse
        // is conj(F(conj(H))), and only real parts are kept.
        let half: Vec<Complex64> = (0..=m / 2)
            .map(|k| response.h(k as f64 * fs / m as f64, fs))
            .collect();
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
        // taps from t = −lead (the end of the circular response) to taps − lead − 1
        let lead = response.lead(fs);
        let mut spectrum: Vec<Complex64> = (0..m)
            .map(|i| {
                if i < taps {
                    Complex64::new(h[(i + m - lead) % m].re / m as f64, 0.0)
                } else {
                    Complex64::new(0.0, 0.0)
                }
            })
            .collect();
        forward.process_with_scratch(&mut spectrum, &mut scratch);
        for c in &mut spectrum {
            *c /= m as f64;
        }
        FirDesign {
            taps,
            lead,
            spectrum,
            forward,
        }
    }
}

impl AnalogFir {
    /// `response` for sample rate `fs` (Hz).
    pub fn new(response: Response, fs: f64) -> Result<Self> {
        if !(fs.is_finite() && fs > 0.0) {
            return Err(Error::InvalidInput(format!(
                "comfort needs a sample rate fs > 0, got {fs}"
            )));
        }
        let design = FirDesign::at(response, fs);
        let taps = design.taps;
        Ok(AnalogFir {
            history: vec![0.0; taps],
            block: Vec::with_capacity(taps),
            buf: vec![Complex64::new(0.0, 0.0); 2 * taps],
            skip: design.lead,
            scratch: Vec::new(),
            design,
        })
    }

    /// Feeds one sample; filtered samples come out in blocks through `out`, in order.
    pub fn push(&mut self, x: f64, out: &mut impl FnMut(f64)) {
        self.block.push(x);
        if self.block.len() == self.design.taps {
            self.flush_block(self.design.taps, out);
        }
    }

    /// Emits the filtered samples still buffered (the record is taken as zero after its
    /// end only for the filter's memory and lead, never as extra output).
    pub fn finish(&mut self, out: &mut impl FnMut(f64)) {
        for _ in 0..self.design.lead {
            self.push(0.0, out);
        }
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
        let dropped = self.skip.min(emit);
        self.skip -= dropped;
        for c in &self.buf[taps + dropped..taps + emit] {
            out(c.re);
        }
        self.history.copy_from_slice(&self.block);
        self.block.clear();
    }
}

/// Applies Wk to an acceleration record `acc` (m/s²) sampled at `fs` (Hz).
pub fn weight(acc: &[f64], fs: f64) -> Result<Vec<f64>> {
    check_record(acc, fs)?;
    let mut f = AnalogFir::new(Response::Wk, fs)?;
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
    filter: AnalogFir,
    dose: Dose,
    power: AbsorbedPower,
    samples: u64,
}

impl Meter {
    /// A meter for sample rate `fs` (Hz), its absorbed power made digital as `power`
    /// says.
    pub fn new(fs: f64, power: PowerFilter) -> Result<Self> {
        Ok(Meter {
            filter: AnalogFir::new(Response::Wk, fs)?,
            dose: Dose::new(fs),
            power: AbsorbedPower::new(fs, power)?,
            samples: 0,
        })
    }

    /// Adds one acceleration sample (m/s²).
    pub fn push(&mut self, a: f64) {
        self.samples += 1;
        self.power.push(a, &mut |_| {});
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
        self.power.finish(&mut |_| {});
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

/// How the absorbed-power filter [`absorbed_power_h`] is made digital.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PowerFilter {
    /// The analogue filter's impulse response, sampled from its exact H(j2πf) and applied
    /// as a causal FIR ([`AnalogFir`]): K(f) = |H(j2πf)|² at every sample rate (within
    /// 0.05 % from 1 to 20 Hz at 250 Hz). The definition, and the default.
    #[default]
    Exact,
    /// The bilinear (Tustin) transform without prewarping, as Project Chrono's
    /// `ChAbsorbedPowerVertical` does: its frequency warping reads K 4 % low at 20 Hz
    /// when sampled at 250 Hz, 0.5 % at 1 kHz. For comparison with Chrono's loggers.
    Bilinear,
}

impl PowerFilter {
    /// The name used in scenario files (`exact`, `bilinear`).
    pub fn name(self) -> &'static str {
        match self {
            PowerFilter::Exact => "exact",
            PowerFilter::Bilinear => "bilinear",
        }
    }

    /// The filter named `name` (`exact` or `bilinear`).
    pub fn parse(name: &str) -> Result<PowerFilter> {
        [PowerFilter::Exact, PowerFilter::Bilinear]
            .into_iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| {
                Error::InvalidInput(format!(
                    "unknown absorbed-power filter {name:?}: give \"exact\" (the analogue \
                     definition) or \"bilinear\" (Project Chrono's discretisation)"
                ))
            })
    }
}

/// Streaming absorbed power of a vertical acceleration (m/s²): the record in ft/s²
/// through [`absorbed_power_h`], made digital as [`PowerFilter`] says, and P (W) the
/// mean square of the output.
///
/// The filter has a zero at s = 0, so a constant offset (1 g) does not count: the first
/// sample is taken as the level the input held before the record (the filter starts in
/// its steady state there) instead of a step from zero. Chrono instead ramps the input
/// in over 0.2–0.5 s, which reads 0.6–0.8 % lower on a 60 s sine.
#[derive(Debug, Clone)]
pub struct AbsorbedPower {
    stage: PowerStage,
    x0: Option<f64>,
    /// Σy² and the count of the output emitted.
    sum: f64,
    n: u64,
}

#[derive(Debug, Clone)]
enum PowerStage {
    Exact(AnalogFir),
    Bilinear(Tustin),
}

/// A cubic over a cubic in z⁻¹, in transposed direct form II.
#[derive(Debug, Clone)]
struct Tustin {
    b: [f64; 4],
    a: [f64; 4],
    z: [f64; 3],
}

impl Tustin {
    /// [`absorbed_power_h`] by the bilinear transform at `fs` Hz.
    fn new(fs: f64) -> Tustin {
        // N(s) and D(s), ascending powers of s
        let num = [0.0, 14.5 * 44.0, 14.5, 0.0];
        let den = [63.0 * 750.0, 63.0 * 24.0 + 750.0, 63.0 + 24.0, 1.0];
        let (b, a) = (bilinear(&num, fs), bilinear(&den, fs));
        Tustin {
            b: b.map(|v| v / a[0]),
            a: a.map(|v| v / a[0]),
            z: [0.0; 3],
        }
    }

    fn filter(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.z[0];
        self.z[0] = self.b[1] * x - self.a[1] * y + self.z[1];
        self.z[1] = self.b[2] * x - self.a[2] * y + self.z[2];
        self.z[2] = self.b[3] * x - self.a[3] * y;
        y
    }
}

impl AbsorbedPower {
    /// A filter for sample rate `fs` (Hz), made digital as `filter` says.
    pub fn new(fs: f64, filter: PowerFilter) -> Result<Self> {
        if !(fs > 0.0 && fs.is_finite()) {
            return Err(Error::InvalidInput(format!(
                "absorbed power needs a sample rate > 0 Hz, got {fs}"
            )));
        }
        let stage = match filter {
            PowerFilter::Exact => PowerStage::Exact(AnalogFir::new(Response::AbsorbedPower, fs)?),
            PowerFilter::Bilinear => PowerStage::Bilinear(Tustin::new(fs)),
        };
        Ok(AbsorbedPower {
            stage,
            x0: None,
            sum: 0.0,
            n: 0,
        })
    }

    /// Adds one acceleration sample (m/s²); the filter's output (W^½) comes out through
    /// `out`, in order (in blocks for [`PowerFilter::Exact`]).
    pub fn push(&mut self, acc: f64, out: &mut impl FnMut(f64)) {
        let x0 = *self.x0.get_or_insert(acc);
        let x = (acc - x0) * FT_PER_M;
        let mut add = tally(&mut self.sum, &mut self.n, out);
        match &mut self.stage {
            PowerStage::Exact(f) => f.push(x, &mut add),
            PowerStage::Bilinear(f) => add(f.filter(x)),
        }
    }

    /// Emits the output still buffered; afterwards [`AbsorbedPower::power`] counts every
    /// sample pushed.
    pub fn finish(&mut self, out: &mut impl FnMut(f64)) {
        if let PowerStage::Exact(f) = &mut self.stage {
            f.finish(&mut tally(&mut self.sum, &mut self.n, out));
        }
    }

    /// Absorbed power of the output emitted so far (W).
    pub fn power(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.sum / self.n as f64
        }
    }
}

/// Adds each output sample y to Σy² `sum` and the count `n`, and hands it on to `out`.
fn tally<'a>(
    sum: &'a mut f64,
    n: &'a mut u64,
    out: &'a mut impl FnMut(f64),
) -> impl FnMut(f64) + 'a {
    move |y| {
        *sum += y * y;
        *n += 1;
        out(y);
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

/// Absorbed power (W) of a vertical acceleration record (m/s²) at `fs` Hz, the filter
/// made digital as `filter` says ([`AbsorbedPower`]).
pub fn absorbed_power(acc: &[f64], fs: f64, filter: PowerFilter) -> Result<f64> {
    check_record(acc, fs)?;
    let mut p = AbsorbedPower::new(fs, filter)?;
    for &a in acc {
        p.push(a, &mut |_| {});
    }
    p.finish(&mut |_| {});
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

/// Evaluates a vertical acceleration record (m/s²) at `fs` Hz, the absorbed power made
/// digital as `power` says (the same arithmetic as a [`Meter`] fed sample by sample).
pub fn evaluate(acc: &[f64], fs: f64, power: PowerFilter) -> Result<Comfort> {
    check_record(acc, fs)?;
    let mut m = Meter::new(fs, power)?;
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
