//! Course roads: the road the diagnosis's model reads from a course profile z(x), cut
//! and resampled band-limited, kept per stretch so that each is built once; and the
//! band-limited resampling of records that the measured runs and the alignment share.

use std::sync::{Arc, Mutex};

use crate::diagnose::inputs::RoadError;
use crate::error::Result;
use frw_core::road::Profile;

/// A course profile z(x) and the roads the model has read from it ([`course_road`], one
/// per cut-off, spacing and stretch), kept so that the runs placed on it, and placed
/// again while they are aligned, build each only once.
#[derive(Debug)]
pub struct Course {
    profile: Arc<Profile>,
    between: Between,
    error: Option<RoadError>,
    footprint: Option<f64>,
    roads: Mutex<Vec<([u64; 4], Arc<Profile>)>>,
}

/// What a course is between its samples, as the diagnosis's model reads it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Between {
    /// Its linear interpolant: how `frw run` and most vehicle simulators read a z(x)
    /// file, and so how a simulated truth drove it (the default).
    #[default]
    Linear,
    /// The band-limited signal through the samples: a profilometer that low-passed the
    /// road before sampling it.
    BandLimited,
}

/// A stretch of course read for a run reaches this far past the run's ends (m)...
const STRETCH_MARGIN: f64 = 10.0;
/// ...and its ends are rounded out to multiples of this (m), so that the trial starts
/// of an alignment share one stretch.
const STRETCH_GRID: f64 = 50.0;

impl Course {
    /// Course `profile`, read as `between` says, with no road read from it yet, taken as
    /// exact.
    pub fn new(profile: Arc<Profile>, between: Between) -> Arc<Course> {
        Course::measured(profile, between, None, None)
    }

    /// Course `profile`, read as `between` says, whose own error is `error` (in space:
    /// [`RoadError::fs`] in samples per metre; the profile then its Wiener estimate) and
    /// whose profilometer averaged the road over `footprint` (m).
    pub fn measured(
        profile: Arc<Profile>,
        between: Between,
        error: Option<RoadError>,
        footprint: Option<f64>,
    ) -> Arc<Course> {
        Arc::new(Course {
            profile,
            between,
            error,
            footprint,
            roads: Mutex::new(Vec::new()),
        })
    }

    /// The profile as given (its Wiener estimate where its error was found).
    pub fn profile(&self) -> &Arc<Profile> {
        &self.profile
    }

    /// The profile's own error, in space ([`Course::measured`]).
    pub fn error(&self) -> Option<RoadError> {
        self.error
    }

    /// The finest wavenumber the profile resolves (cycles/m): 0.4 of its sampling
    /// wavenumber, or its footprint's −3 dB point (0.44/footprint) where that is coarser.
    pub fn resolution(&self) -> f64 {
        let sampled = 0.4 / self.profile.dx();
        self.footprint.map_or(sampled, |l| sampled.min(0.44 / l))
    }

    /// [`course_road`] of the profile at `cut` (cycles/m) and spacing `fine` (m), over
    /// the stretch from `from` to `to` (m along the course) with 10 m either side,
    /// rounded out to multiples of 50 m and kept within the course: a long course is not
    /// resampled whole for each run. Built on first use.
    pub fn road(&self, cut: f64, fine: f64, from: f64, to: f64) -> Result<Arc<Profile>> {
        let p = &self.profile;
        let last = p.z().len() - 1;
        let index = |x: f64| ((x - p.x_start()) / p.dx()).clamp(0.0, last as f64) as usize;
        let snap = |x: f64, round: fn(f64) -> f64| round(x / STRETCH_GRID) * STRETCH_GRID;
        let i0 = index(snap(from - STRETCH_MARGIN, f64::floor)).min(last - 1);
        let i1 = index(snap(to + STRETCH_MARGIN, f64::ceil)).max(i0 + 1);
        let key = [cut.to_bits(), fine.to_bits(), i0 as u64, i1 as u64];
        let find = |roads: &[([u64; 4], Arc<Profile>)]| {
            roads
                .iter()
                .find(|(k, _)| *k == key)
                .map(|(_, r)| r.clone())
        };
        if let Some(r) = find(&self.roads.lock().unwrap_or_else(|e| e.into_inner())) {
            return Ok(r);
        }
        // built outside the lock: two threads may both build one, and the first kept
        let stretch = Profile::new(
            p.x_start() + i0 as f64 * p.dx(),
            p.dx(),
            p.z()[i0..=i1].to_vec(),
        )?;
        let r = Arc::new(course_road(&stretch, cut, fine, self.between)?);
        let mut roads = self.roads.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(r) = find(&roads) {
            return Ok(r);
        }
        roads.push((key, r.clone()));
        Ok(r)
    }
}

/// Course profile `p` without wavenumbers above `cut` (cycles/m), on its own samples:
/// the road the alignment's model drives, whose band ends far below the course's
/// texture. The record is mirrored first so its ends do not ring.
pub(crate) fn low_passed(p: &Profile, cut: f64) -> Result<Profile> {
    let z = p.z();
    if !(cut * 2.0 * p.dx() < 1.0) {
        return Ok(p.clone());
    }
    let mirrored: Vec<f64> = z.iter().chain(z.iter().rev()).copied().collect();
    let f = crate::diagnose::compare::shaped(&mirrored, 0.0, 1.0 / p.dx(), Some((0.0, cut)));
    Ok(Profile::new(p.x_start(), p.dx(), f[..z.len()].to_vec())?)
}

/// The spacing of the road the model reads from a course, as a fraction of the
/// distance travelled per analysis sample at the slowest speed: the slope of its
/// linear interpolant, which the model reads as the road's rate, then departs from
/// the band-limited one by about `COURSE_SPACING`·f/fs of its amplitude at f Hz, fs the
/// analysis rate (under 2 % up to the band's top edge of 0.28·fs). Finer costs more
/// than it gains: the road grows by the same factor, and each model run reads it.
pub const COURSE_SPACING: f64 = 1.0 / 16.0;

/// The road the model reads from course `p`: the course as `between` says it is
/// between its samples, its content above `cut` (cycles/m) removed, resampled
/// band-limited at a spacing of `fine` (m) or the course's own, whichever is finer.
/// [`Between::BandLimited`] leaves out the sinc² below.
///
/// Between its samples a linear interpolant carries the in-band content at
/// sinc²(π·κ·Δx) of the samples' (κ in cycles/m, Δx the course spacing), and images of
/// it about multiples of 1/Δx. Its slope is a staircase: read at the model's steps, an
/// image 1/Δx − κ aliases into the band (at 10 m/s, 2.5 ms steps and a 2.5 cm course,
/// one at 35 cycles/m lands on 50 Hz with 14 % of the slope's amplitude at 5 cycles/m),
/// which a damper across the tyre turns into a wheel acceleration the vehicle does not
/// have. So the sinc² is kept and the images are dropped. The record is mirrored first
/// so its ends do not ring.
pub(crate) fn course_road(p: &Profile, cut: f64, fine: f64, between: Between) -> Result<Profile> {
    use num_complex::Complex64;
    let z = p.z();
    let n = z.len();
    let dx = p.dx();
    let factor = ((dx / fine).ceil() as usize).max(1);
    let big = 2 * n;
    let m = big * factor;
    let mut planner = rustfft::FftPlanner::<f64>::new();
    let buf = mirrored_spectrum(&mut planner, z);
    let mut out = vec![Complex64::new(0.0, 0.0); m];
    let dk = 1.0 / (big as f64 * dx);
    // below the samples' Nyquist only (the bin at it, if any, dropped with the images)
    for k in 0..big.div_ceil(2) {
        let kappa = k as f64 * dk;
        if kappa > cut {
            break;
        }
        let a = std::f64::consts::PI * kappa * dx;
        let h = if a == 0.0 || between == Between::BandLimited {
            1.0
        } else {
            (a.sin() / a).powi(2)
        };
        out[k] = buf[k] * h;
        if k > 0 {
            out[m - k] = buf[big - k] * h;
        }
    }
    planner.plan_fft_inverse(m).process(&mut out);
    let len = (n - 1) * factor + 1;
    Ok(Profile::new(
        p.x_start(),
        dx / factor as f64,
        out[..len].iter().map(|c| c.re / big as f64).collect(),
    )?)
}

/// The spectrum of `x` followed by itself reversed (2N bins): periodic without a jump at
/// its ends, so filtering it does not ring there.
fn mirrored_spectrum(
    planner: &mut rustfft::FftPlanner<f64>,
    x: &[f64],
) -> Vec<num_complex::Complex64> {
    let mut buf: Vec<num_complex::Complex64> = x
        .iter()
        .chain(x.iter().rev())
        .map(|&v| num_complex::Complex64::new(v, 0.0))
        .collect();
    planner.plan_fft_forward(buf.len()).process(&mut buf);
    buf
}

/// `x` resampled band-limited to `n_new` samples over the same span, content above
/// `cutoff` (a fraction of the old rate, below half the new one) removed. The record is
/// mirrored first, so its ends do not wrap into each other: the mirrored record of 2N
/// samples is periodic, and its spectrum truncated to 2N′ bins is exactly the same
/// signal sampled at N′/N of the rate.
pub(crate) fn resample(x: &[f64], n_new: usize, cutoff: f64) -> Vec<f64> {
    use num_complex::Complex64;
    let n = x.len();
    let (big, small) = (2 * n, 2 * n_new);
    let mut planner = rustfft::FftPlanner::<f64>::new();
    let buf = mirrored_spectrum(&mut planner, x);
    let keep = ((cutoff * big as f64).floor() as usize).min(small / 2 - 1);
    let mut out = vec![Complex64::new(0.0, 0.0); small];
    out[0] = buf[0];
    for k in 1..=keep {
        out[k] = buf[k];
        out[small - k] = buf[big - k];
    }
    planner.plan_fft_inverse(small).process(&mut out);
    out.iter().take(n_new).map(|c| c.re / big as f64).collect()
}
