//! `frw._frw`: the compiled core of the `frw` Python package.
//!
//! Scenarios cross the boundary as canonical JSON text (the Python `Scenario` holds a
//! dict); arrays as numpy float64/complex128. Long computations run with the GIL released
//! (`py.detach`), so Python threads simulate in parallel. Errors are raised as the Python
//! classes of `frw.errors`: `InputError` (a `ValueError`) for bad input, `FileError` (an
//! `OSError`) for files that cannot be read or written.

use std::path::{Path, PathBuf};

use frw_core::channels::{Channels, NAMES};
use frw_core::comfort;
use frw_core::diagnose::measured::MeasuredRun;
use frw_core::metrics::{ChannelStats, channel_stats};
use frw_core::modal::{LinearModel, ModesReport, frf as model_frf, response_psd as model_psd};
use frw_core::road::{Method, RoadClass, RoadSpec};
use frw_core::scenario::Scenario;
use frw_core::spectra;
use frw_io::scenario_file::ScenarioFile;
use num_complex::Complex64;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyType;

/// Which Python class an error becomes.
enum Kind {
    Input,
    File,
}

fn raise(kind: Kind, msg: String) -> PyErr {
    let name = match kind {
        Kind::Input => "InputError",
        Kind::File => "FileError",
    };
    Python::attach(|py| {
        match py
            .import("frw.errors")
            .and_then(|m| m.getattr(name))
            .and_then(|c| Ok(c.cast_into::<PyType>()?))
        {
            Ok(cls) => PyErr::from_type(cls, msg),
            Err(e) => e,
        }
    })
}

fn io_err(e: frw_io::Error) -> PyErr {
    let kind = if e.is_io() { Kind::File } else { Kind::Input };
    raise(kind, e.to_string())
}

fn core_err(e: frw_core::Error) -> PyErr {
    raise(Kind::Input, e.to_string())
}

fn json_err(e: serde_json::Error) -> PyErr {
    raise(Kind::Input, format!("scenario: {e}"))
}

fn vec(a: &PyReadonlyArray1<'_, f64>) -> Vec<f64> {
    a.as_array().iter().copied().collect()
}

/// Parses and validates scenario JSON; `path` names it in errors and resolves the profile.
fn scenario_file(json: &str, path: &str) -> PyResult<ScenarioFile> {
    let sc: Scenario = serde_json::from_str(json).map_err(json_err)?;
    let text = frw_io::scenario_file::to_toml(&sc);
    ScenarioFile::parse(&text, Path::new(path)).map_err(io_err)
}

/// TOML text → canonical scenario JSON (validated). `path` is used in messages.
#[pyfunction]
fn parse_toml(text: &str, path: &str) -> PyResult<String> {
    let sf = ScenarioFile::parse(text, Path::new(path)).map_err(io_err)?;
    serde_json::to_string(&sf.scenario).map_err(json_err)
}

/// Reads a scenario file → (canonical JSON, TOML text as read).
#[pyfunction]
fn load_toml(path: PathBuf) -> PyResult<(String, String)> {
    let sf = ScenarioFile::load(&path).map_err(io_err)?;
    Ok((
        serde_json::to_string(&sf.scenario).map_err(json_err)?,
        sf.text,
    ))
}

/// Validates scenario JSON (e.g. after edits in Python) → canonical JSON.
#[pyfunction]
fn validate(json: &str, path: &str) -> PyResult<String> {
    let sf = scenario_file(json, path)?;
    serde_json::to_string(&sf.scenario).map_err(json_err)
}

/// Scenario JSON → TOML text.
#[pyfunction]
fn to_toml(json: &str) -> PyResult<String> {
    let sc: Scenario = serde_json::from_str(json).map_err(json_err)?;
    Ok(frw_io::scenario_file::to_toml(&sc))
}

type Columns<'py> = Vec<Bound<'py, PyArray1<f64>>>;
type Pair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);
type Table<'py> = (Vec<String>, Columns<'py>, String);
type ComplexColumns<'py> = (Vec<String>, Vec<Bound<'py, PyArray1<Complex64>>>);

fn columns<'py>(py: Python<'py>, ch: Vec<Vec<f64>>) -> Columns<'py> {
    ch.into_iter().map(|c| PyArray1::from_vec(py, c)).collect()
}

/// Simulates → (channel names, columns, info JSON: static loads, mode, output rate, road).
#[pyfunction]
fn simulate<'py>(py: Python<'py>, json: &str, path: &str) -> PyResult<Table<'py>> {
    let sf = scenario_file(json, path)?;
    let (ch, info) = py
        .detach(|| -> Result<(Channels, serde_json::Value), frw_io::Error> {
            let sim = sf.simulation()?;
            let ch = sim.run_collect()?;
            let info = serde_json::json!({
                "static_load": sim.model.op.static_load,
                "delta0": sim.model.op.delta0,
                "mode": sim.model.mode,
                "output_rate": sim.output_rate(),
                "max_stable_dt": sim.max_stable_dt,
                "road_x0": sim.road.x_start(),
                "road_dx": sim.road.dx(),
            });
            Ok((ch, info))
        })
        .map_err(io_err)?;
    Ok((
        NAMES.iter().map(|s| s.to_string()).collect(),
        columns(py, ch.columns),
        info.to_string(),
    ))
}

/// The scenario's road profile → (x, z) (synthesised with its fade-in, or read).
#[pyfunction]
fn scenario_road<'py>(py: Python<'py>, json: &str, path: &str) -> PyResult<Pair<'py>> {
    let sf = scenario_file(json, path)?;
    let sim = py.detach(|| sf.simulation()).map_err(io_err)?;
    let r = &sim.road;
    let x: Vec<f64> = (0..r.z().len())
        .map(|k| r.x_start() + k as f64 * r.dx())
        .collect();
    Ok((PyArray1::from_vec(py, x), PyArray1::from_slice(py, r.z())))
}

/// Reads an frw log (.mcap or .csv) → (names, columns, metadata JSON).
#[pyfunction]
fn read_log<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Table<'py>> {
    let log = py
        .detach(|| frw_io::mcap_log::read_log(&path))
        .map_err(io_err)?;
    let md = serde_json::to_string(&log.metadata).map_err(json_err)?;
    Ok((log.names, columns(py, log.columns), md))
}

/// A measured run from Python: a file path, or (names, columns).
#[derive(FromPyObject)]
enum RunArg<'py> {
    Columns(Vec<String>, Vec<PyReadonlyArray1<'py, f64>>),
    Path(PathBuf),
}

fn measured(arg: RunArg<'_>, label: &str, speed: Option<f64>) -> PyResult<MeasuredRun> {
    match arg {
        RunArg::Path(p) => frw_io::measured::read_measured(&p, speed).map_err(io_err),
        RunArg::Columns(names, cols) => {
            let cols: Vec<Vec<f64>> = cols.iter().map(vec).collect();
            MeasuredRun::new(label, &names, &cols, speed).map_err(core_err)
        }
    }
}

/// The sim-to-real diagnosis (`frw diagnose`) → the diagnosis as JSON.
#[pyfunction]
#[pyo3(signature = (json, path, fit, holdout, options))]
fn diagnose(
    py: Python<'_>,
    json: &str,
    path: &str,
    fit: RunArg<'_>,
    holdout: Option<RunArg<'_>>,
    options: &str,
) -> PyResult<String> {
    let sf = scenario_file(json, path)?;
    let opt: frw_core::diagnose::Options = serde_json::from_str(options)
        .map_err(|e| raise(Kind::Input, format!("diagnose options: {e}")))?;
    let speed = sf.scenario.run.speed.constant("run.speed").ok();
    let fit = measured(fit, "fit", speed)?;
    let holdout = holdout.map(|h| measured(h, "holdout", speed)).transpose()?;
    let d = py
        .detach(|| frw_core::diagnose::diagnose(&sf.scenario, fit, holdout, &opt))
        .map_err(core_err)?;
    serde_json::to_string(&d).map_err(json_err)
}

/// A measurement description from Python: a TOML path, or the description as a dict
/// with the directory its file names are relative to.
#[derive(FromPyObject)]
enum MeasurementArg<'py> {
    Path(PathBuf),
    Spec(Bound<'py, PyAny>, PathBuf),
}

/// The diagnosis of a measurement description (`frw diagnose --measurement`) → a dict
/// {"diagnosis": ..., "runs": [...]}, built from the report types directly (no JSON
/// text); `options` is a dict of the diagnosis options.
#[pyfunction]
#[pyo3(signature = (json, path, measurement, options))]
fn diagnose_measurement<'py>(
    py: Python<'py>,
    json: &str,
    path: &str,
    measurement: MeasurementArg<'py>,
    options: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let sf = scenario_file(json, path)?;
    let opt: frw_core::diagnose::Options = pythonize::depythonize(options)
        .map_err(|e| raise(Kind::Input, format!("diagnose options: {e}")))?;
    opt.validate().map_err(core_err)?;
    let mf = match measurement {
        MeasurementArg::Path(p) => {
            frw_io::measurement::MeasurementFile::load(&p).map_err(io_err)?
        }
        MeasurementArg::Spec(spec, base) => {
            let spec: frw_core::measurement::MeasurementSpec = pythonize::depythonize(&spec)
                .map_err(|e| raise(Kind::Input, format!("measurement: {e}")))?;
            frw_io::measurement::MeasurementFile::from_spec(spec, &base).map_err(io_err)?
        }
    };
    let md = py
        .detach(|| mf.diagnose(&sf.scenario, &opt))
        .map_err(io_err)?;
    pythonize::pythonize(py, &md).map_err(|e| raise(Kind::Input, e.to_string()))
}

/// A twin case for Python: answer JSON, then the fit and held-out runs as (names, columns).
type TwinCase<'py> = (
    String,
    (Vec<String>, Columns<'py>),
    (Vec<String>, Columns<'py>),
);

/// One `frw twin` case → (answer JSON, fit (names, columns), held-out (names, columns)).
#[pyfunction]
fn twin_case<'py>(
    py: Python<'py>,
    json: &str,
    path: &str,
    hidden: &str,
    seed: u64,
    duration: f64,
) -> PyResult<TwinCase<'py>> {
    let sf = scenario_file(json, path)?;
    let h = frw_core::twin::Hidden::parse(hidden).ok_or_else(|| {
        raise(
            Kind::Input,
            format!("unknown hidden effect `{hidden}`: give none, hull_bending, quadratic_wheel_damper, sensor_delay, sensor_polarity, a candidate name or two joined by +"),
        )
    })?;
    let opt = frw_core::twin::TwinOptions {
        duration,
        ..Default::default()
    };
    let (answer, [a, b]) = py
        .detach(|| frw_core::twin::make_case(&sf.scenario, h, seed, &opt))
        .map_err(core_err)?;
    let answer = serde_json::to_string(&answer).map_err(json_err)?;
    Ok((
        answer,
        (a.names, columns(py, a.columns)),
        (b.names, columns(py, b.columns)),
    ))
}

/// Tables 5–7 statistics and ISO 2631-1 comfort of named columns → JSON.
#[pyfunction]
fn metrics(
    py: Python<'_>,
    names: Vec<String>,
    cols: Vec<PyReadonlyArray1<'_, f64>>,
    fs: f64,
    seat_x: f64,
) -> PyResult<String> {
    let data: Vec<Vec<f64>> = cols.iter().map(vec).collect();
    py.detach(|| -> Result<String, frw_core::Error> {
        let mut ch = Channels {
            columns: vec![Vec::new(); NAMES.len()],
        };
        for (n, c) in names.iter().zip(data) {
            if let Some(i) = frw_core::channels::index(n) {
                ch.columns[i] = c;
            }
        }
        let stats: Vec<ChannelStats> = channel_stats(&ch)
            .into_iter()
            .filter(|s| names.contains(&s.name))
            .collect();
        let mut out = serde_json::json!({"channels": frw_core::metrics::by_name(&stats)});
        if let (Some(a), Some(p)) = (
            ch.get("body_acc").filter(|c| !c.is_empty()),
            ch.get("pitch_acc").filter(|c| !c.is_empty()),
        ) {
            let cg = comfort::evaluate(a, fs)?;
            let seat = comfort::evaluate(&comfort::point_acceleration(a, p, seat_x), fs)?;
            out["comfort"] = serde_json::json!({"cg": cg, "seat": seat, "seat_x": seat_x});
        }
        Ok(out.to_string())
    })
    .map_err(core_err)
}

/// Simulates with streaming statistics only → JSON {metrics, comfort} (a sweep point).
#[pyfunction]
fn run_metrics(py: Python<'_>, json: &str, path: &str) -> PyResult<String> {
    let sf = scenario_file(json, path)?;
    let summary = py
        .detach(|| frw_io::sweep::run_metrics(&sf))
        .map_err(io_err)?;
    let (cg, seat) = (summary.cg, summary.seat);
    let metrics = frw_core::metrics::by_name(&summary.stats);
    Ok(serde_json::json!({"metrics": metrics, "comfort": {"cg": cg, "seat": seat}, "shock": summary.shock}).to_string())
}

/// An obstacle's (shape, at m, size m).
type ObstacleTuple = (String, f64, f64);
/// One limited speed: (group, criterion, position, obstacle, limit, unit, crossing
/// kind, crossing speed, speeds, values).
type LimitTuple = (
    String,
    String,
    String,
    Option<ObstacleTuple>,
    f64,
    String,
    String,
    Option<f64>,
    Vec<f64>,
    Vec<f64>,
);

/// The limited speeds of sweep rows (`frw_io::sweep::limits`, as `frw sweep`): per point
/// its group label, speed, a_w and absorbed power where the limit is taken, and its
/// shock rows (shape, at, size, peak g); then the limits asked for.
#[pyfunction]
#[pyo3(signature = (groups, speeds, a_w, absorbed_power, shock, position, a_w_limits, absorbed_power_limit, shock_peak))]
#[allow(clippy::too_many_arguments)]
fn sweep_limits(
    groups: Vec<String>,
    speeds: Vec<f64>,
    a_w: Vec<f64>,
    absorbed_power: Vec<f64>,
    shock: Vec<Vec<(String, f64, f64, f64)>>,
    position: String,
    a_w_limits: Vec<f64>,
    absorbed_power_limit: Option<f64>,
    shock_peak: Option<f64>,
) -> PyResult<Vec<LimitTuple>> {
    use frw_io::sweep::{Crossing, LimitPoint, RideLimit, ShockLimit, limits};
    let ride = (!a_w_limits.is_empty() || absorbed_power_limit.is_some()).then_some(RideLimit {
        a_w: a_w_limits,
        absorbed_power: absorbed_power_limit,
        position,
    });
    let shock_limit = shock_peak.map(|peak| ShockLimit { peak });
    for e in [
        ride.as_ref().map(RideLimit::validate),
        shock_limit.as_ref().map(ShockLimit::validate),
    ]
    .into_iter()
    .flatten()
    {
        e.map_err(|m| raise(Kind::Input, m))?;
    }
    let points: Vec<LimitPoint> = (0..speeds.len())
        .map(|i| LimitPoint {
            group: [("group".to_string(), toml::Value::String(groups[i].clone()))]
                .into_iter()
                .collect(),
            speed: speeds[i],
            a_w: a_w[i],
            absorbed_power: absorbed_power[i],
            shock: shock[i]
                .iter()
                .map(|(shape, at, size, peak_g)| frw_core::metrics::ShockRow {
                    shape: shape.clone(),
                    at: *at,
                    size: *size,
                    peak_g: *peak_g,
                    t_peak: f64::NAN,
                    window: [f64::NAN; 2],
                })
                .collect(),
        })
        .collect();
    Ok(limits(&points, ride.as_ref(), shock_limit.as_ref())
        .into_iter()
        .map(|l| {
            let (kind, at) = match l.speed {
                Crossing::At(v) => ("at", Some(v)),
                Crossing::BelowRange => ("below_range", None),
                Crossing::NotReached => ("not_reached", None),
            };
            (
                l.group["group"].as_str().unwrap_or_default().to_string(),
                l.criterion,
                l.position,
                l.obstacle.map(|o| (o.shape, o.at, o.size)),
                l.limit,
                l.unit,
                kind.to_string(),
                at,
                l.speeds,
                l.values,
            )
        })
        .collect())
}

/// Welch PSD → (f, Pxx).
#[pyfunction]
fn welch<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    fs: f64,
    nperseg: usize,
) -> PyResult<Pair<'py>> {
    let x = vec(&x);
    let s = py
        .detach(|| spectra::welch(&x, fs, nperseg))
        .map_err(core_err)?;
    Ok((PyArray1::from_vec(py, s.f), PyArray1::from_vec(py, s.p)))
}

type ComplexOut<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<Complex64>>);

/// A two-signal complex estimate (csd, H1) with the GIL released.
fn complex_estimate<'py>(
    py: Python<'py>,
    x: &PyReadonlyArray1<'py, f64>,
    y: &PyReadonlyArray1<'py, f64>,
    fs: f64,
    nperseg: usize,
    estimate: fn(&[f64], &[f64], f64, usize) -> frw_core::Result<spectra::ComplexSpectrum>,
) -> PyResult<ComplexOut<'py>> {
    let (x, y) = (vec(x), vec(y));
    let s = py
        .detach(|| estimate(&x, &y, fs, nperseg))
        .map_err(core_err)?;
    Ok((PyArray1::from_vec(py, s.f), PyArray1::from_vec(py, s.p)))
}

/// Cross-spectral density → (f, Pxy).
#[pyfunction]
fn csd<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    y: PyReadonlyArray1<'py, f64>,
    fs: f64,
    nperseg: usize,
) -> PyResult<ComplexOut<'py>> {
    complex_estimate(py, &x, &y, fs, nperseg, spectra::csd)
}

/// H1 frequency response → (f, H).
#[pyfunction]
fn frf_h1<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    y: PyReadonlyArray1<'py, f64>,
    fs: f64,
    nperseg: usize,
) -> PyResult<ComplexOut<'py>> {
    complex_estimate(py, &x, &y, fs, nperseg, spectra::frf_h1)
}

/// Magnitude-squared coherence → (f, Cxy).
#[pyfunction]
fn coherence<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    y: PyReadonlyArray1<'py, f64>,
    fs: f64,
    nperseg: usize,
) -> PyResult<Pair<'py>> {
    let (x, y) = (vec(&x), vec(&y));
    let s = py
        .detach(|| spectra::coherence(&x, &y, fs, nperseg))
        .map_err(core_err)?;
    Ok((PyArray1::from_vec(py, s.f), PyArray1::from_vec(py, s.p)))
}

/// 1/3-octave bands → JSON list of {center, lower, upper, power, level_db}.
#[pyfunction]
fn band_levels(
    f: PyReadonlyArray1<'_, f64>,
    p: PyReadonlyArray1<'_, f64>,
    fmin: f64,
    fmax: f64,
) -> PyResult<String> {
    serde_json::to_string(&spectra::band_levels(&vec(&f), &vec(&p), fmin, fmax)).map_err(json_err)
}

/// Spectral peaks → JSON list of {index, f, value, prominence_db}.
#[pyfunction]
fn find_peaks(
    f: PyReadonlyArray1<'_, f64>,
    p: PyReadonlyArray1<'_, f64>,
    min_prominence_db: f64,
) -> PyResult<String> {
    serde_json::to_string(&spectra::find_peaks(&vec(&f), &vec(&p), min_prominence_db))
        .map_err(json_err)
}

fn method(name: &str) -> PyResult<Method> {
    match name {
        "fwn" => Ok(Method::Fwn),
        "harmonic" => Ok(Method::Harmonic),
        other => Err(raise(
            Kind::Input,
            format!("unknown road method `{other}`: use \"fwn\" or \"harmonic\""),
        )),
    }
}

/// Synthesises a class road → (x, z).
#[pyfunction]
fn road_synthesize<'py>(
    py: Python<'py>,
    class: &str,
    length: f64,
    method_name: &str,
    seed: u64,
    dx: f64,
) -> PyResult<Pair<'py>> {
    let spec = RoadSpec::class(
        RoadClass::parse(class).map_err(core_err)?,
        method(method_name)?,
        seed,
        dx,
    );
    let p = py.detach(|| spec.synthesize(length)).map_err(core_err)?;
    let x: Vec<f64> = (0..p.z().len())
        .map(|k| p.x_start() + k as f64 * p.dx())
        .collect();
    Ok((PyArray1::from_vec(py, x), PyArray1::from_slice(py, p.z())))
}

/// PSD check of a profile against a class → JSON (the CLI's `road --json` fields).
#[pyfunction]
fn road_psd_check(z: PyReadonlyArray1<'_, f64>, dx: f64, class: &str) -> PyResult<String> {
    let class = RoadClass::parse(class).map_err(core_err)?;
    let p = frw_core::road::Profile::new(0.0, dx, vec(&z)).map_err(core_err)?;
    let c = frw_core::road::psd_check(&p, class.gd_n0()).map_err(core_err)?;
    Ok(serde_json::json!({"class": class, "gd_n0": class.gd_n0(), "band": c.band, "bands": c.bands, "max_band_deviation_db": c.max_band_deviation_db, "within_1_5_db": c.max_band_deviation_db <= 1.5}).to_string())
}

fn linear(json: &str, path: &str, k: Option<f64>) -> PyResult<LinearModel> {
    let sf = scenario_file(json, path)?;
    let model = sf.scenario.model().map_err(core_err)?;
    LinearModel::at(&model, k).map_err(core_err)
}

/// Undamped and damped modes → JSON {wheel_stiffness, undamped, damped} (as `frw modes --json`).
#[pyfunction]
#[pyo3(signature = (json, path, wheel_stiffness=None))]
fn modes(json: &str, path: &str, wheel_stiffness: Option<f64>) -> PyResult<String> {
    let lm = linear(json, path, wheel_stiffness)?;
    Ok(serde_json::to_string(&ModesReport::of(&lm)).expect("a report serialises"))
}

/// Linear FRFs from the road under station 1 → (names, complex columns over f).
#[pyfunction]
fn frf<'py>(
    py: Python<'py>,
    json: &str,
    path: &str,
    f: PyReadonlyArray1<'py, f64>,
) -> PyResult<ComplexColumns<'py>> {
    let lm = linear(json, path, None)?;
    let speed = serde_json::from_str::<Scenario>(json)
        .map_err(json_err)?
        .run
        .speed
        .constant("run.speed")
        .map_err(core_err)?;
    let f = vec(&f);
    let cols = py.detach(|| {
        let mut cols = vec![Vec::with_capacity(f.len()); NAMES.len()];
        for &fi in &f {
            for (c, h) in cols.iter_mut().zip(model_frf(&lm, speed, fi)) {
                c.push(h);
            }
        }
        cols
    });
    Ok((
        NAMES.iter().map(|s| s.to_string()).collect(),
        cols.into_iter()
            .map(|c| PyArray1::from_vec(py, c))
            .collect(),
    ))
}

/// Analytic response PSDs on the scenario's synthetic road (its exact sampled spectrum)
/// → (names, columns over f in Hz).
#[pyfunction]
fn response_psd<'py>(
    py: Python<'py>,
    json: &str,
    path: &str,
    f: PyReadonlyArray1<'py, f64>,
) -> PyResult<(Vec<String>, Columns<'py>)> {
    let lm = linear(json, path, None)?;
    let sc: Scenario = serde_json::from_str(json).map_err(json_err)?;
    let spec = sc.road.spec();
    let f = vec(&f);
    let speed = sc.run.speed.constant("run.speed").map_err(core_err)?;
    let cols = py.detach(|| model_psd(&lm, speed, |n| spec.profile_psd(n), &f));
    Ok((
        NAMES.iter().map(|s| s.to_string()).collect(),
        columns(py, cols),
    ))
}

/// ISO 2631-1 evaluation of an acceleration record → JSON.
#[pyfunction]
fn comfort_evaluate(py: Python<'_>, acc: PyReadonlyArray1<'_, f64>, fs: f64) -> PyResult<String> {
    let a = vec(&acc);
    let c = py.detach(|| comfort::evaluate(&a, fs)).map_err(core_err)?;
    serde_json::to_string(&c).map_err(json_err)
}

/// Absorbed power (W) of a vertical acceleration record (m/s²).
#[pyfunction]
fn comfort_absorbed_power(
    py: Python<'_>,
    acc: PyReadonlyArray1<'_, f64>,
    fs: f64,
) -> PyResult<f64> {
    let a = vec(&acc);
    py.detach(|| comfort::absorbed_power(&a, fs))
        .map_err(core_err)
}

/// The shock criterion (peak g, sample index) of a vertical seat acceleration (m/s²).
#[pyfunction]
fn comfort_shock_peak(
    py: Python<'_>,
    acc: PyReadonlyArray1<'_, f64>,
    fs: f64,
) -> PyResult<(f64, usize)> {
    let a = vec(&acc);
    py.detach(|| comfort::shock_peak(&a, fs)).map_err(core_err)
}

/// Wk-weighted acceleration.
#[pyfunction]
fn comfort_weight<'py>(
    py: Python<'py>,
    acc: PyReadonlyArray1<'py, f64>,
    fs: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let a = vec(&acc);
    let w = py.detach(|| comfort::weight(&a, fs)).map_err(core_err)?;
    Ok(PyArray1::from_vec(py, w))
}

/// The Wk weighting at frequencies f (Hz).
#[pyfunction]
fn comfort_wk<'py>(
    py: Python<'py>,
    f: PyReadonlyArray1<'py, f64>,
) -> Bound<'py, PyArray1<Complex64>> {
    PyArray1::from_vec(py, vec(&f).into_iter().map(comfort::wk).collect())
}

/// Wheel stiffness fit → JSON {linear, quadratic}.
#[pyfunction]
fn wheel_fit(
    deflection: PyReadonlyArray1<'_, f64>,
    load: PyReadonlyArray1<'_, f64>,
) -> PyResult<String> {
    let fit = frw_core::wheel::fit(&vec(&deflection), &vec(&load)).map_err(core_err)?;
    serde_json::to_string(&fit).map_err(json_err)
}

/// The compiled module.
#[pymodule]
fn _frw(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", frw_core::VERSION)?;
    m.add("CHANNELS", NAMES.to_vec())?;
    m.add_function(wrap_pyfunction!(parse_toml, m)?)?;
    m.add_function(wrap_pyfunction!(load_toml, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_road, m)?)?;
    m.add_function(wrap_pyfunction!(read_log, m)?)?;
    m.add_function(wrap_pyfunction!(metrics, m)?)?;
    m.add_function(wrap_pyfunction!(run_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(welch, m)?)?;
    m.add_function(wrap_pyfunction!(csd, m)?)?;
    m.add_function(wrap_pyfunction!(frf_h1, m)?)?;
    m.add_function(wrap_pyfunction!(coherence, m)?)?;
    m.add_function(wrap_pyfunction!(band_levels, m)?)?;
    m.add_function(wrap_pyfunction!(find_peaks, m)?)?;
    m.add_function(wrap_pyfunction!(road_synthesize, m)?)?;
    m.add_function(wrap_pyfunction!(road_psd_check, m)?)?;
    m.add_function(wrap_pyfunction!(modes, m)?)?;
    m.add_function(wrap_pyfunction!(frf, m)?)?;
    m.add_function(wrap_pyfunction!(response_psd, m)?)?;
    m.add_function(wrap_pyfunction!(comfort_evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_limits, m)?)?;
    m.add_function(wrap_pyfunction!(comfort_absorbed_power, m)?)?;
    m.add_function(wrap_pyfunction!(comfort_shock_peak, m)?)?;
    m.add_function(wrap_pyfunction!(comfort_weight, m)?)?;
    m.add_function(wrap_pyfunction!(comfort_wk, m)?)?;
    m.add_function(wrap_pyfunction!(wheel_fit, m)?)?;
    m.add_function(wrap_pyfunction!(diagnose, m)?)?;
    m.add_function(wrap_pyfunction!(diagnose_measurement, m)?)?;
    m.add_function(wrap_pyfunction!(twin_case, m)?)?;
    Ok(())
}
