//! `frw run`, `frw check` and `frw compare`, and the run figures Python asks for: a
//! scenario simulated, streamed to its outputs, and summarised in a report.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use frw_core::channels::{Channels, NAMES, Sample};
use frw_core::channels::{Sink, Tee};
use frw_core::comfort;
use frw_core::metrics::{ChannelStats, ComparisonRow, Summary, channel_stats, variations};
use frw_core::simulate::Simulation;
use frw_core::vehicle::Mode;
use frw_core::wheel::Contact;
use serde::{Deserialize, Serialize};

use super::{ComfortAt, Metrics, RunFigures, StaticLoads};
use crate::error::Result;
use frw_io::csv::CsvSink;
use frw_io::mcap_log::{Encoding, McapSink, standard_metadata};
use frw_io::scenario_file::{ScenarioFile, core_error};

/// Where a run's samples go besides its summary.
#[derive(Debug, Clone, Copy, Default)]
pub struct Outputs<'a> {
    /// An MCAP log and its encoding.
    pub mcap: Option<(&'a Path, Encoding)>,
    /// A CSV of every channel.
    pub csv: Option<&'a Path>,
    /// Keep every channel in memory (for plots).
    pub keep: bool,
}

/// A run once simulated.
#[derive(Debug)]
pub struct Executed {
    /// The prepared simulation.
    pub sim: Simulation,
    /// Its streamed statistics, comfort and shock.
    pub summary: Summary,
    /// Every channel, when [`Outputs::keep`].
    pub channels: Option<Channels>,
    /// Messages written to the MCAP log (0 without one).
    pub messages: u64,
    /// Wall time (s).
    pub seconds: f64,
}

/// A sink that may be absent.
struct Maybe<S>(Option<S>);

impl<S: Sink> Sink for Maybe<S> {
    fn record(&mut self, s: &Sample) -> std::ops::ControlFlow<()> {
        self.0
            .as_mut()
            .map_or(std::ops::ControlFlow::Continue(()), |x| x.record(s))
    }
}

/// Runs a prepared simulation of `sf`, streaming to `out`; `watch` sees every sample too
/// (a progress bar). Files are written atomically: a run that fails leaves none behind.
pub fn execute(
    sf: &ScenarioFile,
    sim: Simulation,
    out: Outputs<'_>,
    watch: &mut impl Sink,
) -> Result<Executed> {
    let start = Instant::now();
    let mut log = Maybe(
        out.mcap
            .map(|(p, encoding)| McapSink::create(p, &sim, encoding))
            .transpose()?,
    );
    let mut table = Maybe(
        out.csv
            .map(|p| CsvSink::create(p, &sim.sensors))
            .transpose()?,
    );
    let mut all = Maybe(out.keep.then(Channels::default));
    let summary = {
        let mut files = Tee(&mut log, &mut table);
        let mut kept = Tee(&mut files, &mut all);
        let mut outputs = Tee(&mut kept, watch);
        sim.summarize(sf.scenario.comfort.seat_x, &mut outputs)
            .map_err(|e| core_error(&sf.text, &sf.path, e))?
    };
    let mut messages = 0;
    // A sink that stopped the run early keeps its error; `finish` reports it.
    if let (Some(sink), Some((_, _))) = (log.0.take(), out.mcap) {
        let mut md = standard_metadata(&sf.text, &sim);
        md.insert("metrics".into(), metrics_metadata(&summary));
        messages = sink.finish(&md)?;
    }
    if let (Some(sink), Some(path)) = (table.0.take(), out.csv) {
        sink.finish(path)?;
    }
    Ok(Executed {
        sim,
        summary,
        channels: all.0,
        messages,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The `metrics` record of a log: `{channel}.max`, `{channel}.rms` and
/// `comfort.{cg,seat}.{a_w,vdv,mtvv}`.
fn metrics_metadata(s: &Summary) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    for c in &s.stats {
        m.insert(format!("{}.max", c.name), c.max_abs.to_string());
        m.insert(format!("{}.rms", c.name), c.rms.to_string());
    }
    for (pos, c) in [("cg", &s.cg), ("seat", &s.seat)] {
        m.insert(format!("comfort.{pos}.a_w"), c.a_w.to_string());
        m.insert(format!("comfort.{pos}.vdv"), c.vdv.to_string());
        m.insert(format!("comfort.{pos}.mtvv"), c.mtvv.to_string());
    }
    m
}

/// The files `frw run` wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunFiles {
    /// The MCAP log.
    pub mcap: Option<PathBuf>,
    /// The Foxglove layout written beside it.
    pub layout: Option<PathBuf>,
    /// The log's message encoding.
    pub encoding: Option<&'static str>,
    /// The CSV of every channel.
    pub csv: Option<PathBuf>,
    /// The report's index page.
    pub report: Option<PathBuf>,
    /// Messages in the log.
    pub messages: u64,
}

/// What `frw run` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    /// The scenario file.
    pub scenario: PathBuf,
    /// Paper or physical mode.
    pub mode: Mode,
    /// The wheel–road contact.
    pub contact: Contact,
    /// Static loads at the operating point.
    pub static_loads: StaticLoads,
    /// Tables 5–7, ISO 2631-1 comfort and the shock criterion.
    #[serde(flatten)]
    pub figures: RunFigures,
    /// The files written.
    pub outputs: RunFiles,
    /// Output samples.
    pub samples: u64,
    /// Wall time (s).
    pub elapsed_s: f64,
}

impl RunReport {
    /// The report of an executed run of `sf`, which wrote `outputs`.
    pub fn new(sf: &ScenarioFile, run: &Executed, outputs: RunFiles) -> Self {
        RunReport {
            scenario: sf.path.clone(),
            mode: sf.scenario.mode,
            contact: sf.scenario.contact(),
            static_loads: StaticLoads::of(&run.sim),
            figures: RunFigures::of(run.summary.clone(), Some(run.summary.seat_x)),
            outputs,
            samples: samples(&run.sim),
            elapsed_s: run.seconds,
        }
    }
}

fn samples(sim: &Simulation) -> u64 {
    sim.steps / sim.decimation + 1
}

/// What `frw check` reports: the scenario is valid, and how it will run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckReport {
    /// The scenario file.
    pub scenario: PathBuf,
    /// Always true: an invalid scenario is an error.
    pub valid: bool,
    /// Paper or physical mode.
    pub mode: Mode,
    /// The wheel–road contact.
    pub contact: Contact,
    /// RK4 steps.
    pub steps: u64,
    /// Output samples.
    pub samples: u64,
    /// RK4 step (s).
    pub dt: f64,
    /// Largest RK4-stable step of the linearised model (s).
    pub max_stable_dt: f64,
    /// Static loads at the operating point.
    pub static_loads: StaticLoads,
    /// Length of the road profile (m).
    pub road_length: f64,
    /// The channel dictionary, in log order.
    pub channels: Vec<&'static str>,
}

/// What `frw run` is asked for. Every field but `scenario` has a default; Python
/// passes the same keys.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunRequest {
    /// The scenario TOML file.
    pub scenario: PathBuf,
    /// The MCAP log; `None`: `out/<scenario name>.mcap`, unless `no_log`.
    pub log: Option<PathBuf>,
    /// Write no MCAP log.
    pub no_log: bool,
    /// The log's message encoding (protobuf by default).
    pub encoding: Encoding,
    /// Also write every channel as CSV here.
    pub csv: Option<PathBuf>,
    /// Keep every channel in memory (for a front end's plots).
    pub keep: bool,
}

impl RunRequest {
    /// The log this request writes, if any: the one asked for, or `out/<scenario
    /// name>.mcap` (its directory made).
    pub fn log_path(&self) -> Result<Option<PathBuf>> {
        if self.no_log {
            if self.log.is_some() {
                return Err(crate::Error::Input(
                    "give a log path or no_log (--output or --no-log), not both".into(),
                ));
            }
            return Ok(None);
        }
        if let Some(p) = &self.log {
            return Ok(Some(p.clone()));
        }
        let stem = self
            .scenario
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("run");
        std::fs::create_dir_all("out").map_err(|e| {
            frw_io::Error::io("create the default output directory", Path::new("out"), e)
        })?;
        Ok(Some(PathBuf::from("out").join(format!("{stem}.mcap"))))
    }
}

/// Runs `frw run`: loads and validates the scenario, simulates it streaming to the
/// requested files, and reports. `watch` makes a sink that sees every sample (a progress
/// bar). frw's Foxglove layout is written beside the log; the report's `outputs.report`
/// is left for a front end that writes an HTML report.
pub fn run<W: Sink>(
    req: &RunRequest,
    watch: impl FnOnce(&ScenarioFile, &Simulation) -> W,
) -> Result<(ScenarioFile, Executed, RunReport)> {
    let sf = ScenarioFile::load(&req.scenario)?;
    let sim = sf.simulation()?;
    let log = req.log_path()?;
    let mut w = watch(&sf, &sim);
    let out = execute(
        &sf,
        sim,
        Outputs {
            mcap: log.as_deref().map(|p| (p, req.encoding)),
            csv: req.csv.as_deref(),
            keep: req.keep,
        },
        &mut w,
    )
    .map_err(|e| crate::Error::during("simulating", &sf.path, e))?;
    let files = RunFiles {
        mcap: log.clone(),
        layout: log
            .as_deref()
            .map(frw_io::layout::write_beside)
            .transpose()?,
        encoding: log.as_ref().map(|_| req.encoding.name()),
        csv: req.csv.clone(),
        report: None,
        messages: out.messages,
    };
    let report = RunReport::new(&sf, &out, files);
    Ok((sf, out, report))
}

/// What `frw check` is asked for.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CheckRequest {
    /// The scenario TOML file.
    pub scenario: PathBuf,
}

/// `frw check`: loads the scenario and prepares the run without simulating it.
pub fn check(req: &CheckRequest) -> Result<(ScenarioFile, Simulation, CheckReport)> {
    let sf = ScenarioFile::load(&req.scenario)?;
    let (sim, report) = check_file(&sf)?;
    Ok((sf, sim, report))
}

/// [`check`] of a scenario already loaded.
pub fn check_file(sf: &ScenarioFile) -> Result<(Simulation, CheckReport)> {
    let sim = sf.simulation()?;
    let report = CheckReport {
        scenario: sf.path.clone(),
        valid: true,
        mode: sf.scenario.mode,
        contact: sf.scenario.contact(),
        steps: sim.steps,
        samples: samples(&sim),
        dt: sim.dt,
        max_stable_dt: sim.max_stable_dt,
        static_loads: StaticLoads::of(&sim),
        road_length: sim.road.x_end() - sim.road.x_start(),
        channels: NAMES.to_vec(),
    };
    Ok((sim, report))
}

/// One side of `frw compare`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareSide {
    /// The scenario file.
    pub scenario: PathBuf,
    /// Paper or physical mode.
    pub mode: Mode,
    /// Tables 5–7 statistics.
    pub metrics: Metrics,
    /// ISO 2631-1 at the centre of mass and the seat.
    pub comfort: ComfortAt,
    /// Static loads at the operating point.
    pub static_loads: StaticLoads,
}

impl CompareSide {
    /// One executed side of a comparison.
    pub fn new(sf: &ScenarioFile, run: &Executed) -> Self {
        let f = RunFigures::of(run.summary.clone(), Some(run.summary.seat_x));
        CompareSide {
            scenario: sf.path.clone(),
            mode: sf.scenario.mode,
            metrics: f.metrics,
            comfort: f.comfort,
            static_loads: StaticLoads::of(&run.sim),
        }
    }
}

/// What `frw compare` reports: B run on A's road, and the variations (Tables 5–7).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareReport {
    /// Scenario A.
    pub a: CompareSide,
    /// Scenario B.
    pub b: CompareSide,
    /// Per channel: A, B and the variation.
    pub comparison: Vec<ComparisonRow>,
    /// Always true: B runs on A's road profile.
    pub same_road: bool,
    /// The report's index page.
    pub report: Option<PathBuf>,
}

impl CompareReport {
    /// The comparison of two executed runs.
    pub fn new(
        (sa, ra): (&ScenarioFile, &Executed),
        (sb, rb): (&ScenarioFile, &Executed),
        report: Option<PathBuf>,
    ) -> Self {
        CompareReport {
            a: CompareSide::new(sa, ra),
            b: CompareSide::new(sb, rb),
            comparison: variations(&ra.summary.stats, &rb.summary.stats),
            same_road: true,
            report,
        }
    }
}

/// What `frw compare` is asked for.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompareRequest {
    /// Scenario A (its road is used for both).
    pub a: PathBuf,
    /// Scenario B.
    pub b: PathBuf,
    /// Keep every channel of both runs in memory (for a front end's plots).
    pub keep: bool,
}

/// Two runs compared, as [`compare`] returns them.
#[derive(Debug)]
pub struct Compared {
    /// Scenario A and its run.
    pub a: (ScenarioFile, Executed),
    /// Scenario B and its run, on A's road.
    pub b: (ScenarioFile, Executed),
    /// The report (`report` left for the front end that writes one).
    pub report: CompareReport,
}

/// Runs `frw compare`: B on A's road, both streamed through a sink `watch` makes for
/// each (a progress bar per run), and the variations of Tables 5–7.
pub fn compare<W: Sink>(
    req: &CompareRequest,
    mut watch: impl FnMut(&ScenarioFile, &Simulation) -> W,
) -> Result<Compared> {
    let sa = ScenarioFile::load(&req.a)?;
    let sb = ScenarioFile::load(&req.b)?;
    let sim_a = sa.simulation()?;
    let sim_b = on_same_road(&sim_a, &sb)?;
    let keep = Outputs {
        keep: req.keep,
        ..Outputs::default()
    };
    let (mut wa, mut wb) = (watch(&sa, &sim_a), watch(&sb, &sim_b));
    let ra = execute(&sa, sim_a, keep, &mut wa)
        .map_err(|e| crate::Error::during("simulating", &sa.path, e))?;
    drop(wa);
    let rb = execute(&sb, sim_b, keep, &mut wb)
        .map_err(|e| crate::Error::during("simulating", &sb.path, e))?;
    let report = CompareReport::new((&sa, &ra), (&sb, &rb), None);
    Ok(Compared {
        a: (sa, ra),
        b: (sb, rb),
        report,
    })
}

/// B prepared on A's road, so that the two compare on the same profile.
pub fn on_same_road(a: &Simulation, sb: &ScenarioFile) -> Result<Simulation> {
    Simulation::on_road(&sb.scenario, std::sync::Arc::clone(&a.road))
        .map_err(|e| core_error(&sb.text, &sb.path, e).into())
}

/// What a simulation run from Python reports beside its channels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunInfo {
    /// Static load W_i at each station (N).
    pub static_load: [f64; 5],
    /// Static wheel compression δ_i0 at each station (m).
    pub delta0: [f64; 5],
    /// Paper or physical mode.
    pub mode: Mode,
    /// Output rate (Hz).
    pub output_rate: f64,
    /// Largest RK4-stable step of the linearised model (s).
    pub max_stable_dt: f64,
    /// Where the road profile starts (m).
    pub road_x0: f64,
    /// The road profile's spacing (m).
    pub road_dx: f64,
}

/// Simulates `sf`, keeping every channel: what `frw.simulate` returns.
pub fn simulate(sf: &ScenarioFile) -> Result<(Channels, RunInfo)> {
    let sim = sf.simulation()?;
    let ch = sim
        .run_collect()
        .map_err(|e| core_error(&sf.text, &sf.path, e))?;
    let info = RunInfo {
        static_load: sim.model.op.static_load,
        delta0: sim.model.op.delta0,
        mode: sim.model.mode,
        output_rate: sim.output_rate(),
        max_stable_dt: sim.max_stable_dt,
        road_x0: sim.road.x_start(),
        road_dx: sim.road.dx(),
    };
    Ok((ch, info))
}

/// Simulates `sf` with streaming statistics and comfort only (a sweep point).
pub fn run_figures(sf: &ScenarioFile) -> Result<RunFigures> {
    let sim = sf.simulation()?;
    let s = sim
        .summarize(sf.scenario.comfort.seat_x, &mut |_: &Sample| {
            std::ops::ControlFlow::Continue(())
        })
        .map_err(|e| core_error(&sf.text, &sf.path, e))?;
    Ok(RunFigures::of(s, None))
}

/// What [`run_batch`] gives: one result per scenario, in order, and how many of them ran
/// in an ensemble (the rest ran alone).
#[derive(Debug)]
pub struct Batch {
    /// The figures of each scenario, exactly as [`run_figures`] gives them.
    pub figures: Vec<Result<RunFigures>>,
    /// How many scenarios ran in lockstep with others on their road.
    pub in_ensembles: usize,
}

/// Simulates scenarios with streaming statistics only (sweep points): those that drive
/// the same road at the same speed with different vehicles run together, in lockstep
/// ([`frw_core::ensemble`]). One result per scenario, in order, with exactly the numbers
/// [`run_figures`] gives each alone.
pub fn run_batch(sfs: &[ScenarioFile]) -> Batch {
    let mut groups: Vec<(String, Vec<usize>)> = vec![];
    for (k, sf) in sfs.iter().enumerate() {
        let key = road_key(sf);
        match groups.iter_mut().find(|(g, _)| *g == key) {
            Some((_, members)) => members.push(k),
            None => groups.push((key, vec![k])),
        }
    }
    let mut out: Vec<Option<Result<RunFigures>>> = sfs.iter().map(|_| None).collect();
    let mut in_ensembles = 0;
    for (_, members) in groups {
        let (figures, together) = run_group(sfs, &members);
        if together {
            in_ensembles += members.len();
        }
        for (k, r) in members.iter().zip(figures) {
            out[*k] = Some(r);
        }
    }
    Batch {
        figures: out
            .into_iter()
            .map(|r| r.expect("every scenario is in a group"))
            .collect(),
        in_ensembles,
    }
}

/// What decides a scenario's road and time stepping: everything but the vehicle (its
/// stations aside), the wheel, the mode, the seat and the name.
fn road_key(sf: &ScenarioFile) -> String {
    let Ok(toml::Value::Table(mut t)) = toml::Value::try_from(&sf.scenario) else {
        return sf.path.display().to_string() + &sf.text;
    };
    for k in ["wheel", "comfort", "name", "mode"] {
        t.remove(k);
    }
    if let Some(toml::Value::Table(v)) = t.get_mut("vehicle") {
        v.retain(|k, _| k == "stations");
    }
    // a road read from a file is read relative to the scenario's directory
    let dir = sf
        .path
        .parent()
        .map(|d| d.display().to_string())
        .unwrap_or_default();
    format!("{dir}\n{t}")
}

/// Runs `members` of `sfs` (one road key): the first prepares the road, the others
/// drive it, and those that can share an ensemble run in it; true if they did.
fn run_group(sfs: &[ScenarioFile], members: &[usize]) -> (Vec<Result<RunFigures>>, bool) {
    let alone = || {
        (
            members.iter().map(|&k| run_figures(&sfs[k])).collect(),
            false,
        )
    };
    if members.len() == 1 {
        return alone();
    }
    let first = match sfs[members[0]].simulation() {
        Ok(s) => s,
        Err(e) => {
            let mut out = vec![Err(e.into())];
            out.extend(members[1..].iter().map(|&k| run_figures(&sfs[k])));
            return (out, false);
        }
    };
    let road = std::sync::Arc::clone(&first.road);
    let mut sims = vec![first];
    for &k in &members[1..] {
        let sf = &sfs[k];
        match Simulation::on_road(&sf.scenario, std::sync::Arc::clone(&road)) {
            Ok(s) if frw_core::ensemble::compatible(&sims[0], &s) => sims.push(s),
            // alone: its own error, or a mechanism the lanes do not have
            _ => return alone(),
        }
    }
    let seats: Vec<f64> = members
        .iter()
        .map(|&k| sfs[k].scenario.comfort.seat_x)
        .collect();
    match frw_core::ensemble::summarize(&sims, &seats) {
        Ok(all) => (
            all.into_iter()
                .zip(members)
                .map(|(r, &k)| {
                    let sf = &sfs[k];
                    r.map(|s| RunFigures::of(s, None))
                        .map_err(|e| core_error(&sf.text, &sf.path, e).into())
                })
                .collect(),
            true,
        ),
        Err(_) => alone(),
    }
}

/// Tables 5–7 statistics and ISO 2631-1 comfort of recorded channels: what
/// `frw.Run.metrics()` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelFigures {
    /// max |x| and RMS of each channel given.
    pub channels: Metrics,
    /// ISO 2631-1 at the centre of mass and the seat, when body_acc and pitch_acc are
    /// given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub comfort: Option<ComfortAt>,
}

/// The figures of named columns sampled at `fs` Hz, with the seat `seat_x` m ahead of the
/// centre of mass (a scenario's default `[comfort] seat_x` when `None`) and the absorbed
/// power made digital as `power` says. Names outside the channel dictionary are ignored.
pub fn channel_figures(
    names: &[String],
    columns: Vec<Vec<f64>>,
    fs: f64,
    seat_x: Option<f64>,
    power: comfort::PowerFilter,
) -> frw_core::Result<ChannelFigures> {
    let seat_x = seat_x.unwrap_or(frw_core::scenario::ComfortSection::default().seat_x);
    let mut ch = Channels {
        columns: vec![Vec::new(); NAMES.len()],
    };
    for (n, c) in names.iter().zip(columns) {
        if let Some(i) = frw_core::channels::index(n) {
            ch.columns[i] = c;
        }
    }
    let stats: Vec<ChannelStats> = channel_stats(&ch)
        .into_iter()
        .filter(|s| names.contains(&s.name))
        .collect();
    let comfort = match (
        ch.get("body_acc").filter(|c| !c.is_empty()),
        ch.get("pitch_acc").filter(|c| !c.is_empty()),
    ) {
        (Some(a), Some(p)) => Some(ComfortAt {
            cg: comfort::evaluate(a, fs, power)?,
            seat: comfort::evaluate(&comfort::point_acceleration(a, p, seat_x), fs, power)?,
            seat_x: Some(seat_x),
        }),
        _ => None,
    };
    Ok(ChannelFigures {
        channels: frw_core::metrics::by_name(&stats),
        comfort,
    })
}
