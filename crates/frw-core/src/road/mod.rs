//! Random road profiles per ISO 8608 / GB 7031 (`docs/model.md`, "Road").
//!
//! Profiles live in **space**: `z(x)` in m over x in m, sampled on a uniform grid and read
//! between samples by linear interpolation (so the slope is piecewise constant). Every
//! station reads the same profile; station i at time t is at `x_0 + v·t + l_i`.
//! Gd(n) is the **one-sided** spatial PSD in m³ (m²/(cycle/m)), n in cycles/m.

use std::f64::consts::PI;

use num_complex::Complex64;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, require_positive};
use crate::spectra;

mod felt;
mod obstacle;
pub use felt::FeltRoads;
pub use obstacle::Obstacle;

/// Reference spatial frequency n0 (cycles/m).
pub const N0: f64 = 0.1;
/// Waviness exponent w.
pub const WAVINESS: f64 = 2.0;
/// Lower cut-off n_c of the filtered white noise (cycles/m).
pub const DEFAULT_CUTOFF: f64 = 0.011;
/// Finest sample spacing accepted (m): beyond any profilometer.
pub const MIN_DX: f64 = 1e-3;
/// Most samples a synthetic profile may have (1.6 GB of f64).
pub const MAX_SAMPLES: f64 = 2e8;

/// Road roughness class A–H (Table 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, PartialOrd, Ord, Hash)]
pub enum RoadClass {
    /// Gd(n0) = 16e-6 m³.
    A,
    /// 64e-6 m³.
    B,
    /// 256e-6 m³.
    C,
    /// 1024e-6 m³.
    D,
    /// 4096e-6 m³.
    E,
    /// 16 384e-6 m³.
    F,
    /// 65 536e-6 m³.
    G,
    /// 262 144e-6 m³.
    H,
}

impl RoadClass {
    /// All classes, smoothest first.
    pub const ALL: [RoadClass; 8] = [
        RoadClass::A,
        RoadClass::B,
        RoadClass::C,
        RoadClass::D,
        RoadClass::E,
        RoadClass::F,
        RoadClass::G,
        RoadClass::H,
    ];

    /// Geometric-mean Gd(n0) of the class (m³).
    pub fn gd_n0(self) -> f64 {
        16e-6 * 4f64.powi(self as i32)
    }

    /// Parses `"A"`..`"H"` (either case).
    pub fn parse(s: &str) -> Result<Self> {
        let c = s.trim().to_ascii_uppercase();
        RoadClass::ALL
            .into_iter()
            .find(|k| format!("{k:?}") == c)
            .ok_or_else(|| {
                Error::param(
                    "road.class",
                    s,
                    "unknown road class",
                    "use one of A, B, C, D, E, F, G, H",
                )
            })
    }
}

/// The ISO 8608 target spectrum Gd(n) = Gd(n0)·(n/n0)^−2 (m³), n in cycles/m.
pub fn iso_psd(gd_n0: f64, n: f64) -> f64 {
    gd_n0 * (n / N0).powf(-WAVINESS)
}

/// How the synthetic profile is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Filtered white noise: the exact Ornstein–Uhlenbeck transition in x.
    #[default]
    Fwn,
    /// Harmonic superposition on the FFT grid with uniform random phases.
    Harmonic,
}

/// A synthetic road: class (or explicit Gd(n0)), method, seed and sampling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadSpec {
    /// Gd(n0) in m³.
    pub gd_n0: f64,
    /// Synthesis method.
    pub method: Method,
    /// ChaCha20 seed.
    pub seed: u64,
    /// Sample spacing (m).
    pub dx: f64,
    /// Lower cut-off n_c (cycles/m): the OU corner, or the lowest harmonic.
    pub cutoff: f64,
}

impl RoadSpec {
    /// A class road with the default cut-off.
    pub fn class(class: RoadClass, method: Method, seed: u64, dx: f64) -> Self {
        RoadSpec {
            gd_n0: class.gd_n0(),
            method,
            seed,
            dx,
            cutoff: DEFAULT_CUTOFF,
        }
    }

    /// Checks the sampling parameters.
    pub fn validate(&self) -> Result<()> {
        require_positive("road.dx", self.dx)?;
        require_positive("road.cutoff", self.cutoff)?;
        require_positive("road.gd_n0", self.gd_n0)?;
        if self.dx < MIN_DX {
            return Err(Error::param(
                "road.dx",
                self.dx,
                "finer than 1 mm",
                "use road.dx between 0.001 and 0.1 m (0.025 m is the default)",
            ));
        }
        if self.dx > 0.1 {
            return Err(Error::param(
                "road.dx",
                self.dx,
                "samples coarser than 0.1 m cannot represent the ISO band up to 5 cycles/m",
                "use road.dx <= 0.1 m (0.025 m is the default)",
            ));
        }
        if self.cutoff >= 0.5 / self.dx {
            return Err(Error::param(
                "road.cutoff",
                self.cutoff,
                "above the Nyquist wavenumber",
                "use about 0.011 cycles/m",
            ));
        }
        Ok(())
    }

    /// Samples `length` m of profile take at this spacing, refused beyond [`MAX_SAMPLES`].
    fn samples(&self, length: f64) -> Result<usize> {
        self.validate()?;
        require_positive("road length", length)?;
        let samples = (length / self.dx).ceil() + 1.0;
        if samples > MAX_SAMPLES {
            return Err(Error::param(
                "road length",
                length,
                &format!(
                    "{samples:.3e} samples at dx = {} m exceed the limit of {MAX_SAMPLES:.0e}",
                    self.dx
                ),
                "shorten run.duration or lower run.speed, or use a coarser road.dx",
            ));
        }
        Ok(samples as usize)
    }

    /// `length` m of level road starting at x = 0 (the shock course's).
    pub fn flat(&self, length: f64) -> Result<Profile> {
        Profile::new(0.0, self.dx, vec![0.0; self.samples(length)?])
    }

    /// Synthesises `length` m of profile starting at x = 0.
    pub fn synthesize(&self, length: f64) -> Result<Profile> {
        let n = self.samples(length)?;
        let mut rng = ChaCha20Rng::seed_from_u64(self.seed);
        let z = match self.method {
            Method::Fwn => fwn(self.gd_n0, self.cutoff, self.dx, n, &mut rng),
            Method::Harmonic => harmonic(self.gd_n0, self.cutoff, self.dx, n, &mut rng),
        };
        Profile::new(0.0, self.dx, z)
    }

    /// The one-sided PSD (m³) of the *sampled* process at wavenumber n (cycles/m), folded into
    /// [0, 1/(2dx)]: the exact AR(1) spectrum for `fwn`, Gd(n) above the cut-off for `harmonic`.
    pub(crate) fn sampled_psd(&self, n: f64) -> f64 {
        let nyq = 0.5 / self.dx;
        let period = 2.0 * nyq;
        let mut nf = n.rem_euclid(period);
        if nf > nyq {
            nf = period - nf;
        }
        match self.method {
            Method::Fwn => {
                let (a, var) = ou_coefficients(self.gd_n0, self.cutoff, self.dx);
                let innov = var * (1.0 - a * a);
                let e = Complex64::from_polar(1.0, -2.0 * PI * nf * self.dx);
                2.0 * innov * self.dx / (1.0 - a * e).norm_sqr()
            }
            Method::Harmonic => {
                if nf >= self.cutoff && nf < nyq {
                    iso_psd(self.gd_n0, nf)
                } else {
                    0.0
                }
            }
        }
    }

    /// The one-sided PSD (m³) of the continuous, linearly interpolated profile at n
    /// (cycles/m): the sampled spectrum times the triangle kernel's sinc⁴(n·dx).
    pub fn profile_psd(&self, n: f64) -> f64 {
        let s = sinc(n * self.dx);
        self.sampled_psd(n) * s.powi(4)
    }
}

fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-12 {
        1.0
    } else {
        (PI * x).sin() / (PI * x)
    }
}

/// AR(1) coefficient `a = exp(−2π n_c dx)` and stationary variance (m²) of the OU road
/// `dz/dx = −2π n_c z + b ξ(x)` with `b² = 2π² Gd(n0) n0²`, whose one-sided PSD is
/// `Gd(n0)·n0² / (n_c² + n²)` → Gd(n0)·(n0/n)² for n ≫ n_c.
pub(crate) fn ou_coefficients(gd_n0: f64, cutoff: f64, dx: f64) -> (f64, f64) {
    let alpha = 2.0 * PI * cutoff;
    let b2 = 2.0 * PI * PI * gd_n0 * N0 * N0;
    ((-alpha * dx).exp(), b2 / (2.0 * alpha))
}

/// Filtered white noise: `n` samples of the OU road by its exact transition
/// `z_{k+1} = a·z_k + sqrt(var·(1 − a²))·ε_k`, started from the stationary distribution.
pub fn fwn(gd_n0: f64, cutoff: f64, dx: f64, n: usize, rng: &mut ChaCha20Rng) -> Vec<f64> {
    let (a, var) = ou_coefficients(gd_n0, cutoff, dx);
    let sd = (var * (1.0 - a * a)).sqrt();
    let mut z = Vec::with_capacity(n);
    let mut cur = var.sqrt() * rng.sample::<f64, _>(rand_distr::StandardNormal);
    for _ in 0..n {
        z.push(cur);
        cur = a * cur + sd * rng.sample::<f64, _>(rand_distr::StandardNormal);
    }
    z
}

/// Harmonic superposition `z(x) = Σ_k sqrt(2·Gd(n_k)·Δn)·cos(2π n_k x + φ_k)` on the FFT grid
/// n_k = k/(n·dx) for cut-off ≤ n_k < Nyquist, φ_k uniform on [0, 2π); evaluated by one FFT.
pub fn harmonic(gd_n0: f64, cutoff: f64, dx: f64, n: usize, rng: &mut ChaCha20Rng) -> Vec<f64> {
    let dn = 1.0 / (n as f64 * dx);
    let mut spec = vec![Complex64::new(0.0, 0.0); n];
    for (k, slot) in spec.iter_mut().enumerate().take(n.div_ceil(2)).skip(1) {
        let phase = 2.0 * PI * rng.random::<f64>();
        let nk = k as f64 * dn;
        if nk >= cutoff {
            *slot = Complex64::from_polar((2.0 * iso_psd(gd_n0, nk) * dn).sqrt(), phase);
        }
    }
    let mut planner = rustfft::FftPlanner::<f64>::new();
    planner.plan_fft_inverse(n).process(&mut spec);
    spec.into_iter().map(|c| c.re).collect()
}

/// A road profile on a uniform grid: `z[k]` (m) at `x = x0 + k·dx`.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    x0: f64,
    dx: f64,
    z: Vec<f64>,
    /// `(z[k+1] − z[k]) / dx` of each segment, computed once: the same bits as at every
    /// evaluation, without a division per wheel per RK4 stage.
    slope: Vec<f64>,
}

/// Samples of a contact patch's length the averaged road is taken at, at least
/// ([`Profile::averaged`]).
pub const PATCH_POINTS: f64 = 64.0;

/// The finest spacing (m) the averaged road is taken at: a patch shorter than 64 mm has
/// its first null beyond 15 cycles/m, and what linear reading between 1 mm samples loses
/// there (sinc², 0.1 % at 15 cycles/m, 3 % at 100) lies far above any ride band. A
/// measured road, sampled finer than a patch already, is averaged on its own samples.
pub const PATCH_SPACING: f64 = 1e-3;

/// The most samples [`Profile::through`] resamples a course to (500 km at 1 cm): a
/// distance column in the wrong unit would otherwise ask for terabytes.
pub const MAX_RESAMPLED: usize = 50_000_000;

impl Profile {
    /// A profile from uniform samples. Needs at least two finite samples and dx > 0.
    pub fn new(x0: f64, dx: f64, z: Vec<f64>) -> Result<Self> {
        require_positive("road.dx", dx)?;
        if z.len() < 2 {
            return Err(Error::InvalidInput(
                "a road profile needs at least two samples".into(),
            ));
        }
        if let Some(k) = z.iter().position(|v| !v.is_finite()) {
            return Err(Error::InvalidInput(format!(
                "road sample {k} (x = {} m) is not finite",
                x0 + k as f64 * dx
            )));
        }
        Ok(Profile::from_grid(x0, dx, z))
    }

    /// A profile from samples already checked, with its slopes.
    fn from_grid(x0: f64, dx: f64, z: Vec<f64>) -> Self {
        let mut p = Profile {
            x0,
            dx,
            z,
            slope: Vec::new(),
        };
        p.refresh_slopes();
        p
    }

    /// Recomputes the segment slopes after the samples changed.
    fn refresh_slopes(&mut self) {
        let dx = self.dx;
        self.slope.clear();
        self.slope
            .extend(self.z.windows(2).map(|w| (w[1] - w[0]) / dx));
    }

    /// A profile from measured (x, z) pairs: x strictly increasing with constant spacing
    /// (within 1e-6 relative); the error names the first row that breaks it.
    pub fn from_samples(x: &[f64], z: &[f64]) -> Result<Self> {
        if x.len() != z.len() || x.len() < 2 {
            return Err(Error::InvalidInput(
                "a road profile needs at least two (x, z) rows".into(),
            ));
        }
        let dx = x[1] - x[0];
        if !(dx > 0.0) {
            return Err(Error::InvalidInput(
                "road x must be strictly increasing (rows 1-2)".into(),
            ));
        }
        for k in 1..x.len() {
            let d = x[k] - x[k - 1];
            if !(d > 0.0) || (d - dx).abs() > 1e-6 * dx.max(1e-12) + 1e-9 {
                return Err(Error::InvalidInput(format!(
                    "road x spacing is not constant at data row {}: {} m after {} m (expected {} m); \
                     resample the profile to a uniform grid",
                    k + 1,
                    d,
                    x[k - 1],
                    dx
                )));
            }
        }
        Profile::new(x[0], dx, z.to_vec())
    }

    /// A profile through points (x, z) (x increasing, spacing uniform or not), sampled
    /// every `dx` m by linear interpolation: a measured course whose profilometer did
    /// not log at a constant spacing.
    pub fn through(x: &[f64], z: &[f64], dx: f64) -> Result<Self> {
        if x.len() != z.len() || x.len() < 2 {
            return Err(Error::InvalidInput(
                "a road profile needs at least two (x, z) rows".into(),
            ));
        }
        if let Some(k) = (1..x.len()).find(|&k| !(x[k] > x[k - 1])) {
            return Err(Error::InvalidInput(format!(
                "road x must be strictly increasing (data row {}: {} m after {} m)",
                k + 1,
                x[k],
                x[k - 1]
            )));
        }
        require_positive("road.dx", dx)?;
        // the grid reaches the last point (the last sample holds its value)
        let length = x[x.len() - 1] - x[0];
        let cells = (length / dx * (1.0 - 1e-12)).ceil();
        if !(cells < MAX_RESAMPLED as f64) {
            return Err(Error::InvalidInput(format!(
                "a road profile {length} m long at a spacing of {dx} m needs over {MAX_RESAMPLED} samples; give a coarser spacing (dx), or check the distance column's unit"
            )));
        }
        let n = cells as usize + 1;
        let mut out = Vec::with_capacity(n);
        let mut k = 0;
        for j in 0..n {
            let xj = x[0] + j as f64 * dx;
            while k + 2 < x.len() && x[k + 1] < xj {
                k += 1;
            }
            let f = ((xj - x[k]) / (x[k + 1] - x[k])).clamp(0.0, 1.0);
            out.push(z[k] + f * (z[k + 1] - z[k]));
        }
        Profile::new(x[0], dx, out)
    }

    /// First sample position (m).
    pub fn x_start(&self) -> f64 {
        self.x0
    }
    /// Last sample position (m).
    pub fn x_end(&self) -> f64 {
        self.x0 + (self.z.len() - 1) as f64 * self.dx
    }
    /// Sample spacing (m).
    pub fn dx(&self) -> f64 {
        self.dx
    }
    /// The samples (m).
    pub fn z(&self) -> &[f64] {
        &self.z
    }

    /// Elevation (m) and slope dz/dx at x, by linear interpolation; held constant beyond the ends.
    #[inline]
    pub fn eval(&self, x: f64) -> (f64, f64) {
        let u = (x - self.x0) / self.dx;
        let last = self.z.len() - 1;
        if u <= 0.0 {
            return (self.z[0], 0.0);
        }
        let k = u as usize;
        if k >= last {
            return (self.z[last], 0.0);
        }
        let f = u - k as f64;
        let (a, b) = (self.z[k], self.z[k + 1]);
        (a + f * (b - a), self.slope[k])
    }

    /// ∫ z dx (m²) from the first sample to x, of the linear interpolant held constant
    /// beyond the ends.
    fn integral(&self, cum: &[f64], x: f64) -> f64 {
        let u = (x - self.x0) / self.dx;
        let last = self.z.len() - 1;
        if u <= 0.0 {
            return u * self.dx * self.z[0];
        }
        let k = (u as usize).min(last);
        let f = u - k as f64;
        if k == last {
            return cum[last] + f * self.dx * self.z[last];
        }
        let (a, b) = (self.z[k], self.z[k + 1]);
        cum[k] + self.dx * f * (a + 0.5 * f * (b - a))
    }

    /// The profile averaged over a window of `length` (m) centred under each point (the
    /// contact patch, [`crate::effects::Patch`]), exact for the linear interpolant, so it
    /// varies smoothly with `length`. A zero length returns the profile unchanged.
    ///
    /// The average is sampled at the profile's own spacing divided by a whole number,
    /// fine enough ([`PATCH_POINTS`] to a patch, but not finer than [`PATCH_SPACING`])
    /// that reading it linearly between its samples, as every profile is read, loses less
    /// than 10⁻³ at the patch's first null 1/`length`. Sampled at a coarse road's own
    /// 0.1 m, a 0.34 m patch's road was read 27 % low there (sinc²(n·dx) of linear
    /// interpolation) and its slope 20 % (RMS) off, a filter the same road measured
    /// finely did not have.
    pub fn averaged(&self, length: f64) -> Profile {
        if !(length > 0.0) {
            return self.clone();
        }
        let mut cum = Vec::with_capacity(self.z.len());
        let mut acc = 0.0;
        cum.push(0.0);
        for w in self.z.windows(2) {
            acc += 0.5 * self.dx * (w[0] + w[1]);
            cum.push(acc);
        }
        let h = 0.5 * length;
        // never finer than PATCH_SPACING: a finely measured road is already fine enough
        let most = (self.dx / PATCH_SPACING).floor().clamp(1.0, 64.0);
        let split = (PATCH_POINTS * self.dx / length).ceil().clamp(1.0, most) as usize;
        let dx = self.dx / split as f64;
        let z = (0..(self.z.len() - 1) * split + 1)
            .map(|k| {
                let x = self.x0 + k as f64 * dx;
                (self.integral(&cum, x + h) - self.integral(&cum, x - h)) / length
            })
            .collect();
        Profile::from_grid(self.x0, dx, z)
    }

    /// Multiplies the profile by a raised-cosine ramp: zero for x < `start`, rising to one at
    /// `start + length`, so a run can begin at rest on level ground.
    pub(crate) fn fade_in(&mut self, start: f64, length: f64) {
        for (k, z) in self.z.iter_mut().enumerate() {
            let x = self.x0 + k as f64 * self.dx;
            let w = if x <= start {
                0.0
            } else if x >= start + length {
                break;
            } else {
                0.5 * (1.0 - (PI * (x - start) / length).cos())
            };
            *z *= w;
        }
        self.refresh_slopes();
    }
}

/// One 1/3-octave band of a [`PsdCheck`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandCheck {
    /// Band centre (cycles/m).
    pub n: f64,
    /// Measured band power (m²).
    pub measured: f64,
    /// Gd(n)'s band power (m²).
    pub target: f64,
    /// 10·log10(measured/target) (dB).
    pub deviation_db: f64,
}

/// The Welch PSD of a profile against the class target, in the spec's test band.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PsdCheck {
    /// Wavenumbers (cycles/m) of the Welch bins inside the band.
    pub n: Vec<f64>,
    /// Welch estimate (m³).
    pub measured: Vec<f64>,
    /// Gd(n) (m³).
    pub target: Vec<f64>,
    /// The 1/3-octave band levels.
    pub bands: Vec<BandCheck>,
    /// Largest |deviation| of the 1/3-octave band levels (dB) over the band.
    pub max_band_deviation_db: f64,
    /// The band checked (cycles/m).
    pub band: (f64, f64),
}

/// Welch segment length (m) used by [`psd_check`]: 200 m resolves 0.005 cycles/m.
pub const PSD_CHECK_SEGMENT: f64 = 200.0;

/// Estimates the profile's one-sided PSD by Welch (Hann, 50 %, 200 m segments) and compares
/// its 1/3-octave band powers with those of Gd(n) over 0.05–5 cycles/m.
pub fn psd_check(profile: &Profile, gd_n0: f64) -> Result<PsdCheck> {
    let fs = 1.0 / profile.dx();
    let nperseg = ((PSD_CHECK_SEGMENT / profile.dx()).round() as usize).min(profile.z().len());
    let w = spectra::welch(profile.z(), fs, nperseg)?;
    let band = (0.05, 5.0);
    let target: Vec<f64> =
        w.f.iter()
            .map(|&n| if n > 0.0 { iso_psd(gd_n0, n) } else { 0.0 })
            .collect();
    let meas = spectra::band_levels(&w.f, &w.p, band.0, band.1);
    let targ = spectra::band_levels(&w.f, &target, band.0, band.1);
    let bands: Vec<_> = meas
        .iter()
        .zip(&targ)
        .filter(|(m, t)| m.power > 0.0 && t.power > 0.0)
        .map(|(m, t)| BandCheck {
            n: m.center,
            measured: m.power,
            target: t.power,
            deviation_db: 10.0 * (m.power / t.power).log10(),
        })
        .collect();
    let max_dev = bands
        .iter()
        .map(|b| b.deviation_db.abs())
        .fold(0.0, f64::max);
    let (n, measured, target) =
        w.f.iter()
            .zip(&w.p)
            .zip(&target)
            .filter(|((n, _), _)| **n >= band.0 && **n <= band.1)
            .map(|((n, p), t)| (*n, *p, *t))
            .fold((vec![], vec![], vec![]), |mut acc, (n, p, t)| {
                acc.0.push(n);
                acc.1.push(p);
                acc.2.push(t);
                acc
            });
    Ok(PsdCheck {
        n,
        measured,
        target,
        bands,
        max_band_deviation_db: max_dev,
        band,
    })
}

#[cfg(test)]
mod tests;
