//! Design sweeps: a base scenario and axes to vary, expanded into a grid of runs.
//!
//! A sweep file is TOML:
//!
//! ```toml
//! base = "paper_nonlinear.toml"        # scenario, relative to this file
//! [axes]                               # cartesian product of all axes
//! speed = [5.0, 10.0, 15.0]            # shortcuts: speed, duration, class, seed, method, law, mode, contact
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
//! the number of threads (each run is seeded by its own scenario).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use frw_core::comfort::Comfort;
use frw_core::metrics::{ChannelStats, ShockRow, Summary};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::scenario_file::ScenarioFile;

/// Axis shortcuts: name → dotted scenario key.
pub const SHORTCUTS: [(&str, &str); 8] = [
    ("speed", "run.speed"),
    ("duration", "run.duration"),
    ("class", "road.class"),
    ("seed", "road.seed"),
    ("method", "road.method"),
    ("law", "wheel.law"),
    ("mode", "mode"),
    ("contact", "wheel.contact"),
];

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

/// A parsed sweep: the base scenario and its axes.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sweep file.
    pub path: PathBuf,
    /// The base scenario.
    pub base: ScenarioFile,
    /// Axes in file order (sorted by key).
    pub axes: Vec<Axis>,
    /// Ride-limited speed request, if any.
    pub ride_limit: Option<RideLimit>,
    /// Shock-limited speed request, if any.
    pub shock_limit: Option<ShockLimit>,
}

/// Resolves an axis name (shortcut or dotted key) to a dotted scenario key that exists.
pub fn resolve_key(name: &str, base: &toml::Table) -> std::result::Result<String, String> {
    let key = SHORTCUTS
        .iter()
        .find(|(s, _)| *s == name)
        .map_or(name, |(_, k)| *k)
        .to_string();
    let mut node = base;
    let parts: Vec<&str> = key.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        match node.get(*part) {
            Some(toml::Value::Table(t)) if !last => node = t,
            Some(_) if last => return Ok(key),
            None if last && known_optional(&key) => return Ok(key),
            _ => {
                let all = all_keys(base);
                let near = frw_core::channels::nearest(
                    &key,
                    all.iter()
                        .map(String::as_str)
                        .chain(SHORTCUTS.iter().map(|s| s.0)),
                );
                return Err(format!(
                    "unknown axis `{name}`{}",
                    near.map(|n| format!(" (did you mean `{n}`?)"))
                        .unwrap_or_default()
                ));
            }
        }
    }
    Err(format!("axis `{name}` names a section, not a value"))
}

fn known_optional(key: &str) -> bool {
    matches!(
        key,
        "wheel.k" | "wheel.k1" | "wheel.k2" | "wheel.contact" | "name"
    )
}

fn all_keys(t: &toml::Table) -> Vec<String> {
    let mut out = vec![];
    for (k, v) in t {
        match v {
            toml::Value::Table(sub) => {
                out.extend(all_keys(sub).into_iter().map(|s| format!("{k}.{s}")))
            }
            _ => out.push(k.clone()),
        }
    }
    out
}

/// Sets a dotted key in a TOML table.
fn set(table: &mut toml::Table, key: &str, value: toml::Value) {
    let mut parts: Vec<&str> = key.split('.').collect();
    let leaf = parts.pop().unwrap_or(key);
    let mut node = table;
    for p in parts {
        node = node
            .entry(p)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .expect("checked by resolve_key");
    }
    node.insert(leaf.to_string(), value);
}

impl Sweep {
    /// Reads a sweep file; errors name the file and the axis.
    pub fn load(path: &Path) -> Result<Self> {
        let text = String::from_utf8(crate::atomic::read_limited(path, 1 << 20)?)
            .map_err(|_| sweep_err(path, "not UTF-8 text".into()))?;
        let file: SweepFile =
            toml::from_str(&text).map_err(|e| sweep_err(path, e.message().to_string()))?;
        let base_path = path.parent().unwrap_or(Path::new(".")).join(&file.base);
        let base = ScenarioFile::load(&base_path)?;
        let table: toml::Table = toml::from_str(&crate::scenario_file::to_toml(&base.scenario))
            .map_err(|e| sweep_err(path, e.to_string()))?;
        if file.axes.is_empty() {
            return Err(sweep_err(
                path,
                "[axes] is empty: give at least one axis, e.g. speed = [5.0, 10.0]".into(),
            ));
        }
        let mut axes: Vec<Axis> = vec![];
        for (name, spec) in file.axes {
            let key = resolve_key(&name, &table).map_err(|m| sweep_err(path, m))?;
            if let Some(other) = axes.iter().find(|a| a.key == key) {
                return Err(sweep_err(
                    path,
                    format!("axes `{name}` and `{}` both set {key}: keep one", other.key),
                ));
            }
            let values = match spec {
                AxisSpec::List(v) => v,
                AxisSpec::Range { start, stop, num } => {
                    if num == 0 || !start.is_finite() || !stop.is_finite() {
                        vec![]
                    } else if num == 1 {
                        vec![toml::Value::Float(start)]
                    } else {
                        (0..num)
                            .map(|i| {
                                toml::Value::Float(
                                    start + (stop - start) * i as f64 / (num - 1) as f64,
                                )
                            })
                            .collect()
                    }
                }
            };
            if values.is_empty() {
                return Err(sweep_err(path, format!("axis `{name}` has no values")));
            }
            axes.push(Axis { key, values });
        }
        if let Some(rl) = &file.ride_limit {
            if !axes.iter().any(|a| a.key == "run.speed") {
                return Err(sweep_err(path, "[ride_limit] needs a speed axis".into()));
            }
            rl.validate().map_err(|e| sweep_err(path, e))?;
        }
        if let Some(sl) = &file.shock_limit {
            if !axes.iter().any(|a| a.key == "run.speed") {
                return Err(sweep_err(path, "[shock_limit] needs a speed axis".into()));
            }
            sl.validate().map_err(|e| sweep_err(path, e))?;
            if base.scenario.road.obstacles.is_empty() {
                return Err(sweep_err(
                    path,
                    "[shock_limit] needs obstacles: add [[road.obstacles]] to the base scenario"
                        .into(),
                ));
            }
        }
        let sweep = Sweep {
            path: path.to_path_buf(),
            base,
            axes,
            ride_limit: file.ride_limit,
            shock_limit: file.shock_limit,
        };
        // Validate every point before any run starts.
        for i in 0..sweep.len() {
            sweep.point(i)?;
        }
        Ok(sweep)
    }

    /// Number of points in the grid.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }

    /// Whether the grid is empty (never, once loaded).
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
        let mut table: toml::Table =
            toml::from_str(&self.base.text).map_err(|e| sweep_err(&self.path, e.to_string()))?;
        let coords = self.coordinates(i);
        for (k, v) in &coords {
            set(&mut table, k, v.clone());
            if k == "wheel.law" {
                // The other law's coefficients do not apply.
                if let Some(w) = table.get_mut("wheel").and_then(toml::Value::as_table_mut) {
                    for c in ["k", "k1", "k2"] {
                        if !coords.iter().any(|(kk, _)| kk == &format!("wheel.{c}")) {
                            w.remove(c);
                        }
                    }
                }
            }
        }
        let text = toml::to_string(&table).map_err(|e| sweep_err(&self.path, e.to_string()))?;
        let at = |e: Error| {
            sweep_err(
                &self.path,
                format!("point {i} ({}): {e}", describe(&coords)),
            )
        };
        ScenarioFile::parse(&text, &self.base.path).map_err(at)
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
    Error::Scenario {
        path: path.to_path_buf(),
        line: 0,
        column: 0,
        message,
        hint: None,
    }
}

/// What one sweep point yields.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointResult {
    /// Point index in the grid.
    pub index: usize,
    /// Axis values.
    pub coordinates: BTreeMap<String, toml::Value>,
    /// max/RMS of every channel.
    pub stats: Vec<ChannelStats>,
    /// ISO 2631-1 at the centre of mass.
    pub comfort_cg: Comfort,
    /// ISO 2631-1 at the seat.
    pub comfort_seat: Comfort,
    /// The shock criterion per obstacle.
    pub shock: Vec<ShockRow>,
}

/// Simulates one scenario with streaming statistics and comfort (no arrays kept).
pub fn run_metrics(sf: &ScenarioFile) -> Result<Summary> {
    let sim = sf.simulation()?;
    Ok(sim.summarize(
        sf.scenario.comfort.seat_x,
        &mut |_: &frw_core::channels::Sample| std::ops::ControlFlow::Continue(()),
    )?)
}

impl Sweep {
    /// Runs point `i`.
    pub fn run_point(&self, i: usize) -> Result<PointResult> {
        let s = run_metrics(&self.point(i)?)?;
        Ok(PointResult {
            index: i,
            coordinates: self.coordinates(i).into_iter().collect(),
            stats: s.stats,
            comfort_cg: s.cg,
            comfort_seat: s.seat,
            shock: s.shock,
        })
    }

    /// Every limited speed the sweep asks for, from its results `rows` ([`limits`]).
    pub fn limits(&self, rows: &[PointResult]) -> Vec<LimitRow> {
        let seat = self
            .ride_limit
            .as_ref()
            .is_none_or(|rl| rl.position == "seat");
        let points: Vec<LimitPoint> = rows
            .iter()
            .filter_map(|r| {
                let mut group = r.coordinates.clone();
                let speed = group.remove("run.speed").as_ref().and_then(as_f64)?;
                let c = if seat { &r.comfort_seat } else { &r.comfort_cg };
                Some(LimitPoint {
                    group,
                    speed,
                    a_w: c.a_w,
                    absorbed_power: c.absorbed_power,
                    shock: r.shock.clone(),
                })
            })
            .collect();
        limits(&points, self.ride_limit.as_ref(), self.shock_limit.as_ref())
    }
}

/// One swept point as the limit analysis reads it.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitPoint {
    /// The non-speed coordinates (the group).
    pub group: BTreeMap<String, toml::Value>,
    /// Speed (m/s).
    pub speed: f64,
    /// a_w (m/s²) where the ride limit is taken.
    pub a_w: f64,
    /// Absorbed power (W) there.
    pub absorbed_power: f64,
    /// The shock rows of its obstacles, in course order.
    pub shock: Vec<ShockRow>,
}

/// The limited speeds of `points`: per group of the non-speed coordinates, the speed at
/// which a_w, the absorbed power, or each obstacle's shock peak first reaches its limit.
pub fn limits(
    points: &[LimitPoint],
    ride_limit: Option<&RideLimit>,
    shock_limit: Option<&ShockLimit>,
) -> Vec<LimitRow> {
    type Series<'a> = (BTreeMap<String, toml::Value>, Vec<&'a LimitPoint>);
    let mut groups: BTreeMap<String, Series> = BTreeMap::new();
    for p in points {
        groups
            .entry(format!("{:?}", p.group))
            .or_insert_with(|| (p.group.clone(), vec![]))
            .1
            .push(p);
    }
    let mut out = vec![];
    for (_, (group, mut pts)) in groups {
        pts.sort_by(|a, b| a.speed.total_cmp(&b.speed));
        let speeds: Vec<f64> = pts.iter().map(|p| p.speed).collect();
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
                let y = pts.iter().map(|p| p.a_w).collect();
                row("a_w", "m/s^2", &rl.position, None, limit, y);
            }
            if let Some(limit) = rl.absorbed_power {
                let y = pts.iter().map(|p| p.absorbed_power).collect();
                row("absorbed_power", "W", &rl.position, None, limit, y);
            }
        }
        if let Some(sl) = shock_limit {
            let n = pts.iter().map(|p| p.shock.len()).min().unwrap_or(0);
            for k in 0..n {
                let o = &pts[0].shock[k];
                let ob = Some(ObstacleRef {
                    shape: o.shape.clone(),
                    at: o.at,
                    size: o.size,
                });
                let y = pts.iter().map(|p| p.shock[k].peak_g).collect();
                row("shock", "g", "seat", ob, sl.peak, y);
            }
        }
    }
    out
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

/// Where a comfort limit is first reached along the swept speeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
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
mod tests {
    use super::*;

    #[test]
    fn crossing_interpolates() {
        assert_eq!(
            crossing(&[5.0, 10.0, 15.0], &[0.2, 0.4, 0.8], 0.6),
            Crossing::At(12.5)
        );
        assert_eq!(
            crossing(&[5.0, 10.0], &[0.2, 0.4], 1.0),
            Crossing::NotReached
        );
        assert_eq!(
            crossing(&[5.0, 10.0], &[1.2, 1.4], 1.0),
            Crossing::BelowRange
        );
    }
}
