//! The diagnosis's report: every row type of [`Diagnosis`], serialisable as it is — the
//! schema of `frw diagnose --json` read in one place. The last stage, which fills it,
//! is `assemble`.

use serde::{Deserialize, Serialize};

use crate::diagnose::Options;
use crate::diagnose::compare::{Case, Comparison};
use crate::diagnose::gap::Gap;
pub use crate::diagnose::limits::SpeedBand;
use crate::diagnose::quality::Finding;
use crate::diagnose::residual::ResidualCheck;
use crate::diagnose::trend::RunDependence;
pub use crate::diagnose::verdict::{SensorFault, Unfit, VerdictKind};
use frw_core::scenario::Scenario;

/// One fitted parameter in the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamRow {
    /// Scenario key (recalibration rows are factors on it).
    pub key: String,
    /// Unit.
    pub unit: String,
    /// Fitted value.
    pub value: f64,
    /// 1-σ uncertainty (the fit's sandwich covariance).
    pub sigma: f64,
    /// Interval `[low, high]` at the report's [`Diagnosis::level`], within the bounds.
    pub interval: [f64; 2],
    /// Whether the data fix the value: not at a bound, and its interval narrower than
    /// half its range ([`super::intervals::IDENTIFIED_WIDTH`]). An unidentified value is
    /// reported with its interval, not claimed.
    pub identified: bool,
    /// Ended at a bound.
    pub at_bound: bool,
}

/// One candidate, fitted and judged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// Its interval (s) at the report's level, on the first fit run.
    pub delay_interval: [f64; 2],
    /// Gain (negative: polarity flipped).
    pub gain: f64,
    /// Its interval at the report's level, on the first fit run.
    pub gain_interval: [f64; 2],
    /// Offset on the fit run (channel unit).
    pub offset: f64,
    /// Drift beyond the model's on the fit run (channel unit per s), taken out.
    pub drift: f64,
    /// Whether the gain's magnitude ended at a bound of its range.
    pub gain_at_bound: bool,
    /// Whether the fine delay ended at the edge of its search.
    pub delay_at_bound: bool,
}

/// One run's costs under the nominal, the null (recalibrated) and the chosen model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunRow {
    /// Run label.
    pub run: String,
    /// `fit` or `holdout`.
    pub role: String,
    /// Scored times `[start, end]` (s).
    pub window: [f64; 2],
    /// Nominal model's cost.
    pub nominal_cost: f64,
    /// Recalibration's cost.
    pub null_cost: f64,
    /// Chosen model's cost.
    pub chosen_cost: f64,
    /// 1 − chosen·penalty / null: the chosen structure's gain on this run.
    pub gain: f64,
    /// Held-out runs: whether this run alone gives the same answer (the chosen
    /// effects gain at least the threshold; or, when none was claimed, no candidate
    /// does).
    pub holds: Option<bool>,
}

/// One hypothesis's weight: [`OUTSIDE`]'s share of the remaining residual, and for each
/// hypothesis compared the rest times the share of bootstrap resamples of the held-out
/// segments in which the selection, made again on the resample, picks it. The weights
/// add up to one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Weight {
    /// `none` (recalibration alone), `sensor` (recalibration with the sensor faults
    /// found corrected), an effect, effects joined by `+`, or [`OUTSIDE`].
    pub hypothesis: String,
    /// Its weight (0–1).
    pub weight: f64,
}

/// The hypothesis "none of those compared": a mechanism outside them. Its weight is the
/// share of the chosen model's held-out residual beyond the channels' floors (their
/// noise and their inputs' errors), which no hypothesis compared explains.
pub const OUTSIDE: &str = "outside";

/// The answer to "which effect".
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// Effect, none, sensor or unexplained.
    pub kind: VerdictKind,
    /// The effects claimed, in the order chosen.
    pub effects: Vec<String>,
    /// A library form that explains each run on its own with values that change between
    /// them ([`super::trend`]).
    pub run_dependent: Option<RunDependence>,
    /// Each claimed effect's share of the held-out gain over recalibration (they add up
    /// to one), in the order chosen.
    pub effect_shares: Vec<(String, f64)>,
    /// Bootstrap share in which the first verdict holds (0–1).
    pub confidence: f64,
    /// Every hypothesis's weight, heaviest first: `none` (or `sensor`), each single
    /// effect, the combination chosen.
    pub weights: Vec<Weight>,
    /// First effect's gain minus the runner-up's.
    pub margin: f64,
    /// The best single candidate's name and gain, claimed or not.
    pub best: String,
    /// Its gain over the null.
    pub best_gain: f64,
    /// Whether the claim is weak: confidence below 0.8, a claimed effect's parameter at
    /// a bound, or channels left unfit.
    pub low_confidence: bool,
    /// Share of the recalibrated model's excess over the noise floor that the chosen
    /// model removes (1 when nothing was in excess; see [`super::verdict`]).
    pub excess_removed: f64,
    /// Channels the final model leaves above their noise floor.
    pub unfit: Vec<Unfit>,
    /// Sensor faults found (corrected in every fit).
    pub sensor_faults: Vec<SensorFault>,
    /// Data-quality findings (masked, dropped, repaired or noted before any fit).
    pub data_quality: Vec<Finding>,
    /// Each channel's residual tests on the held-out run, with its noise floor.
    pub residual_tests: Vec<ResidualCheck>,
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
    /// The spread of the value between runs beyond their own uncertainty (1 σ, same
    /// unit; 0 when the difference is within it): the random effect of
    /// [`super::intervals::between_runs`], which widens the value's interval.
    pub between: f64,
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

/// One run's measured inputs as the diagnosis took them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InputRow {
    /// Run label.
    pub run: String,
    /// The road channel's error estimated from its spectrum (its noise and folded texture
    /// as one flat PSD), where one was found, or a course's described one (in time, as
    /// the run's wheels met it): the model then drove over the road's Wiener estimate
    /// ([`crate::diagnose::inputs`]). `None`: the road was taken as measured.
    pub road_error: Option<crate::diagnose::inputs::RoadError>,
}

/// The whole answer.
#[derive(Debug, Clone, Serialize)]
pub struct Diagnosis {
    /// Fit run label (the first, when several were fitted jointly).
    pub fit_run: String,
    /// Held-out run label (the first: the one whose gap is reported in detail).
    pub holdout_run: String,
    /// Every run scored, fit and held out.
    pub runs: Vec<RunRow>,
    /// Whether the verdict holds on every held-out run.
    pub holds_on_every_run: bool,
    /// Each run's measured inputs: the road channel's own error, where it was found.
    pub inputs: Vec<InputRow>,
    /// The logger's anti-alias filter the model's outputs went through: described,
    /// detected or assumed.
    pub logger: Option<crate::diagnose::logger::LoggerFilter>,
    /// The roads estimated from the vehicle's own channels (runs without a road, or
    /// every run under `road = "estimate"`), fit runs first.
    pub roads: Vec<crate::diagnose::road_estimate::EstimatedRoad>,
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
    /// Coverage level of every interval in the report (0.90).
    pub level: f64,
    /// Parameters of the chosen model.
    pub params: Vec<ParamRow>,
    /// Their drift between runs.
    pub drift: Vec<Drift>,
    /// 7. The corrected model's limited speeds, each with its band.
    pub limits: Vec<SpeedBand>,
    /// The chosen model as a scenario.
    pub corrected: Scenario,
    /// PSD overlays on the held-out run.
    pub spectra: Vec<SpectrumRow>,
    /// Simulations run in all.
    pub simulations: usize,
    /// The held-out run over its scored window, measured and as each model predicts it
    /// (for a log; left out of the serialised report).
    #[serde(skip)]
    pub traces: Traces,
}

/// The first held-out run over its scored window, measured and predicted, as the cost
/// compares them: in the analysed band, at the analysis rate, each channel's sensor
/// model (delay, gain, offset) applied to the predictions, in the channel's units.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Traces {
    /// Run label.
    pub run: String,
    /// Time (s) of each sample.
    pub t: Vec<f64>,
    /// Channel names.
    pub channels: Vec<String>,
    /// Measured, one row per channel.
    pub measured: Vec<Vec<f64>>,
    /// The nominal model's prediction.
    pub nominal: Vec<Vec<f64>>,
    /// The recalibrated model's (the null hypothesis: base parameters refitted, no effect).
    pub recalibrated: Vec<Vec<f64>>,
    /// The chosen (corrected) model's.
    pub corrected: Vec<Vec<f64>>,
}

impl Traces {
    /// The traces of `case` over its window from the comparisons of the three models.
    pub(super) fn of(
        case: &Case,
        nominal: &Comparison,
        recalibrated: &Comparison,
        corrected: &Comparison,
    ) -> Self {
        let w = case.window.clone();
        let cut = |rows: &[Vec<f64>]| -> Vec<Vec<f64>> {
            rows.iter().map(|r| r[w.clone()].to_vec()).collect()
        };
        Traces {
            run: case.run.label.clone(),
            t: w.clone()
                .map(|k| case.run.t0 + k as f64 / case.run.fs)
                .collect(),
            channels: case.run.channels.iter().map(|c| c.0.clone()).collect(),
            measured: cut(&case.measured),
            nominal: cut(&nominal.predicted),
            recalibrated: cut(&recalibrated.predicted),
            corrected: cut(&corrected.predicted),
        }
    }
}
