//! Residual tests: before the diagnosis may say that a model fits a channel, what the
//! model leaves on it must look like sensor noise, whatever its coherence with the
//! prediction (a response not linear in the road, or not driven by the measured road at
//! all, is incoherent with every road-driven prediction and would otherwise pass as
//! noise). In the spirit of the whiteness and independence tests of system
//! identification, made for a simulated nonlinear vehicle, each channel's held-out
//! residual `r = m − p` (measured less predicted, in the analysed band, over the scored
//! window) is put to three tests:
//!
//! - **Spectral lines.** Welch PSD of r (Hann, 50 % overlap, about 8 s segments) against
//!   its local background, the running median over ±1 Hz of in-band bins (the peak's own
//!   ±2 bins left out) corrected to a mean for ν ≈ 2K/1.056 degrees of freedom of K
//!   segments. A bin is a line when it exceeds the χ²_ν/ν quantile at
//!   [`LINE_ALPHA`]/(bins tested) (Wilson–Hilferty), a family-wise false-alarm rate over
//!   the band, the line carries at least [`LINE_SHARE`] of the residual's variance, and
//!   it is as narrow as the window makes a line (half-power width under three bins; a
//!   resonance's is wider).
//!   Its frequency on the fit run, where the fit run shows it too, says whether it is an
//!   order of the distance travelled (f/v the same: a spatial period v/f, as track
//!   shoes, sprocket teeth and wheel out-of-roundness give) or a fixed frequency. One
//!   the fit run's band could show either way and does not ([`HELD_OUT_ONLY`]) counts
//!   only at [`LINE_ALPHA_HELD_OUT_ONLY`]; short of it, it is reported, not counted.
//! - **Dependence on state.** The residual's conditional mean and variance over
//!   [`BINS`] quantile bins of each of the model's states (each station's deflection, its
//!   rate, the wheel's rubber compression rate) and of the channel's own predicted level:
//!   the correlation ratio η² (the share of the variance that the bin means carry) of
//!   r less its least-squares line in the state, and of that remainder's square. What is
//!   linear in a state is the recalibration's to fix, and a linear filter of the states
//!   leaves a conditional mean linear in them and a constant conditional variance: the
//!   test is for a departure from that. Its null spread is measured, not assumed: [`SURROGATES`] circular shifts of r
//!   against the states keep both autocorrelations and break any dependence. A
//!   dependence is found when η² is at least [`ETA_MIN`] and [`STATE_Z`] null standard
//!   deviations above the shifts' mean. Hysteresis shows on the sign of a rate, clipping
//!   and stops on the level.
//! - **Nonstationarity.** The residual's mean square in [`SEGMENTS`] equal stretches of
//!   the window. For a stationary Gaussian residual with autocorrelation ρ each
//!   stretch's log mean square has variance about CV² = (2/n)·Σ_τ(1 − |τ|/n)ρ(τ)², so
//!   `(K − 1)·var(ln e)/CV²` is about χ²_{K−1}; a drift is found above its quantile at
//!   [`DRIFT_ALPHA`] when the loudest stretch is also at least [`DRIFT_RATIO`] times the
//!   median one.
//!
//! What a test finds counts when it also carries at least [`STRUCTURE_MIN`] of the
//! channel's variance: a structure that is significant and tiny is reported, not
//! called a gap.
//!
//! Every threshold's false-alarm rate is measured on null cases (twins and independent
//! NumPy truths at 1–6 % coloured noise, 100 Hz – 2 kHz) by `benches/independent.py
//! --nulls` and written to `docs/benchmarks.md`.
//!
//! The channel's **noise floor** is then one that does not come from the model judged:
//! the sensor noise given in the measurement description where there is one
//! ([`FloorSource::Description`]); otherwise the part of the measured channel incoherent
//! with the prediction less what these tests found structured in the residual
//! ([`FloorSource::Residual`]), which leaves the residual's broadband, noise-like level.

mod drift;
mod lines;
mod state;
#[cfg(test)]
mod tests;

use serde::Serialize;

use self::drift::drift;
pub use self::drift::{DRIFT_ALPHA, DRIFT_RATIO, Nonstationarity, SEGMENTS};
pub use self::lines::{HELD_OUT_ONLY, LINE_ALPHA_HELD_OUT_ONLY};
pub use self::lines::{LINE_ALPHA, LINE_SHARE, Line};
use self::lines::{scale_with_speed, spectral_lines, spectral_lines_loose, strict_line_at};
use self::state::{Features, grams, predictability, state_dependence};

/// Lags of the other channels' residuals in the shared-residual test (s).
pub const SHARED_LAGS: [f64; 5] = [-0.08, -0.04, 0.0, 0.04, 0.08];
pub use self::state::{
    BINS, ETA_MIN, LAGS, PREDICT_MIN, Predictability, STATE_Z, SURROGATES, StateDependence,
};
use crate::diagnose::compare::{Case, Comparison, Group, shaped};
use frw_core::channels::Channels;
use frw_core::vehicle::STATIONS;

/// Multiple of a channel's texture floor ([`crate::diagnose::texture`]) that what
/// follows the states, or is shared with other channels, must carry to count.
pub const TEXTURE_FACTOR: f64 = 2.0;

/// Least power (a share of the channel's variance, NMSE units: NRMSE 1.7 %) that what a
/// test finds must carry for it to count: a significant structure below it is reported
/// and does not make a channel unfit.
pub const STRUCTURE_MIN: f64 = 3e-4;
/// Least size of a spectral line (NMSE units): a tenth of [`STRUCTURE_MIN`].
pub const LINE_MIN: f64 = 0.1 * STRUCTURE_MIN;

/// Where a channel's noise floor comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FloorSource {
    /// The sensor noise given in the measurement description (`noise` or
    /// `noise_density`).
    Description,
    /// The residual's noise-like part: the measured channel's part incoherent with the
    /// prediction, less the structure the residual tests found.
    Residual,
}

/// One channel's residual tests on the held-out run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResidualCheck {
    /// Channel.
    pub channel: String,
    /// The noise floor the channel is judged against (NMSE units).
    pub floor: f64,
    /// Where it comes from.
    pub floor_source: FloorSource,
    /// The measured channel's part incoherent with the prediction (NMSE units): kept as
    /// information, no longer a licence to call a gap noise.
    pub floor_incoherent: f64,
    /// What road texture finer than the measured road resolves would leave on the
    /// channel (NMSE units, [`crate::diagnose::texture`]).
    pub floor_texture: f64,
    /// Lines found, strongest first.
    pub lines: Vec<Line>,
    /// The strongest state dependence found.
    pub state: Option<StateDependence>,
    /// How far the model's states and their recent history predict the residual.
    pub predicted: Option<Predictability>,
    /// How far the other channels' residuals predict it (sensor noise is independent
    /// from sensor to sensor; a response the model lacks is not).
    pub shared: Option<Predictability>,
    /// A drift of the residual's level.
    pub nonstationarity: Option<Nonstationarity>,
    /// Share of the residual's variance the lines and the conditional mean carry.
    pub structured: f64,
    /// Whether every test passed: the residual looks like noise.
    pub passed: bool,
    /// What failed, in words (empty when every test passed).
    pub finding: String,
    /// What the states or the other residuals predict where it showed on one physical
    /// group of channels only: reported, not counted (empty otherwise).
    pub uncounted: String,
    /// Lines of the held-out run's residual that the fit run does not replicate
    /// ([`HELD_OUT_ONLY`]) and that fall short of [`LINE_ALPHA_HELD_OUT_ONLY`]:
    /// reported, not counted.
    pub held_out_only: Vec<Line>,
    /// The nearest library form of what was found, if any.
    pub nearest: Option<String>,
}

/// The channel's residual over the case's window, samples the data-quality checks
/// masked set to zero.
fn residual(case: &Case, cmp: &Comparison, c: usize) -> Vec<f64> {
    let m = &case.measured[c];
    let p = &cmp.predicted[c];
    case.window
        .clone()
        .map(|k| if case.kept(c, k) { m[k] - p[k] } else { 0.0 })
        .collect()
}

/// The residual tests of every channel of held-out `case` compared by `cmp` (the
/// simulation `sim`), with the same model's comparison on the fit run `fit` for the
/// lines' scaling with speed. `incoherent` is each channel's incoherent part (NMSE
/// units) and `described` each channel's described noise floor, if any.
pub(crate) fn check(
    case: &Case,
    cmp: &Comparison,
    sim: &Channels,
    fit: Option<(&Case, &Comparison)>,
    incoherent: &[f64],
    described: &[Option<f64>],
    texture: &[f64],
) -> Vec<ResidualCheck> {
    let fs = case.run.fs;
    let w = case.window.clone();
    let states = state_variables(sim, &w, fs, case.band);
    let features = Features::new(&states, fs);
    let grams = grams(&features, w.len());
    let v_hold = case.run.speed_range();
    let v_hold = 0.5 * (v_hold.0 + v_hold.1);
    // every channel's residual; for the shared-residual test, each less its part
    // coherent with its own prediction (a linear error any road-driven channel would
    // share with the others), and the others' lagged copies of that
    let residuals: Vec<(String, Vec<f64>)> = (0..case.measured.len())
        .map(|c| (case.run.channels[c].0.clone(), residual(case, cmp, c)))
        .collect();
    let nperseg = ((4.0 * fs).round() as usize).min(w.len() / 4);
    let remainders: Vec<(String, Vec<f64>)> = residuals
        .iter()
        .enumerate()
        .map(|(c, (name, r))| {
            let p: Vec<f64> = w.clone().map(|k| cmp.predicted[c][k]).collect();
            (name.clone(), state::less_coherent(r, &p, fs, nperseg))
        })
        .collect();
    let lags: Vec<isize> = SHARED_LAGS
        .iter()
        .map(|l| (l * fs).round() as isize)
        .collect();
    let others = Features::lagged(&remainders, &lags);
    let other_grams = state::grams(&others, w.len());
    let found: Vec<Found> = (0..case.measured.len())
        .map(|c| {
            let r = residuals[c].1.clone();
            let var = r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64;
            let mut lines = if var > 0.0 {
                spectral_lines(&r, fs, case.band)
            } else {
                vec![]
            };
            if let Some((fc, fcmp)) = fit {
                let rf = residual(fc, fcmp, c);
                let v_fit = fc.run.speed_range();
                let v_fit = 0.5 * (v_fit.0 + v_fit.1);
                let fit_lines = spectral_lines_loose(&rf, fc.run.fs, fc.band);
                for l in &mut lines {
                    scale_with_speed(l, &fit_lines, fc.band, v_hold, v_fit);
                }
            }
            for l in &mut lines {
                l.spatial_period = v_hold / l.frequency;
            }
            let level: Vec<f64> = w.clone().map(|k| cmp.predicted[c][k]).collect();
            let mut vars: Vec<(&str, &[f64])> = states
                .iter()
                .map(|(n, v)| (n.as_str(), v.as_slice()))
                .collect();
            vars.push(("level", &level));
            let state = if var > 0.0 {
                state_dependence(&r, &vars)
            } else {
                None
            };
            let predicted = Some(&grams)
                .filter(|_| var > 0.0)
                .and_then(|g| predictability(&r, &features, g, None))
                .filter(|p| p.r2 >= PREDICT_MIN);
            let shared = Some(&other_grams)
                .filter(|_| var > 0.0 && residuals.len() > 1)
                .and_then(|g| predictability(&remainders[c].1, &others, g, Some(c)))
                .filter(|p| p.r2 >= PREDICT_MIN);
            let nonstationarity = if var > 0.0 {
                drift(&r, &level, fs, case.run.t0 + w.start as f64 / fs)
            } else {
                None
            };
            let nmse = cmp.nmse[c];
            // what each test found, in NMSE units: below STRUCTURE_MIN it does not count
            let matters = |share: f64| share * nmse >= STRUCTURE_MIN;
            // a line is told from noise by its narrowness and its significance: its
            // size need only reach LINE_MIN, a tenth of the broadband tests' gate; one
            // the fit run does not replicate counts only at the stricter rate, and is
            // reported otherwise
            lines.retain(|l| l.share * nmse >= LINE_MIN);
            let (lines, unreplicated): (Vec<Line>, Vec<Line>) = lines.into_iter().partition(|l| {
                l.scaling != HELD_OUT_ONLY || strict_line_at(&r, fs, case.band, l.frequency)
            });
            // what follows the states, or is shared, must also stand above what road
            // texture finer than the measured road would leave
            let beyond = |share: f64| matters(share) && share * nmse >= TEXTURE_FACTOR * texture[c];
            let state = state.filter(|s| beyond(s.eta2));
            let predicted = predicted.filter(|p| beyond(p.r2));
            let shared = shared.filter(|p| beyond(p.r2));
            let nonstationarity = nonstationarity
                .filter(|d| beyond((d.ratio - 1.0) / (SEGMENTS as f64 - 1.0 + d.ratio)));
            Found {
                channel: case.run.channels[c].0.clone(),
                lines,
                unreplicated,
                state,
                predicted,
                shared,
                nonstationarity,
                nmse,
                incoherent: incoherent[c],
                described: described[c],
                texture: texture[c],
            }
        })
        .collect();
    // a mechanism the vehicle model lacks couples its hull, suspensions and wheels: what
    // the states or the other residuals predict counts when it shows on channels of two
    // physical groups at least; on one alone (the wheel accelerometers' response to road
    // texture finer than the measured road resolves, one family's sensors) it is reported
    // and not counted
    let groups: std::collections::HashSet<Group> = found
        .iter()
        .filter(|f| f.predicted.is_some() || f.shared.is_some())
        .map(|f| Group::of(&f.channel))
        .collect();
    let counted = groups.len() >= 2;
    found.into_iter().map(|f| f.assemble(counted)).collect()
}

/// One channel's findings, before the verdict on them.
struct Found {
    channel: String,
    lines: Vec<Line>,
    /// Lines the fit run does not replicate, short of the stricter rate: not counted.
    unreplicated: Vec<Line>,
    state: Option<StateDependence>,
    predicted: Option<Predictability>,
    shared: Option<Predictability>,
    nonstationarity: Option<Nonstationarity>,
    nmse: f64,
    incoherent: f64,
    described: Option<f64>,
    texture: f64,
}

impl Found {
    /// The check, what the states or the other residuals predict `counted` or not.
    fn assemble(self, counted: bool) -> ResidualCheck {
        let Found {
            channel,
            lines,
            unreplicated,
            state,
            predicted,
            shared,
            nonstationarity,
            nmse,
            incoherent,
            described,
            texture,
        } = self;
        let uncounted = if counted {
            String::new()
        } else {
            words(&[], None, predicted.as_ref(), shared.as_ref(), None).0
        };
        let (predicted, shared) = if counted {
            (predicted, shared)
        } else {
            (None, None)
        };
        let passed = lines.is_empty()
            && state.is_none()
            && predicted.is_none()
            && shared.is_none()
            && nonstationarity.is_none();
        let state_share = state
            .as_ref()
            .filter(|s| s.moment == "mean")
            .map_or(0.0, |s| s.eta2)
            .max(predicted.as_ref().map_or(0.0, |p| p.r2))
            .max(shared.as_ref().map_or(0.0, |p| p.r2));
        let structured = (lines.iter().map(|l| l.share).sum::<f64>() + state_share).min(1.0);
        let (floor, floor_source) = match described {
            Some(f) => (f, FloorSource::Description),
            None => (
                (incoherent - structured * nmse).max(0.0),
                FloorSource::Residual,
            ),
        };
        let (finding, nearest) = words(
            &lines,
            state.as_ref(),
            predicted.as_ref(),
            shared.as_ref(),
            nonstationarity.as_ref(),
        );
        ResidualCheck {
            channel,
            floor,
            floor_source,
            floor_incoherent: incoherent,
            floor_texture: texture,
            lines,
            state,
            predicted,
            shared,
            nonstationarity,
            structured,
            passed,
            finding,
            uncounted,
            held_out_only: unreplicated,
            nearest,
        }
    }
}

/// Each channel's noise floor from the sensor noise its measurement description gives,
/// if it gives one (NMSE units: the noise's variance over the analysed band over the
/// channel's variance on `case`'s window).
pub(crate) fn described_floors(case: &Case) -> Vec<Option<f64>> {
    let bandwidth = case.band.1 - case.band.0;
    case.run
        .sensors
        .iter()
        .enumerate()
        .map(|(c, s)| {
            s.noise
                .map(|n| n.variance(bandwidth) * case.window.len() as f64 / case.energy[c])
        })
        .collect()
}

/// The library form nearest to a residual that follows state `variable`.
fn nearest_form(variable: &str) -> String {
    if variable.contains("rubber") {
        "rubber_damping or contact_patch (the wheel's rubber)".into()
    } else if variable == "level" {
        "bump_stop, or a sensor that clips or saturates".into()
    } else if variable.ends_with("rate") {
        "friction or damper_asymmetry (a hysteresis or an element with internal state is outside the library)".into()
    } else {
        "bump_stop (a stiffness that changes with deflection)".into()
    }
}

/// What the tests found, in words, and the nearest library form.
fn words(
    lines: &[Line],
    state: Option<&StateDependence>,
    predicted: Option<&Predictability>,
    shared: Option<&Predictability>,
    drift: Option<&Nonstationarity>,
) -> (String, Option<String>) {
    let mut parts = vec![];
    let mut nearest = None;
    if let Some(l) = lines.first() {
        let scaling = match l.scaling.as_str() {
            "order" => format!(
                ", an order of the distance travelled (spatial period {:.3} m; {:.2} Hz on the fit run): a track-shoe, sprocket or wheel out-of-round order, which no library form has",
                l.spatial_period,
                l.fit_frequency.unwrap_or(f64::NAN)
            ),
            "fixed" => " at the same frequency at both speeds: an excitation or a resonance not driven by the road".to_string(),
            HELD_OUT_ONLY => " on the held-out run only (the fit run's band holds it as an order of the distance and at the same frequency, and shows neither): something one run alone carries".to_string(),
            _ => format!(
                " (spatial period {:.3} m if it is an order of the distance travelled; the runs cannot tell an order from a fixed frequency)",
                l.spatial_period
            ),
        };
        parts.push(format!(
            "a spectral line at {:.2} Hz carrying {:.0} % of the residual ({:.0}× its local level){scaling}",
            l.frequency,
            100.0 * l.share,
            l.ratio
        ));
    }
    if let Some(s) = state {
        parts.push(format!(
            "the residual's {} depends on {} (η² = {:.2}, {:.0} null σ): {}",
            s.moment, s.variable, s.eta2, s.z, s.condition
        ));
        nearest = Some(nearest_form(&s.variable));
    }
    if let Some(p) = predicted {
        parts.push(format!(
            "the model's states and their last {:.2} s predict {:.0} % of the residual out of sample, most through {} (a response the model lacks that follows its states and their history: a hysteresis, an element with internal state, a stiffness or damping of another form)",
            LAGS[LAGS.len() - 1],
            100.0 * p.r2,
            p.state
        ));
        if nearest.is_none() {
            nearest = Some(nearest_form(&p.state));
        }
    }
    if let Some(p) = shared {
        parts.push(format!(
            "the other channels' residuals predict {:.0} % of it out of sample, most {}'s (sensor noise is independent from sensor to sensor: a response the model lacks shows on several)",
            100.0 * p.r2,
            p.state
        ));
    }
    if let Some(d) = drift {
        parts.push(format!(
            "the residual's level is not stationary: {:.1}× the median stretch's in {:.1}–{:.1} s",
            d.ratio, d.loudest[0], d.loudest[1]
        ));
    }
    (parts.join("; "), nearest)
}

/// The states the residual is conditioned on and predicted from, over window `w`,
/// limited to the analysed `band` as the residual is (so that nothing taken from them
/// brings content from outside it): each station's deflection, its rate and the wheel's
/// rubber compression rate.
fn state_variables(
    sim: &Channels,
    w: &std::ops::Range<usize>,
    fs: f64,
    band: (f64, f64),
) -> Vec<(String, Vec<f64>)> {
    let col = |n: &str| sim.get(n).expect("dictionary channel");
    let rate = |x: &[f64]| -> Vec<f64> {
        (0..x.len())
            .map(|k| {
                let (a, b) = (k.saturating_sub(1), (k + 1).min(x.len() - 1));
                (x[b] - x[a]) * fs / (b - a).max(1) as f64
            })
            .collect()
    };
    let limited = |x: &[f64]| shaped(x, 0.0, fs, Some(band))[w.clone()].to_vec();
    let mut out = vec![];
    for i in 1..=STATIONS {
        let d = col(&format!("defl_{i}"));
        out.push((format!("defl_{i}"), limited(d)));
        out.push((format!("defl_{i} rate"), limited(&rate(d))));
        let tyre: Vec<f64> = col(&format!("road_{i}"))
            .iter()
            .zip(col(&format!("wheel_z_{i}")))
            .map(|(a, b)| a - b)
            .collect();
        out.push((
            format!("wheel_{i} rubber compression rate"),
            limited(&rate(&tyre)),
        ));
    }
    out
}
