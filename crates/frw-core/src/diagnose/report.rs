//! The diagnosis's report: every row type of [`Diagnosis`], serialisable as it is.

use serde::Serialize;

use crate::diagnose::Options;
use crate::diagnose::gap::Gap;
use crate::scenario::Scenario;

/// One fitted parameter in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamRow {
    /// Scenario key (recalibration rows are factors on it).
    pub key: String,
    /// Unit.
    pub unit: String,
    /// Fitted value.
    pub value: f64,
    /// 1-σ uncertainty.
    pub sigma: f64,
    /// Ended at a bound.
    pub at_bound: bool,
}

/// One candidate, fitted and judged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CandidateRow {
    /// `recalibration`, an effect, or effects joined by `+`.
    pub name: String,
    /// Number of effect parameters (beyond recalibration).
    pub extra_params: usize,
    /// Cost on the fit run.
    pub fit_cost: f64,
    /// Cost on the held-out run.
    pub holdout_cost: f64,
    /// Penalised held-out score.
    pub score: f64,
    /// 1 − score/score of the structure it extends (the null, or the effects chosen
    /// before it).
    pub gain: f64,
    /// Parameters.
    pub params: Vec<ParamRow>,
    /// Simulations its fit took.
    pub simulations: usize,
}

/// A sensor's artefacts as fitted (with the final model).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorRow {
    /// Channel.
    pub channel: String,
    /// Delay (s).
    pub delay: f64,
    /// Gain (negative: polarity flipped).
    pub gain: f64,
    /// Offset on the fit run (channel unit).
    pub offset: f64,
    /// Drift beyond the model's on the fit run (channel unit per s), taken out.
    pub drift: f64,
    /// Whether the gain's magnitude ended at a bound of its range.
    pub gain_at_bound: bool,
    /// Whether the fine delay ended at the edge of its search.
    pub delay_at_bound: bool,
}

/// The kind of answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VerdictKind {
    /// One or more library effects close the gap.
    Effect,
    /// Recalibration leaves every channel at its noise floor: the model's structure fits.
    None,
    /// Sensor faults (delay, polarity) explain the gap; with them corrected every channel
    /// is at its noise floor.
    Sensor,
    /// A gap remains on some channel that no candidate closes: a mechanism outside the
    /// library (or a sensor fault of a kind not modelled).
    Unexplained,
}

impl VerdictKind {
    /// Its name in reports: `effect`, `none`, `sensor` or `unexplained`.
    pub fn name(self) -> &'static str {
        match self {
            VerdictKind::Effect => "effect",
            VerdictKind::None => "none",
            VerdictKind::Sensor => "sensor",
            VerdictKind::Unexplained => "unexplained",
        }
    }
}

impl std::fmt::Display for VerdictKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A channel the final model does not fit on the held-out run, and what its gap looks
/// like.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Unfit {
    /// Channel.
    pub channel: String,
    /// Held-out NMSE of the final model.
    pub nmse: f64,
    /// The channel's noise floor (NMSE units).
    pub floor: f64,
    /// Road-coherent part of the residual (fraction of the measured variance).
    pub coherent_nmse: f64,
    /// Whether the residual is coherent with the road (above the unexplained level).
    pub road_coherent: bool,
    /// Centre (Hz) of the 1/3-octave band carrying most of its residual.
    pub band: f64,
    /// That band's share of the channel's residual.
    pub band_share: f64,
    /// Measured minus model level in that band (dB).
    pub band_diff_db: f64,
    /// The state condition under which its gap concentrates most, if any does (lift >
    /// 1.5), with the lift.
    pub condition: Option<(String, f64)>,
    /// What it looks like, in words.
    pub description: String,
}

/// A sensor fault: a channel whose own sensor, not the physics, makes the gap.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorFault {
    /// Channel.
    pub channel: String,
    /// What is wrong: `delay`, `polarity`, or both.
    pub faults: Vec<String>,
    /// Fitted delay (s).
    pub delay: f64,
    /// Fitted gain (negative: flipped).
    pub gain: f64,
    /// Held-out NMSE with a normal sensor (the other channels' delay, positive polarity).
    pub nmse_uncorrected: f64,
    /// Held-out NMSE with the fitted sensor.
    pub nmse_corrected: f64,
    /// The correction, in words.
    pub correction: String,
}

/// The answer to "which effect".
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// Effect, none, sensor or unexplained.
    pub kind: VerdictKind,
    /// The effects claimed, in the order chosen.
    pub effects: Vec<String>,
    /// Bootstrap share in which the first verdict holds (0–1).
    pub confidence: f64,
    /// First effect's gain minus the runner-up's.
    pub margin: f64,
    /// The best single candidate's name and gain, claimed or not.
    pub best: String,
    /// Its gain over the null.
    pub best_gain: f64,
    /// Whether the claim is weak: confidence below 0.8, a claimed effect's parameter at
    /// a bound, or channels left unfit.
    pub low_confidence: bool,
    /// Channels the final model leaves above their noise floor.
    pub unfit: Vec<Unfit>,
    /// Sensor faults found (corrected in every fit).
    pub sensor_faults: Vec<SensorFault>,
    /// One sentence.
    pub message: String,
}

/// Held-out gap before and after for one channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShrinkRow {
    /// Channel.
    pub channel: String,
    /// NRMSE with the nominal model.
    pub before: f64,
    /// NRMSE with the chosen model.
    pub after: f64,
    /// Change (%).
    pub change_percent: f64,
}

/// How far the gap shrinks on the held-out run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Shrink {
    /// Nominal model (sensor artefacts fitted).
    pub nominal_cost: f64,
    /// Recalibration only.
    pub null_cost: f64,
    /// The chosen model.
    pub chosen_cost: f64,
    /// 1 − chosen/nominal.
    pub total_fraction: f64,
    /// Per channel.
    pub channels: Vec<ShrinkRow>,
    /// Per channel and band: before and after level differences (dB), channel-major.
    pub bands: Vec<(String, f64, f64, f64)>,
}

/// Evidence for the chosen effect: the gap under each state condition and the
/// residual's road coherence by band, before (null) and after (chosen).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fingerprint {
    /// Condition name, gap lift before, after.
    pub conditions: Vec<(String, f64, f64)>,
    /// Channel, band centre, residual (fraction of variance) before, after, coherence
    /// before, after.
    pub bands: Vec<(String, f64, f64, f64, f64, f64)>,
}

/// A parameter refitted on the held-out run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Drift {
    /// Key.
    pub key: String,
    /// Fit-run value.
    pub fit: f64,
    /// Held-out value.
    pub holdout: f64,
    /// |difference| over the combined σ.
    pub z: f64,
    /// Whether z > 3.
    pub drifted: bool,
}

/// Measured and predicted PSDs of one channel on the held-out run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpectrumRow {
    /// Channel.
    pub channel: String,
    /// Frequencies (Hz), the analysed band.
    pub f: Vec<f64>,
    /// Measured PSD (unit²/Hz).
    pub measured: Vec<f64>,
    /// Nominal model's.
    pub nominal: Vec<f64>,
    /// Chosen model's.
    pub corrected: Vec<f64>,
}

/// The whole answer.
#[derive(Debug, Clone, Serialize)]
pub struct Diagnosis {
    /// Fit run label.
    pub fit_run: String,
    /// Held-out run label.
    pub holdout_run: String,
    /// Whether one run was split in time.
    pub split: bool,
    /// Scored times `[start, end]` (s) of the fit and held-out data.
    pub windows: [[f64; 2]; 2],
    /// Options used.
    pub options: Options,
    /// The analysed band: lowest and highest 1/3-octave centres (Hz).
    pub band: [f64; 2],
    /// Rate the measured channels were analysed at (Hz): the logged rate, or that
    /// divided by an integer after an anti-alias low-pass.
    pub analysis_rate: f64,
    /// 1. Where the nominal model's gap lies, on the fit run.
    pub gap_fit: Gap,
    /// … and on the held-out run.
    pub gap_holdout: Gap,
    /// 2. Every candidate tried, single effects first, then combinations.
    pub candidates: Vec<CandidateRow>,
    /// The verdict.
    pub verdict: Verdict,
    /// Sensor artefacts.
    pub sensors: Vec<SensorRow>,
    /// Evidence.
    pub fingerprint: Fingerprint,
    /// 3. The shrink.
    pub shrink: Shrink,
    /// Parameters of the chosen model.
    pub params: Vec<ParamRow>,
    /// Their drift between runs.
    pub drift: Vec<Drift>,
    /// The chosen model as a scenario.
    pub corrected: Scenario,
    /// PSD overlays on the held-out run.
    pub spectra: Vec<SpectrumRow>,
    /// Simulations run in all.
    pub simulations: usize,
}
