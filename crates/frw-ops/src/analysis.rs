//! `frw road`, `frw modes`, `frw fit-wheel` and `frw spectra`: analyses that run no
//! simulation, each with its report.

use std::path::{Path, PathBuf};

use frw_core::modal::{LinearModel, ModesReport};
use frw_core::road::{BandCheck, Method, Profile, RoadClass, RoadSpec, psd_check};
use frw_core::spectra::{Band, Peak, band_levels, find_peaks, welch};
use frw_core::wheel::{FitResult, WheelFit};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use frw_io::scenario_file::ScenarioFile;

/// A profile's PSD against the class's Gd(n) in 1/3-octave bands.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PsdReport {
    /// The road class.
    pub class: RoadClass,
    /// Its Gd(n0) (m³).
    pub gd_n0: f64,
    /// The band checked (cycles/m).
    pub band: (f64, f64),
    /// The 1/3-octave band levels.
    pub bands: Vec<BandCheck>,
    /// Largest |deviation| of the band levels (dB).
    pub max_band_deviation_db: f64,
    /// Whether that is within ±1.5 dB.
    pub within_1_5_db: bool,
}

/// The PSD check of `profile` against `class` (`frw.road.psd_check`).
pub fn psd_report(profile: &Profile, class: RoadClass) -> Result<PsdReport> {
    let c = psd_check(profile, class.gd_n0())?;
    Ok(PsdReport {
        class,
        gd_n0: class.gd_n0(),
        band: c.band,
        within_1_5_db: c.max_band_deviation_db <= 1.5,
        max_band_deviation_db: c.max_band_deviation_db,
        bands: c.bands,
    })
}

/// What `frw road` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoadReport {
    /// The synthesis method.
    pub method: Method,
    /// Its seed.
    pub seed: u64,
    /// Spacing (m).
    pub dx: f64,
    /// Length (m).
    pub length: f64,
    /// Samples.
    pub samples: usize,
    /// RMS elevation (m).
    pub rms: f64,
    /// The PSD check.
    #[serde(flatten)]
    pub check: PsdReport,
    /// The profile's CSV, if written.
    pub output: Option<PathBuf>,
}

/// The shortest road the PSD check reads (m): two 200 m Welch segments.
pub const MIN_CHECKED_LENGTH: f64 = 400.0;

/// What `frw road` is asked for.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoadRequest {
    /// Road class A–H (Table 4).
    pub class: RoadClass,
    /// Length (m), at least [`MIN_CHECKED_LENGTH`].
    pub length: f64,
    /// The synthesis method.
    pub method: Method,
    /// ChaCha20 seed.
    pub seed: u64,
    /// Sample spacing (m).
    pub dx: f64,
    /// Write the profile (x, z) as CSV here.
    pub output: Option<PathBuf>,
}

impl Default for RoadRequest {
    /// 2 km of class D by filtered white noise, seed 1, every 25 mm.
    fn default() -> Self {
        RoadRequest {
            class: RoadClass::D,
            length: 2000.0,
            method: Method::Fwn,
            seed: 1,
            dx: 0.025,
            output: None,
        }
    }
}

/// `frw road`: synthesises a class road, checks its PSD, and writes it if asked.
pub fn road(req: &RoadRequest) -> Result<(Profile, RoadReport)> {
    let RoadRequest {
        class,
        length,
        method,
        seed,
        dx,
        ..
    } = *req;
    if !(length.is_finite() && length >= MIN_CHECKED_LENGTH) {
        return Err(Error::Input(format!(
            "--length {length}: the PSD check needs at least {MIN_CHECKED_LENGTH} m (two 200 m Welch segments)"
        )));
    }
    let profile = RoadSpec::class(class, method, seed, dx).synthesize(length)?;
    let report = RoadReport {
        method,
        seed,
        dx,
        length,
        samples: profile.z().len(),
        rms: frw_core::spectra::rms(profile.z()),
        check: psd_report(&profile, class)?,
        output: req.output.clone(),
    };
    if let Some(p) = &req.output {
        let x: Vec<f64> = (0..profile.z().len())
            .map(|k| profile.x_start() + k as f64 * profile.dx())
            .collect();
        frw_io::csv::write_table(p, &["x", "z"], &[&x, profile.z()])?;
    }
    Ok((profile, report))
}

/// What `frw modes` reports: the scenario and its modes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModesFile {
    /// The scenario file.
    pub scenario: PathBuf,
    /// The modes.
    #[serde(flatten)]
    pub modes: ModesReport,
}

/// What `frw modes` is asked for.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModesRequest {
    /// The scenario TOML file.
    pub scenario: PathBuf,
    /// The wheel stiffness (N/m) at every station; `None`: the tangent stiffness at the
    /// operating point (Table 3 uses 6.24e5).
    pub wheel_stiffness: Option<f64>,
}

/// `frw modes` of a scenario file.
pub fn modes(req: &ModesRequest) -> Result<(ScenarioFile, ModesFile)> {
    let sf = ScenarioFile::load(&req.scenario)?;
    let r = modes_of(&sf, req.wheel_stiffness)?;
    Ok((sf, r))
}

/// The modes of scenario `sf` linearised at its operating point, or with the wheel
/// stiffness `k` (N/m) at every station.
pub fn modes_of(sf: &ScenarioFile, k: Option<f64>) -> Result<ModesFile> {
    let model = sf.scenario.model()?;
    Ok(ModesFile {
        scenario: sf.path.clone(),
        modes: ModesReport::of(&LinearModel::at(&model, k)?),
    })
}

/// What `frw fit-wheel` reports (Table 1).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WheelFitReport {
    /// The load–deflection file.
    pub data: PathBuf,
    /// Its samples.
    pub n: usize,
    /// F = K·δ.
    pub linear: FitResult,
    /// F = k1·δ + k2·δ².
    pub quadratic: FitResult,
    /// The largest deflection (m).
    #[serde(skip)]
    pub max_deflection: f64,
}

/// What `frw fit-wheel` is asked for.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FitWheelRequest {
    /// CSV with columns `deflection` (m) and `load` (N).
    pub data: PathBuf,
}

/// `frw fit-wheel`: fits both stiffness laws to a load–deflection CSV.
pub fn fit_wheel(req: &FitWheelRequest) -> Result<WheelFitReport> {
    let data = req.data.as_path();
    let (x, y) = frw_io::csv::read_load_deflection(data)?;
    let WheelFit { linear, quadratic } = frw_core::wheel::fit(&x, &y)
        .map_err(|e| Error::Input(format!("fitting {}: {e}", data.display())))?;
    Ok(WheelFitReport {
        data: data.to_path_buf(),
        n: x.len(),
        linear,
        quadratic,
        max_deflection: x.iter().fold(0.0f64, |m, v| m.max(*v)),
    })
}

/// What `frw spectra` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpectraReport {
    /// The log.
    pub log: PathBuf,
    /// The channel.
    pub channel: String,
    /// The PSD's unit.
    pub unit: String,
    /// Sample rate (Hz).
    pub fs: f64,
    /// Welch segment length.
    pub nperseg: usize,
    /// Frequencies (Hz).
    pub f: Vec<f64>,
    /// The Welch PSD.
    pub psd: Vec<f64>,
    /// 1/3-octave band levels, 0.5 Hz up to 50 Hz or Nyquist.
    pub bands: Vec<Band>,
    /// Peaks with prominence of 6 dB or more.
    pub peaks: Vec<Peak>,
    /// The PSD's CSV, if written.
    pub output: Option<PathBuf>,
}

/// What `frw spectra` is asked for.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpectraRequest {
    /// The log (MCAP or CSV).
    pub log: PathBuf,
    /// The channel, e.g. `body_acc`.
    pub channel: String,
    /// Welch segment length (samples); `None`: the power of two nearest above 10 s.
    pub nperseg: Option<usize>,
    /// Write the PSD (f, psd) as CSV here.
    pub output: Option<PathBuf>,
}

/// `frw spectra`: the Welch PSD of one channel of a log, its 1/3-octave bands and peaks,
/// written as CSV if asked.
pub fn spectra(req: &SpectraRequest) -> Result<SpectraReport> {
    let mut r = spectra_of(&req.log, &req.channel, req.nperseg)?;
    if let Some(p) = &req.output {
        frw_io::csv::write_table(p, &["f", "psd"], &[&r.f, &r.psd])?;
    }
    r.output = req.output.clone();
    Ok(r)
}

fn spectra_of(log: &Path, channel: &str, nperseg: Option<usize>) -> Result<SpectraReport> {
    let lg = frw_io::mcap_log::read_log(log)?.channels;
    let bad = |m: String| Error::Input(format!("{}: {m}", log.display()));
    let Some(x) = lg.get(channel) else {
        let near = frw_core::channels::nearest(channel, lg.names.iter().map(String::as_str))
            .unwrap_or("body_acc");
        return Err(bad(format!(
            "no channel `{channel}` (did you mean `{near}`?); channels: {}",
            lg.names.join(", ")
        )));
    };
    let t = lg
        .get("t")
        .ok_or_else(|| bad("the log has no t column".into()))?;
    if t.len() < 16 {
        return Err(bad(format!(
            "only {} samples; spectra need at least 16",
            t.len()
        )));
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    if let Some(k) = t
        .windows(2)
        .position(|w| ((w[1] - w[0]) - dt).abs() > 1e-6 * dt)
    {
        return Err(bad(format!(
            "time is not uniformly sampled at sample {} (t = {} s)",
            k + 1,
            t[k]
        )));
    }
    let fs = 1.0 / dt;
    let n = nperseg.unwrap_or_else(|| {
        ((10.0 * fs) as usize)
            .next_power_of_two()
            .min(x.len())
            .max(16)
    });
    let w = welch(x, fs, n)?;
    Ok(SpectraReport {
        log: log.to_path_buf(),
        channel: channel.to_string(),
        unit: format!("{}^2/Hz", frw_core::channels::unit(channel)),
        fs,
        nperseg: n,
        bands: band_levels(&w.f, &w.p, 0.5, (fs / 2.0).min(50.0)),
        peaks: find_peaks(&w.f, &w.p, 6.0),
        f: w.f,
        psd: w.p,
        output: None,
    })
}
