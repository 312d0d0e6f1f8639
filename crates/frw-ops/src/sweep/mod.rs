//! Design sweeps: a base scenario and axes to vary, expanded into a grid of runs.
//!
//! A sweep file is TOML:
//!
//! ```toml
//! base = "paper_nonlinear.toml"        # scenario, relative to this file
//! [axes]                               # cartesian product of all axes
//! speed = [5.0, 10.0, 15.0]            # shortcuts as in frw_io::edit::SHORTCUTS
//! "road.class" = ["B", "C", "D"]       # or any dotted scenario key
//! "vehicle.suspension_damping" = { start = 15000.0, stop = 30000.0, num = 4 }
//! [ride_limit]                         # optional: the speed where a_w reaches each limit
//! a_w = [0.315, 0.63, 1.0]             # m/s², ISO 2631-1 Annex C thresholds
//! absorbed_power = 6.0                 # W: the NRMM ride limit (at the seat)
//! position = "seat"                    # "cg" or "seat"
//! [shock_limit]                        # optional: the speed where each obstacle's shock peak
//! peak = 2.5                           # at the seat reaches this many g (NRMM's limit)
//! ```
//!
//! Every point is validated like a scenario file; results do not depend on the order or
//! the number of threads (each run is seeded by its own scenario). [`Grid`] is the one
//! expansion of axes into points: `frw sweep` reads it from a file ([`Sweep`]), Python's
//! `frw.sweep` builds it from a dict; both find the limited speeds with [`limits`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::RunFigures;
use crate::error::{Error, Result};
use crate::run::run_figures;
use frw_io::edit::resolve_key;
use frw_io::scenario_file::ScenarioFile;

mod stream;
pub use frw_core::comfort::{Crossing, crossing};
pub use stream::{SweepCsv, SweepPoint, cell, run_rows};

/// An axis's values: a list, or an evenly spaced range.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
enum AxisSpec {
    List(Vec<toml::Value>),
    Range { start: f64, stop: f64, num: usize },
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    base: String,
    axes: BTreeMap<String, AxisSpec>,
    #[serde(default)]
    ride_limit: Option<RideLimit>,
    #[serde(default)]
    shock_limit: Option<ShockLimit>,
}

/// The ride-limited speed request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RideLimit {
    /// Limits on the weighted RMS a_w (m/s²).
    #[serde(default)]
    pub a_w: Vec<f64>,
    /// Limit on the absorbed power (W), 6 W in NRMM practice.
    #[serde(default)]
    pub absorbed_power: Option<f64>,
    /// Where they are taken: `cg` or `seat` (default).
    #[serde(default = "seat")]
    pub position: String,
}

/// The shock-limited speed request: the speed at which each obstacle's shock peak at the
/// seat reaches `peak` g.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShockLimit {
    /// Limit on the peak (g), 2.5 g in NRMM practice.
    pub peak: f64,
}

fn seat() -> String {
    "seat".into()
}

impl RideLimit {
    /// Checks the position and the limits; the message names the key.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.position != "cg" && self.position != "seat" {
            return Err(format!(
                "ride_limit.position = `{}`: use \"cg\" or \"seat\"",
                self.position
            ));
        }
        if self.a_w.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err("ride_limit.a_w must be positive limits in m/s^2".into());
        }
        if self
            .absorbed_power
            .is_some_and(|p| !(p.is_finite() && p > 0.0))
        {
            return Err(
                "ride_limit.absorbed_power must be a positive limit in W (6.0 in NRMM practice)"
                    .into(),
            );
        }
        if self.a_w.is_empty() && self.absorbed_power.is_none() {
            return Err("[ride_limit] needs a_w limits (m/s^2) or absorbed_power (W)".into());
        }
        Ok(())
    }
}

impl ShockLimit {
    /// Checks the limit; the message names the key.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.peak.is_finite() && self.peak > 0.0 {
            Ok(())
        } else {
            Err("shock_limit.peak must be a positive limit in g (2.5 in NRMM practice)".into())
        }
    }
}

/// One axis, resolved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Axis {
    /// Dotted scenario key.
    pub key: String,
    /// Its values.
    pub values: Vec<toml::Value>,
}

/// A base scenario and the axes to vary: the cartesian product of their values, the last
/// axis varying fastest.
#[derive(Debug, Clone)]
pub struct Grid {
    /// What names the grid in errors (the sweep file, or `<sweep>`).
    pub origin: PathBuf,
    /// The base scenario.
    pub base: ScenarioFile,
    /// The axes, in the order given.
    pub axes: Vec<Axis>,
}

impl Grid {
    /// Resolves the axis names (shortcuts or dotted keys) against `base` and validates
    /// every point before any run starts; errors name `origin`, the axis and the point.
    pub fn new(
        origin: &Path,
        base: ScenarioFile,
        axes: Vec<(String, Vec<toml::Value>)>,
    ) -> Result<Self> {
        let err = |m: String| sweep_err(origin, m);
        if axes.is_empty() {
            return Err(err(
                "[axes] is empty: give at least one axis, e.g. speed = [5.0, 10.0]".into(),
            ));
        }
        let table = base.keys()?;
        let mut resolved: Vec<Axis> = vec![];
        let mut names: Vec<&str> = vec![];
        for (name, values) in &axes {
            let key = resolve_key(name, &table, "axis").map_err(err)?;
            if let Some(k) = resolved.iter().position(|a| a.key == key) {
                return Err(err(format!(
                    "axes `{}` and `{name}` both set {key}: keep one",
                    names[k]
                )));
            }
            if values.is_empty() {
                return Err(err(format!("axis `{name}` has no values")));
            }
            names.push(name);
            resolved.push(Axis {
                key,
                values: values.clone(),
            });
        }
        let grid = Grid {
            origin: origin.to_path_buf(),
            base,
            axes: resolved,
        };
        for i in 0..grid.len() {
            grid.point(i)?;
        }
        Ok(grid)
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }

    /// Whether the grid is empty (never, once built).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The axis values of point `i` (the last axis varies fastest).
    pub fn coordinates(&self, mut i: usize) -> Vec<(String, toml::Value)> {
        let mut out = vec![];
        for a in self.axes.iter().rev() {
            out.push((a.key.clone(), a.values[i % a.values.len()].clone()));
            i /= a.values.len();
        }
        out.reverse();
        out
    }

    /// The scenario of point `i`, validated.
    pub fn point(&self, i: usize) -> Result<ScenarioFile> {
        let coords = self.coordinates(i);
        self.base.with_values(&coords).map_err(|e| {
            sweep_err(
                &self.origin,
                format!("point {i} ({}): {e}", describe(&coords)),
            )
        })
    }

    /// Runs point `i` with streaming statistics only.
    pub fn run_point(&self, i: usize) -> Result<SweepRow> {
        Ok(SweepRow {
            index: i,
            coordinates: self.coordinates(i).into_iter().collect(),
            figures: run_figures(&self.point(i)?)?,
        })
    }
}

/// A parsed sweep file: its grid and the limits it asks for.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sweep file.
    pub path: PathBuf,
    /// The grid (axes sorted by key).
    pub grid: Grid,
    /// Ride-limited speed request, if any.
    pub ride_limit: Option<RideLimit>,
    /// Shock-limited speed request, if any.
    pub shock_limit: Option<ShockLimit>,
}

impl Sweep {
    /// Reads a sweep file; errors name the file and the axis.
    pub fn load(path: &Path) -> Result<Self> {
        let text = String::from_utf8(frw_io::atomic::read_limited(path, 1 << 20)?)
            .map_err(|_| sweep_err(path, "not UTF-8 text".into()))?;
        let file: SweepFile =
            toml::from_str(&text).map_err(|e| sweep_err(path, e.message().to_string()))?;
        let base_path = path.parent().unwrap_or(Path::new(".")).join(&file.base);
        let base = ScenarioFile::load(&base_path)?;
        let axes = file
            .axes
            .into_iter()
            .map(|(name, spec)| (name, spec.values()))
            .collect();
        let has_speed = |g: &Grid| g.axes.iter().any(|a| a.key == "run.speed");
        // The limits are checked before the grid's points: they are cheaper to fix first.
        if let Some(rl) = &file.ride_limit {
            rl.validate().map_err(|e| sweep_err(path, e))?;
        }
        if let Some(sl) = &file.shock_limit {
            sl.validate().map_err(|e| sweep_err(path, e))?;
            if base.scenario.road.obstacles.is_empty() {
                return Err(sweep_err(
                    path,
                    "[shock_limit] needs obstacles: add [[road.obstacles]] to the base scenario"
                        .into(),
                ));
            }
        }
        let grid = Grid::new(path, base, axes)?;
        for (asked, what) in [
            (file.ride_limit.is_some(), "[ride_limit]"),
            (file.shock_limit.is_some(), "[shock_limit]"),
        ] {
            if asked && !has_speed(&grid) {
                return Err(sweep_err(path, format!("{what} needs a speed axis")));
            }
        }
        Ok(Sweep {
            path: path.to_path_buf(),
            grid,
            ride_limit: file.ride_limit,
            shock_limit: file.shock_limit,
        })
    }

    /// Every limited speed the sweep asks for, from its results `rows` ([`limits`]).
    pub fn limits(&self, rows: &[SweepRow]) -> Result<Vec<LimitRow>> {
        limits(rows, self.ride_limit.as_ref(), self.shock_limit.as_ref())
    }
}

impl AxisSpec {
    /// The values: the list, or `num` evenly spaced from `start` to `stop`.
    fn values(self) -> Vec<toml::Value> {
        match self {
            AxisSpec::List(v) => v,
            AxisSpec::Range { start, stop, num } => {
                if num == 0 || !start.is_finite() || !stop.is_finite() {
                    vec![]
                } else if num == 1 {
                    vec![toml::Value::Float(start)]
                } else {
                    (0..num)
                        .map(|i| {
                            toml::Value::Float(start + (stop - start) * i as f64 / (num - 1) as f64)
                        })
                        .collect()
                }
            }
        }
    }
}

fn describe(coords: &[(String, toml::Value)]) -> String {
    coords
        .iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn sweep_err(path: &Path, message: String) -> Error {
    Error::Io(frw_io::Error::Scenario {
        path: path.to_path_buf(),
        line: 0,
        column: 0,
        message,
        hint: None,
    })
}

/// One row of a sweep's results: the point, its coordinates and its figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// Point index in the grid.
    pub index: usize,
    /// Axis values by dotted key.
    pub coordinates: BTreeMap<String, toml::Value>,
    /// Tables 5–7 statistics, ISO 2631-1 comfort and the shock criterion.
    #[serde(flatten)]
    pub figures: RunFigures,
}

/// The limited speeds of sweep `rows` (which need a `run.speed` coordinate): per group of
/// the other coordinates, the speed at which a_w, the absorbed power, or each obstacle's
/// shock peak first reaches its limit.
pub fn limits(
    rows: &[SweepRow],
    ride_limit: Option<&RideLimit>,
    shock_limit: Option<&ShockLimit>,
) -> Result<Vec<LimitRow>> {
    if let Some(rl) = ride_limit {
        rl.validate().map_err(Error::Input)?;
    }
    if let Some(sl) = shock_limit {
        sl.validate().map_err(Error::Input)?;
    }
    if ride_limit.is_none() && shock_limit.is_none() {
        return Ok(vec![]);
    }
    let seat = ride_limit.is_none_or(|rl| rl.position == "seat");
    type Series<'a> = (BTreeMap<String, toml::Value>, Vec<(f64, &'a SweepRow)>);
    let mut groups: BTreeMap<String, Series> = BTreeMap::new();
    for r in rows {
        let mut group = r.coordinates.clone();
        let speed = group
            .remove("run.speed")
            .as_ref()
            .and_then(as_f64)
            .ok_or_else(|| {
                Error::Input("limits need a speed axis (run.speed) in the sweep".into())
            })?;
        groups
            .entry(format!("{group:?}"))
            .or_insert_with(|| (group, vec![]))
            .1
            .push((speed, r));
    }
    let mut out = vec![];
    for (_, (group, mut pts)) in groups {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let speeds: Vec<f64> = pts.iter().map(|p| p.0).collect();
        let comfort = |r: &SweepRow| {
            let c = &r.figures.comfort;
            if seat { c.seat.clone() } else { c.cg.clone() }
        };
        let mut row =
            |criterion: &str, unit: &str, position: &str, obstacle, limit, y: Vec<f64>| {
                out.push(LimitRow {
                    group: group.clone(),
                    criterion: criterion.into(),
                    position: position.into(),
                    obstacle,
                    limit,
                    unit: unit.into(),
                    speed: crossing(&speeds, &y, limit),
                    speeds: speeds.clone(),
                    values: y,
                });
            };
        if let Some(rl) = ride_limit {
            for &limit in &rl.a_w {
                let y = pts.iter().map(|p| comfort(p.1).a_w).collect();
                row("a_w", "m/s^2", &rl.position, None, limit, y);
            }
            if let Some(limit) = rl.absorbed_power {
                let y = pts.iter().map(|p| comfort(p.1).absorbed_power).collect();
                row("absorbed_power", "W", &rl.position, None, limit, y);
            }
        }
        if let Some(sl) = shock_limit {
            let n = pts
                .iter()
                .map(|p| p.1.figures.shock.len())
                .min()
                .unwrap_or(0);
            for k in 0..n {
                let o = &pts[0].1.figures.shock[k];
                let ob = Some(ObstacleRef {
                    shape: o.shape.clone(),
                    at: o.at,
                    size: o.size,
                });
                let y = pts.iter().map(|p| p.1.figures.shock[k].peak_g).collect();
                row("shock", "g", "seat", ob, sl.peak, y);
            }
        }
    }
    Ok(out)
}

/// What `frw sweep` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepReport {
    /// The sweep file.
    pub sweep: PathBuf,
    /// Points run.
    pub points: usize,
    /// Threads they ran on.
    pub threads: usize,
    /// Wall time (s).
    pub elapsed_s: f64,
    /// The axes.
    pub axes: Vec<Axis>,
    /// One row per point, in grid order.
    pub rows: Vec<SweepRow>,
    /// The limited speeds asked for.
    pub limits: Vec<LimitRow>,
    /// The results CSV, if written.
    pub output: Option<PathBuf>,
    /// The report's index page, if written.
    pub report: Option<PathBuf>,
}

/// What `frw sweep` is asked for.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SweepRequest {
    /// The sweep TOML file (base scenario and axes).
    pub sweep: PathBuf,
    /// Write the results here as CSV, one row per run, as each finishes.
    pub output: Option<PathBuf>,
    /// Worker threads; `None` or 0: all cores.
    pub threads: Option<usize>,
    /// Keep every row, whole, in the report (`--json`); without it rows are streamed to
    /// the caller and the CSV only.
    pub rows: bool,
    /// Keep each row's coordinates, comfort and shock for a front end's plots.
    pub keep: bool,
}

impl SweepRequest {
    /// The worker threads the sweep runs on.
    pub fn threads(&self) -> usize {
        self.threads
            .filter(|&t| t > 0)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |p| p.get()))
    }
}

/// A sweep run by [`sweep`].
#[derive(Debug, Clone)]
pub struct Swept {
    /// The report (`report` left for the front end that writes one).
    pub report: SweepReport,
    /// The rows kept without their metrics for the limits and a front end's plots, when
    /// the report does not hold them whole.
    pub kept: Vec<SweepRow>,
}

impl Swept {
    /// Every row kept, whole or without metrics, in grid order.
    pub fn rows(&self) -> &[SweepRow] {
        if self.report.rows.is_empty() {
            &self.kept
        } else {
            &self.report.rows
        }
    }
}

/// Runs `frw sweep` on `sweep` (loaded from `req.sweep`): every point on
/// [`SweepRequest::threads`] threads, each row written to the CSV and handed to `row` as
/// soon as it and every row before it are done (`done` is told of each point as it
/// finishes: a progress bar), then the limited speeds.
pub fn sweep(
    req: &SweepRequest,
    sweep: &Sweep,
    done: &(dyn Fn() + Sync),
    row: &mut dyn FnMut(&SweepRow) -> Result<()>,
) -> Result<Swept> {
    let grid = &sweep.grid;
    let threads = req.threads();
    let keep_some = sweep.ride_limit.is_some() || sweep.shock_limit.is_some() || req.keep;
    let mut kept: Vec<SweepRow> = vec![];
    let mut csv = req
        .output
        .as_deref()
        .map(|p| SweepCsv::create(p, grid))
        .transpose()?;
    let start = std::time::Instant::now();
    grid.stream(threads, done, &mut |mut r: SweepRow| {
        if let Some(c) = csv.as_mut() {
            c.write(&r)?;
        }
        row(&r)?;
        if req.rows {
            kept.push(r);
        } else if keep_some {
            r.figures.metrics.clear();
            kept.push(r);
        }
        Ok(())
    })?;
    let elapsed = start.elapsed().as_secs_f64();
    if let Some(c) = csv {
        c.finish()?;
    }
    let limits = sweep.limits(&kept)?;
    let (rows, kept) = if req.rows {
        (kept, vec![])
    } else {
        (vec![], kept)
    };
    Ok(Swept {
        report: SweepReport {
            sweep: sweep.path.clone(),
            points: grid.len(),
            threads,
            elapsed_s: elapsed,
            axes: grid.axes.clone(),
            rows,
            limits,
            output: req.output.clone(),
            report: None,
        },
        kept,
    })
}

/// A coordinate as a number (TOML floats and integers alike).
pub fn as_f64(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// Which obstacle a shock limit is for.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObstacleRef {
    /// Its shape.
    pub shape: String,
    /// Its leading edge (m ahead of the front station's start).
    pub at: f64,
    /// Its height (m), or a pothole's depth.
    pub size: f64,
}

/// One limited speed: a criterion reaching its limit over the swept speeds of a group.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LimitRow {
    /// The group's non-speed coordinates.
    pub group: BTreeMap<String, toml::Value>,
    /// `a_w`, `absorbed_power` or `shock`.
    pub criterion: String,
    /// `cg` or `seat`.
    pub position: String,
    /// The obstacle, for `shock`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub obstacle: Option<ObstacleRef>,
    /// The limit.
    pub limit: f64,
    /// Its unit.
    pub unit: String,
    /// Where it is reached.
    pub speed: Crossing,
    /// The swept speeds (m/s), ascending …
    pub speeds: Vec<f64>,
    /// … and the criterion's value at each.
    pub values: Vec<f64>,
}
